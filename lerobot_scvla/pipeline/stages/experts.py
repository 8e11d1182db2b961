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
        folds: cross-fitting folds for the relabel stage: one more position expert per fold, trained the same
            way without that fold's objects (:mod:`lerobot_scvla.experts.folds`), relabels the fold's
            failures; 0 = none (the train stage then learns corrections from the builder's candidates).
    """

    steps: int = 150
    batch_size: int = 16
    val_fraction: float = 0.1
    folds: int = 2

    def __post_init__(self) -> None:
        if self.folds == 1 or self.folds < 0:
            raise ValueError(f"experts.folds={self.folds}: cross-fitting needs 2 folds or more (0 = none).")


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    if not result.get("expert_path"):
        return "skipped (0 steps): the slow system uses the depth stand-in"
    val = ", ".join(
        f"{k} {v}" for k, v in result.items() if k.startswith("val_") and k.endswith(("top1", "top5"))
    )
    folds = (
        f"; {len(result['fold_expert_paths'])} cross-fitted fold experts"
        if result.get("fold_expert_paths")
        else ""
    )
    loss = f"loss {result['first_loss']:.3f} -> {result['last_loss']:.3f}"
    return loss + (f"; {val}" if val else "") + folds


@stage("experts", order=45, headline=_headline)
def run(cfg: ExpertsStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Train the position expert (RGB-D actionability) the slow system and the Experts row use.

    With ``folds = k`` it also trains ``k`` fold experts (each without one fold's objects) for the relabel
    stage, which runs before training.
    """
    from lerobot_scvla.experts.position_data import load_position_samples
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
    here = ctx.stage_dir("experts")
    samples = load_position_samples(build["train_repo_id"], build["train_root"], folds=cfg.folds)

    def train(name: str, out: str, holdout: int = -1) -> Any:
        tcfg = TrainPositionExpertConfig(
            dataset=PositionDatasetConfig(
                repo_id=build["train_repo_id"],
                root=build["train_root"],
                folds=cfg.folds if holdout >= 0 else 0,
                holdout_fold=holdout,
            ),
            output_dir=out,
            overwrite=True,
            steps=cfg.steps,
            batch_size=cfg.batch_size,
            val_fraction=cfg.val_fraction,
            eval_every=max(1, cfg.steps),
        )
        kept = [s for s in samples if s.fold != holdout] if holdout >= 0 else samples
        if not kept:
            raise ValueError(
                f"Every train scene's object is in cross-fitting fold {holdout}, so its fold expert has "
                f"nothing to learn from ({len(samples)} scenes; folds go by object shape). Build scenes of "
                "more objects, or pass --experts.folds=0 to train on the builder's candidates."
            )
        with progress(cfg.steps, name, "step") as bar:
            result = train_position_expert(tcfg, samples=kept, on_step=bar.update)
        val = {k: round(float(v), 3) for k, v in result.val.items()}
        loss = f"{result.first_loss:.3f} -> {result.last_loss:.3f}"
        print(f"  {name}: loss {loss} in {result.seconds:.0f} s; validation {val}; {out}")
        return result, val

    out = str(here / "position")
    result, val = train("position expert", out)
    summary = {"expert_path": out, "first_loss": result.first_loss, "last_loss": result.last_loss, **val}
    if cfg.folds:
        paths = [str(here / f"position_fold{i}") for i in range(cfg.folds)]
        for i, path in enumerate(paths):
            _, fold_val = train(f"fold {i} expert (without fold {i})", path, i)
            summary[f"fold{i}_val_top1"] = fold_val.get("val_top1")
        summary["fold_expert_paths"] = paths
    return summary
