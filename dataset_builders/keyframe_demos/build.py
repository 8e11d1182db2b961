"""``scvla-build-keyframe-demos``' job: shards of demonstrations, merged into one LeRobotDataset.

The shards and their resumable merge are :mod:`dataset_builders.keyframe_shards`'; a shard here is one
task's ``episodes_per_shard`` demonstrations, one LeRobot episode each. A kill at any moment loses at most the
shard in flight: rerun the same command.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from dataset_builders.keyframe_demos.config import BuildKeyframeDemosConfig
from dataset_builders.keyframe_demos.record import demo_features, record_episode
from dataset_builders.keyframe_shards import build_task_shards, per_task_totals, publish_shard, shard_name

ROBOT_TYPE = "scvla_floating_gripper"


def build_shard(
    cfg: BuildKeyframeDemosConfig, task: str, start: int, count: int, work: Path, bar: tqdm | None = None
) -> dict[str, Any]:
    """Records one shard and renames it into ``<work>/shards``; returns its ``shard_info.json``."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.envs.keyframes_env import SapienKeyframesEnv

    name = shard_name(task, start)
    tmp = work / "tmp" / f"{name}.{os.getpid()}"
    env = SapienKeyframesEnv(task, split=cfg.split, image_size=cfg.image_size, pose_frame=cfg.pose_frame)
    t0 = time.perf_counter()
    dataset = None
    info: dict[str, Any] = {"task": task, "first_episode": start, "episodes": count, "kept": 0,
                            "failed_seeds": [], "frames": 0, "not_arrived": 0}  # fmt: skip
    for episode in range(start, start + count):
        demo = record_episode(env, episode)
        info["not_arrived"] += demo.arrived.count(False)
        if bar is not None:
            bar.update(1)
        if not demo.success:
            info["failed_seeds"].append(demo.task_seed)
            if not cfg.keep_failed:
                continue
        if dataset is None:
            dataset = LeRobotDataset.create(
                repo_id=f"{cfg.repo_id}-{name}", fps=1, features=demo_features(cfg.image_size), root=tmp,
                robot_type=ROBOT_TYPE, use_videos=False,
            )  # fmt: skip
        for frame in demo.frames:
            dataset.add_frame({**frame, "task": demo.description})
        dataset.save_episode()
        info["kept"] += 1
        info["frames"] += len(demo.frames)
    env.close()
    info["seconds"] = round(time.perf_counter() - t0, 1)
    if dataset is not None:
        dataset.finalize()
    publish_shard(tmp, work, name, info)
    return info


def build_keyframe_demos(cfg: BuildKeyframeDemosConfig) -> Path:
    """Builds (or resumes, or returns the finished) demonstration dataset; returns its folder.

    Raises:
        FileExistsError: if ``root`` holds something else and ``--overwrite`` is off.
        RuntimeError: if no demonstration succeeded (nothing to write).
    """
    return build_task_shards(cfg, build_shard, build_record, "demonstrations")


def build_record(cfg: BuildKeyframeDemosConfig, infos: list[dict[str, Any]]) -> dict[str, Any]:
    """The build record (``meta/scvla_build.json``): parameters and, per task, what was kept."""
    per_task = per_task_totals(infos, ("not_arrived",))
    return {
        "generator": "dataset_builders.keyframe_demos (lerobot_scvla)",
        "params": cfg.generation_params(),
        "per_task": per_task,
        "summary": ", ".join(f"{t} {r['kept']}/{r['episodes']}" for t, r in per_task.items()),
    }
