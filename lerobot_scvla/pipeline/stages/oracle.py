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


@stage("oracle", order=30)
def run(cfg: OracleStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Execute the ground-truth pose on test scenes (physics only) and print success per category."""
    from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES
    from lerobot_scvla.sim.oracle import oracle_success
    from lerobot_scvla.sim.world import get_world

    results = oracle_success(
        get_world(render=False), list(PROCEDURAL_CATEGORIES), cfg.scenes, cfg.split, cfg.seed
    )
    for category, (n, rate) in results.items():
        print(f"  oracle {category:<18} {rate:6.1%} of {n} {cfg.split} scenes")
    rates = [rate for _, rate in results.values()]
    return {"per_category": {c: r for c, (_, r) in results.items()}, "min_success": min(rates)}
