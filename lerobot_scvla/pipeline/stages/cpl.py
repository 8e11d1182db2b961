"""Stage ``cpl``: continuous policy learning rounds at demo size, from the train stage's SC-VLA checkpoint."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class CPLStageConfig:
    """Flags of the cpl stage (``scvla-cpl`` at demo size; docs/cpl.md has the full-size command).

    Attributes:
        rounds: CPL rounds (0 = skip the stage).
        per_category: CPL scenes (test split) per category of the build stage; the fast system is then
            evaluated on them (Test) and on their Test B versions after every round.
        samples_per_update: K, the corrected samples that trigger a fine-tune (the paper: 50); fewer carry
            over to the next round.
        steps_per_update: optimizer steps of one fine-tune.
        correct_with: the rollouts' correction mode (``candidate``: the evaluate stage's better row at this
            scale, so more corrected samples; ``model``: the paper's).
    """

    rounds: int = 1
    per_category: int = 3
    samples_per_update: int = 5
    steps_per_update: int = 40
    correct_with: str = "candidate"


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    rounds = result.get("rounds") or []
    if not rounds:
        return "skipped"

    def seen(row: dict[str, Any], split: str) -> str:
        value = ((row.get("eval") or {}).get(split) or {}).get("seen")
        return "-" if value is None else f"{value:.1%}"

    first, last = rounds[0], rounds[-1]
    gained = sum(r.get("samples_gained", 0) for r in rounds)
    updates = sum(1 for r in rounds if r.get("updated"))
    return (
        f"{len(rounds) - 1} round(s), {gained} corrected samples, {updates} fine-tune(s); fast on Test "
        f"{seen(first, 'test')} -> {seen(last, 'test')}, "
        f"Test B {seen(first, 'test_b')} -> {seen(last, 'test_b')}"
    )


@stage("cpl", order=65, headline=_headline)
def run(cfg: CPLStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Run CPL rounds: fast + slow rollouts, corrected samples, a fine-tune through lerobot-train."""
    from lerobot_scvla.cpl import CPLConfig, CPLPolicyConfig, CPLScenesConfig, run_cpl
    from lerobot_scvla.pipeline.console import echo

    build, train = ctx.results.get("build"), ctx.results.get("train")
    if not build or not train or "scvla" not in train:
        raise RuntimeError(
            "The cpl stage needs the build and train stages' SC-VLA: run them in the same job."
        )
    if cfg.rounds <= 0:
        print("  cpl skipped (0 rounds)")
        return {}
    expert_path = (ctx.results.get("experts") or {}).get("expert_path", "")
    out = ctx.stage_dir("cpl")
    result = run_cpl(
        CPLConfig(
            policy=CPLPolicyConfig(path=str(train["scvla"]["checkpoint"])),
            output_dir=str(out / "run"),
            rounds=cfg.rounds,
            samples_per_update=cfg.samples_per_update,
            steps_per_update=cfg.steps_per_update,
            scenes=CPLScenesConfig(
                task=",".join(build["categories"]),
                per_category=cfg.per_category,
                seed=build["seed"],
                image_size=build["image_size"],
                assets=ctx.assets,
            ),
            expert="learned" if expert_path else "depth",
            expert_path=expert_path,
            correct_with=cfg.correct_with,
            overwrite=True,
        ),
        echo=lambda line: print(f"  {line}"),
    )
    echo(result["table"])
    return {"rounds": result["rounds"], "rounds_file": str(out / "run" / "rounds.json")}
