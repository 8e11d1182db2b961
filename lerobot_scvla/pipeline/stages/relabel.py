"""Stage ``relabel``: the train split's correction frames relabelled by the cross-fitted position experts."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class RelabelStageConfig:
    """Flags of the relabel stage (``scvla-relabel-dataset --fold_expert_paths`` at demo size).

    The builder's failure frames carry candidates from a privileged generator (ground truth plus noise). This
    stage asks the experts that run at test time instead (the learned position expert, the rotation expert),
    each failure by the fold expert that never saw its object, and verifies each candidate in the simulator
    (the answer is the candidate if it succeeds, else the nearest verified success around it). The train
    stage then learns its corrections from the same kind of feedback that evaluation gives.

    Attributes:
        enabled: relabel (needs the experts stage's ``folds >= 2``); ``false`` trains on the builder's
            candidates.
        fallback_tries: region contacts tried around a failed candidate to verify a correction.
    """

    enabled: bool = True
    fallback_tries: int = 16


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    if not result:
        return "skipped: the train stage learns corrections from the builder's candidates"
    stats = result["stats"]
    return (
        f"{stats.get('failures', 0)} failures relabelled by {result['folds']} cross-fitted experts; "
        f"{stats.get('candidates_succeeded', 0)} / {stats.get('candidates_executed', 0)} candidates succeeded"
    )


@stage("relabel", order=47, headline=_headline)
def run(cfg: RelabelStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Relabel the train split's failures with the experts of the other folds (the train stage's data)."""
    import json
    import time

    from lerobot.datasets.lerobot_dataset import LeRobotDatasetMetadata

    from dataset_builders.relabel import RelabelConfig, relabel_dataset
    from lerobot_scvla.build_info import BUILD_INFO
    from lerobot_scvla.pipeline.console import progress

    build = ctx.results.get("build")
    if not build:
        raise RuntimeError(
            "The relabel stage needs the build stage's dataset: run --stages='[build,relabel]'."
        )
    paths = (ctx.results.get("experts") or {}).get("fold_expert_paths")
    if not cfg.enabled or not paths:
        why = "--relabel.enabled=false" if not cfg.enabled else "no fold experts (--experts.folds=0)"
        print(f"  relabel skipped ({why}); training on the builder's candidates")
        return {}
    start = time.time()
    root = ctx.stage_dir("relabel") / "train"
    repo_id = build["train_repo_id"] + "_relabelled"
    with progress(int(build["train_frames"]), "relabel", "frame") as bar:
        relabel_dataset(
            RelabelConfig(
                src_repo_id=build["train_repo_id"],
                src_root=build["train_root"],
                repo_id=repo_id,
                root=str(root),
                experts="learned",
                fold_expert_paths=list(paths),
                fallback_tries=cfg.fallback_tries,
                overwrite=True,
            ),
            on_frame=bar.update,
        )
    record = json.loads((root / BUILD_INFO).read_text())
    stats = record["relabel_stats"]
    frames = LeRobotDatasetMetadata(repo_id, root=root).total_frames
    print(f"  relabelled {stats}; failures per fold {record['cross_fit']['failures_per_fold']}; {root}")
    return {
        "train_root": str(root),
        "train_repo_id": repo_id,
        "train_frames": int(frames),
        "folds": len(paths),
        "failures_per_fold": record["cross_fit"]["failures_per_fold"],
        "stats": stats,
        "seconds": round(time.time() - start, 1),
    }
