"""``scvla-build-keyframe-faults``' job: shards of faulty demonstrations, merged into one LeRobotDataset.

The shards and their resumable merge are :mod:`dataset_builders.keyframe_shards`'; a shard here is one
task's ``episodes_per_shard`` task seeds, each recorded by :func:`~.record.record_seed` (its clean keyframes
and every keyframe with every fault), one frame per LeRobot episode. A kill at any moment loses at most the
shard in flight: rerun the same command.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from dataset_builders.keyframe_demos.build import ROBOT_TYPE
from dataset_builders.keyframe_faults.config import BuildKeyframeFaultsConfig
from dataset_builders.keyframe_faults.record import fault_features, record_seed
from dataset_builders.keyframe_shards import build_task_shards, per_task_totals, publish_shard, shard_name
from lerobot_scvla.envs.configuration_keyframes import SPLIT_SEED_BASE

COUNTS = ("clean", "faulty", "lost", "retry_saved", "backup_saved")
"""The per-task counts of the build record (:class:`~.record.FaultSeedRecord`)."""


def build_shard(
    cfg: BuildKeyframeFaultsConfig, task: str, start: int, count: int, work: Path, bar: tqdm | None = None
) -> dict[str, Any]:
    """Records one shard and renames it into ``<work>/shards``; returns its ``shard_info.json``."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld

    name = shard_name(task, start)
    tmp = work / "tmp" / f"{name}.{os.getpid()}"
    world = KeyframeWorld(render=True, image_size=cfg.image_size)
    t0 = time.perf_counter()
    dataset = None
    info: dict[str, Any] = {"task": task, "first_episode": start, "episodes": count, "kept": 0,
                            "failed_seeds": [], "frames": 0, **dict.fromkeys(COUNTS, 0)}  # fmt: skip
    for episode in range(start, start + count):
        record = record_seed(
            world,
            task,
            SPLIT_SEED_BASE[cfg.split] + episode,
            cfg.fault_kinds,
            cfg.draws,
            cfg.pose_frame,
            cfg.fault_sizes,
        )
        if bar is not None:
            bar.update(1)
        if not record.demo_success:
            info["failed_seeds"].append(record.task_seed)
            continue
        if dataset is None:
            dataset = LeRobotDataset.create(
                repo_id=f"{cfg.repo_id}-{name}", fps=1, features=fault_features(cfg.image_size), root=tmp,
                robot_type=ROBOT_TYPE, use_videos=False,
            )  # fmt: skip
        for frame in record.frames:  # one frame per episode: every sample stands alone
            dataset.add_frame({**frame, "task": record.description})
            dataset.save_episode()
        info["kept"] += 1
        info["frames"] += len(record.frames)
        for key in COUNTS:
            info[key] += record.counts[key]
    info["seconds"] = round(time.perf_counter() - t0, 1)
    if dataset is not None:
        dataset.finalize()
    publish_shard(tmp, work, name, info)
    return info


def build_keyframe_faults(cfg: BuildKeyframeFaultsConfig) -> Path:
    """Builds (or resumes, or returns the finished) keyframe-fault dataset; returns its folder.

    Raises:
        FileExistsError: if ``root`` holds something else and ``--overwrite`` is off.
        RuntimeError: if no demonstration succeeded (nothing to write).
    """
    return build_task_shards(cfg, build_shard, build_record, "task seeds")


def build_record(cfg: BuildKeyframeFaultsConfig, infos: list[dict[str, Any]]) -> dict[str, Any]:
    """The build record (``meta/scvla_build.json``): parameters and, per task, what was recorded."""
    per_task = per_task_totals(infos, COUNTS)
    return {
        "generator": "dataset_builders.keyframe_faults (lerobot_scvla)",
        "params": cfg.generation_params(),
        "per_task": per_task,
        "summary": ", ".join(
            f"{t} {r['kept']}/{r['episodes']} seeds: {r['faulty']} faulty keyframes, {r['lost']} lost "
            f"(retry saves {r['retry_saved']}, backup {r['backup_saved']})"
            for t, r in per_task.items()
        ),
    }
