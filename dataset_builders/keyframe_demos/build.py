"""``scvla-build-keyframe-demos``' job: shards of demonstrations, merged into one LeRobotDataset.

1. A finished dataset at ``root`` with the same generation parameters is returned as it is; any other
   existing folder needs ``--overwrite=true``.
2. Every shard (one task, ``episodes_per_shard`` consecutive episode seeds) is recorded in
   ``<work>/tmp/<shard>.<pid>``, finalized, and renamed to ``<work>/shards/<shard>`` with its
   ``shard_info.json``, so a folder under ``shards/`` is always complete and a rerun skips it. A work folder
   of other parameters is discarded (its shards are not this build's).
3. The shards are merged in order with LeRobot's ``aggregate_datasets`` (through a temporary folder and a
   rename), the build record goes to ``meta/scvla_build.json`` and the work folder is removed.

A kill at any moment loses at most the shard in flight: rerun the same command.
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from pathlib import Path
from typing import Any

from tqdm import tqdm

from dataset_builders.build import aggregate_into
from dataset_builders.keyframe_demos.config import BuildKeyframeDemosConfig
from dataset_builders.keyframe_demos.record import demo_features, record_episode
from lerobot_scvla.build_info import BUILD_INFO, read_build_info
from lerobot_scvla.dataset_io import write_json_atomic

logger = logging.getLogger(__name__)

PARAMS_FILE = "params.json"
SHARD_INFO = "shard_info.json"
ROBOT_TYPE = "scvla_floating_gripper"


def shard_name(task: str, start: int) -> str:
    """``close_box-000025``."""
    return f"{task}-{start:06d}"


def _open_work_dir(cfg: BuildKeyframeDemosConfig, work: Path) -> None:
    params = json.loads(json.dumps(cfg.generation_params()))
    path = work / PARAMS_FILE
    if work.exists() and (not path.is_file() or json.loads(path.read_text()) != params):
        logger.info("Discarding %s: its shards were made with other parameters.", work)
        shutil.rmtree(work)
    (work / "shards").mkdir(parents=True, exist_ok=True)
    shutil.rmtree(work / "tmp", ignore_errors=True)
    (work / "tmp").mkdir()
    if not path.is_file():
        write_json_atomic(path, params)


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
    if dataset is None:
        tmp.mkdir(parents=True, exist_ok=True)  # a shard of failures only: its info, no dataset
    else:
        dataset.finalize()
    write_json_atomic(tmp / SHARD_INFO, info)
    final = work / "shards" / name
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)
    return info


def build_keyframe_demos(cfg: BuildKeyframeDemosConfig) -> Path:
    """Builds (or resumes, or returns the finished) demonstration dataset; returns its folder.

    Raises:
        FileExistsError: if ``root`` holds something else and ``--overwrite`` is off.
        RuntimeError: if no demonstration succeeded (nothing to write).
    """
    root = cfg.output_root()
    params = json.loads(json.dumps(cfg.generation_params()))
    if root.exists():
        old = read_build_info(root)
        if old is not None and old.get("params") == params:
            logger.info("%s already holds this build; nothing to do.", root)
            return root
        if not cfg.overwrite:
            raise FileExistsError(
                f"{root} exists with other contents; pass --overwrite=true to replace it, or another --root."
            )
    work = cfg.resolved_work_dir()
    _open_work_dir(cfg, work)
    shards = cfg.shards()
    done = {p.name for p in (work / "shards").iterdir() if (p / SHARD_INFO).is_file()}
    todo = [s for s in shards if shard_name(s[0], s[1]) not in done]
    with tqdm(total=sum(s[2] for s in todo), desc="demonstrations", unit="episode") as bar:
        for task, start, count in todo:
            build_shard(cfg, task, start, count, work, bar)
    infos = [json.loads((work / "shards" / shard_name(t, s) / SHARD_INFO).read_text()) for t, s, _ in shards]
    sources = [work / "shards" / shard_name(t, s) for t, s, _ in shards]
    sources = [p for p in sources if (p / "meta" / "info.json").is_file()]
    if not sources:
        raise RuntimeError(f"No demonstration succeeded ({cfg.tasks}); nothing to write.")
    merged = aggregate_into(cfg.repo_id, sources, work / "merged")
    record = build_record(cfg, infos)
    write_json_atomic(merged / BUILD_INFO, record)
    if root.exists():
        shutil.rmtree(root)
    root.parent.mkdir(parents=True, exist_ok=True)
    os.replace(merged, root)
    shutil.rmtree(work, ignore_errors=True)
    logger.info("Wrote %s: %s", root, record["summary"])
    return root


def build_record(cfg: BuildKeyframeDemosConfig, infos: list[dict[str, Any]]) -> dict[str, Any]:
    """The build record (``meta/scvla_build.json``): parameters and, per task, what was kept."""
    per_task: dict[str, dict[str, Any]] = {}
    for info in infos:
        row = per_task.setdefault(info["task"], {"episodes": 0, "kept": 0, "frames": 0, "failed_seeds": [],
                                                 "not_arrived": 0})  # fmt: skip
        for key in ("episodes", "kept", "frames", "not_arrived"):
            row[key] += info[key]
        row["failed_seeds"] += info["failed_seeds"]
    return {
        "generator": "dataset_builders.keyframe_demos (lerobot_scvla)",
        "params": cfg.generation_params(),
        "per_task": per_task,
        "summary": ", ".join(f"{t} {r['kept']}/{r['episodes']}" for t, r in per_task.items()),
    }
