"""Stage ``experts``: the learned position expert, trained on the build stage's train split."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class ExpertsStageConfig:
    """Flags of the experts stage (``scvla-train-position-expert`` at demo size).

    Attributes:
        steps: optimizer steps of the position expert (0 = skip: the slow system keeps the depth stand-in).
        batch_size: scenes per step.
        val_fraction: share of the train split's scenes held out for the validation hit rates.
    """

    steps: int = 150
    batch_size: int = 16
    val_fraction: float = 0.1


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    if not result.get("expert_path"):
        return "skipped (0 steps): the slow system uses the depth stand-in"
    val = ", ".join(
        f"{k} {v}" for k, v in result.items() if k.startswith("val_") and k.endswith(("top1", "top5"))
    )
    return f"loss {result['first_loss']:.3f} -> {result['last_loss']:.3f}" + (f"; {val}" if val else "")


@stage("experts", order=55, headline=_headline)
def run(cfg: ExpertsStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Train the position expert (RGB-D actionability) the slow system and the Experts row use."""
    from lerobot_scvla.experts.train_position import (
        PositionDatasetConfig,
        TrainPositionExpertConfig,
        train_position_expert,
    )
    from lerobot_scvla.pipeline.console import progress

    build = ctx.results.get("build")
    if not build:
        raise RuntimeError(
            "The experts stage needs the build stage's dataset: run --stages='[build,experts]'."
        )
    if cfg.steps <= 0:
        print("  position expert skipped (0 steps); the slow system uses the depth stand-in")
        return {}
    out = ctx.stage_dir("experts") / "position"
    tcfg = TrainPositionExpertConfig(
        dataset=PositionDatasetConfig(repo_id=build["train_repo_id"], root=build["train_root"]),
        output_dir=str(out),
        overwrite=True,
        steps=cfg.steps,
        batch_size=cfg.batch_size,
        val_fraction=cfg.val_fraction,
        eval_every=max(1, cfg.steps),
    )
    with progress(cfg.steps, "position expert", "step") as bar:
        result = train_position_expert(tcfg, on_step=bar.update)
    val = {k: round(float(v), 3) for k, v in result.val.items()}
    loss = f"{result.first_loss:.3f} -> {result.last_loss:.3f}"
    print(f"  position expert: loss {loss} in {result.seconds:.0f} s; validation {val}; {out}")
    return {"expert_path": str(out), "first_loss": result.first_loss, "last_loss": result.last_loss, **val}
