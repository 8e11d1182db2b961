"""Stage ``oracle``: the scripted oracle (ground-truth pose) on a few test scenes of every category."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class OracleStageConfig:
    """Flags of the oracle stage.

    Attributes:
        scenes: test scenes per category.
        split: the split the scenes come from.
        seed: the scene flags' salt.
    """

    scenes: int = 20
    split: str = "test"
    seed: int = 0


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    rates = result["per_category"]
    low = sorted((r, c) for c, r in rates.items() if r < 1.0)[:3]
    lowest = f"; lowest {', '.join(f'{c} {r:.0%}' for r, c in low)}" if low else ""
    return f"min success {result['min_success']:.0%} over {len(rates)} categories{lowest}"


@stage("oracle", order=30, headline=_headline)
def run(cfg: OracleStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Execute the ground-truth pose on test scenes (physics only) and print success per category."""
    from lerobot_scvla.pipeline.console import progress
    from lerobot_scvla.sim.oracle import oracle_success
    from lerobot_scvla.sim.sources import categories_with_assets
    from lerobot_scvla.sim.world import get_world

    categories = categories_with_assets(ctx.assets, cfg.split)
    with progress(len(categories) * cfg.scenes, "oracle", "scene") as bar:
        results = oracle_success(
            get_world(render=False), categories, cfg.scenes, cfg.split, cfg.seed, on_scene=bar.update,
            assets=ctx.assets,
        )  # fmt: skip
    for category, (n, rate) in results.items():
        print(f"  oracle {category:<18} {rate:6.1%} of {n} {cfg.split} scenes")
    rates = [rate for _, rate in results.values()]
    return {"per_category": {c: r for c, (_, r) in results.items()}, "min_success": min(rates)}
