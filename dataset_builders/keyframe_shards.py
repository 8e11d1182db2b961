"""The resumable build of a keyframe-task dataset: per-task shards of episode seeds, merged into one dataset.

Both keyframe-task builders (``scvla-build-keyframe-demos``, ``scvla-build-keyframe-faults``) run this flow
with their own shard recorder:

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
from collections.abc import Callable
from pathlib import Path
from typing import Any

from tqdm import tqdm

from dataset_builders.build import aggregate_into
from dataset_builders.keyframe_demos.config import KeyframeTaskShardsConfig
from lerobot_scvla.build_info import BUILD_INFO, read_build_info
from lerobot_scvla.dataset_io import write_json_atomic

logger = logging.getLogger(__name__)

PARAMS_FILE = "params.json"
SHARD_INFO = "shard_info.json"

ShardRecorder = Callable[[Any, str, int, int, Path, "tqdm | None"], dict[str, Any]]
"""``(cfg, task, first episode, count, work folder, bar) -> shard_info``: records one shard into
``<work>/shards/<shard_name(task, first)>`` (through ``<work>/tmp``)."""


def shard_name(task: str, start: int) -> str:
    """``close_box-000025``."""
    return f"{task}-{start:06d}"


def open_work_dir(cfg: KeyframeTaskShardsConfig, work: Path) -> None:
    """Creates ``work`` (discarding one of other parameters) with an empty ``tmp`` and the kept shards."""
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


def publish_shard(tmp: Path, work: Path, name: str, info: dict[str, Any]) -> None:
    """Writes ``info`` into the finished shard ``tmp`` and renames it to ``<work>/shards/<name>``."""
    tmp.mkdir(parents=True, exist_ok=True)  # a shard with no frames: its info, no dataset
    write_json_atomic(tmp / SHARD_INFO, info)
    final = work / "shards" / name
    shutil.rmtree(final, ignore_errors=True)
    os.replace(tmp, final)


def build_task_shards(
    cfg: KeyframeTaskShardsConfig,
    record_shard: ShardRecorder,
    build_record: Callable[[Any, list[dict[str, Any]]], dict[str, Any]],
    unit: str,
) -> Path:
    """Builds (or resumes, or returns the finished) dataset of ``cfg``; returns its folder.

    Args:
        cfg: the builder's config.
        record_shard: records one shard (:data:`ShardRecorder`).
        build_record: the build record from ``cfg`` and every shard's info, in order.
        unit: what the progress bar counts (``demonstrations``).

    Raises:
        FileExistsError: if ``root`` holds something else and ``--overwrite`` is off.
        RuntimeError: if no shard wrote a frame (nothing to merge).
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
    import datasets

    datasets.disable_progress_bars()  # one per saved episode otherwise, under the build's own bar
    work = cfg.resolved_work_dir()
    open_work_dir(cfg, work)
    shards = cfg.shards()
    done = {p.name for p in (work / "shards").iterdir() if (p / SHARD_INFO).is_file()}
    todo = [s for s in shards if shard_name(s[0], s[1]) not in done]
    with tqdm(total=sum(s[2] for s in todo), desc=unit, unit="episode") as bar:
        for task, start, count in todo:
            record_shard(cfg, task, start, count, work, bar)
    infos = [json.loads((work / "shards" / shard_name(t, s) / SHARD_INFO).read_text()) for t, s, _ in shards]
    sources = [work / "shards" / shard_name(t, s) for t, s, _ in shards]
    sources = [p for p in sources if (p / "meta" / "info.json").is_file()]
    if not sources:
        raise RuntimeError(f"No {unit} to write for {cfg.tasks}: every episode failed.")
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


def per_task_totals(infos: list[dict[str, Any]], counts: tuple[str, ...]) -> dict[str, dict[str, Any]]:
    """The shards' infos summed per task (``episodes``, ``kept``, ``frames``, ``counts``; seeds joined)."""
    per_task: dict[str, dict[str, Any]] = {}
    summed = ("episodes", "kept", "frames", *counts)
    for info in infos:
        row = per_task.setdefault(info["task"], {**dict.fromkeys(summed, 0), "failed_seeds": []})
        for key in summed:
            row[key] += info[key]
        row["failed_seeds"] += info["failed_seeds"]
    return per_task


__all__ = ["PARAMS_FILE", "SHARD_INFO", "ShardRecorder", "build_task_shards", "open_work_dir",
           "per_task_totals", "publish_shard", "shard_name"]  # fmt: skip
