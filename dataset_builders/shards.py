"""Shards and the manifest: the units a build can lose to a kill and regenerate from their seeds.

A shard is a small, finalized LeRobotDataset of a contiguous range of samples. It is written in
``<work>/tmp/shard-NNNNN.<pid>``, finalized, and renamed to ``<work>/shards/shard-NNNNN`` (an atomic rename on
one file system), so a folder under ``shards/`` is always complete. The manifest (``<work>/manifest.json``,
written to a temporary file, fsynced and renamed over the old one) lists the finished shards with their
counts and statistics, under the build's generation parameters; a rerun skips exactly those, removes
everything else in the work folder, and rebuilds the rest.
"""

from __future__ import annotations

import os
import shutil
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from dataset_builders.config import DATASET_FPS, BuildDatasetConfig
from dataset_builders.jobs import shard_jobs
from lerobot_scvla.dataset_io import (  # noqa: F401  (the builders' public names, now in the library)
    MANIFEST,
    MANIFEST_VERSION,
    SHARD_INFO,
    Manifest,
    ShardRecord,
    shard_name,
    write_json_atomic,
)
from lerobot_scvla.schema import FailureCause, dataset_features

STATE_PLACEHOLDER = "observation.state"


def build_features(cfg: BuildDatasetConfig) -> dict[str, dict[str, Any]]:
    """The dataset features of a build: the schema's, plus the optional ``observation.state`` placeholder."""
    features = dataset_features(cfg.image_size)
    if cfg.state_placeholder:
        features[STATE_PLACEHOLDER] = {"dtype": "float32", "shape": (1,), "names": ["placeholder"]}
    return features


def conform_frame(frame: dict[str, Any], features: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """Reshapes a frame's numeric values to the features' shapes and fills the state placeholder.

    The schema is the single source of the shapes: if it flattens a matrix feature (say the 3×3 intrinsics
    to 9 values), frames follow without a change here.
    """
    out = dict(frame)
    for key, ft in features.items():
        if ft["dtype"] in ("image", "video", "string"):
            continue
        if key == STATE_PLACEHOLDER and key not in out:
            out[key] = np.zeros(ft["shape"], dtype=np.float32)
        out[key] = np.asarray(out[key]).reshape(tuple(ft["shape"]))
    return out


def build_shard(
    cfg: BuildDatasetConfig,
    shard: int,
    work_dir: Path,
    world: Any,
    on_sample: Callable[[int], None] | None = None,
) -> ShardRecord:
    """Builds shard ``shard`` into ``<work>/shards/shard-NNNNN`` and returns its record.

    Args:
        cfg: the build's config.
        shard: the shard index.
        work_dir: the build's work folder.
        world: the worker's render world (``get_world(render=True, image_size=cfg.image_size)``).
        on_sample: called with ``1`` after each sample (progress).
    """
    import datasets
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from dataset_builders.samples import make_sample
    from lerobot_scvla.video_decoding import video_backend

    datasets.disable_progress_bars()
    started_at = time.time()
    t0, c0 = time.perf_counter(), time.process_time()
    jobs = shard_jobs(cfg, shard)
    tmp = Path(work_dir) / "tmp" / f"{shard_name(shard)}.{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.parent.mkdir(parents=True, exist_ok=True)
    features = build_features(cfg)
    ds = LeRobotDataset.create(
        repo_id=f"{cfg.repo_id}-{shard_name(shard)}",
        fps=DATASET_FPS,
        features=features,
        root=tmp,
        robot_type="suction_gripper",
        use_videos=False,
        video_backend=video_backend(),
    )
    stats: Counter[str] = Counter()
    sim_seconds = 0.0
    episodes = 0
    for job in jobs:
        ts = time.perf_counter()
        result = make_sample(world, job, cfg)
        sim_seconds += time.perf_counter() - ts
        for frame in result.frames:
            ds.add_frame(conform_frame(frame, features))
            ds.save_episode()
            episodes += 1
        stats.update(result.stats)
        stats[f"samples_{job.kind}"] += 1
        stats[f"cause_{result.cause.word}"] += 1
        if job.kind != "success":
            stats[f"target_{job.target_cause.word}"] += 1
            stats[f"cause_{FailureCause(result.cause).word}_frames"] += len(result.frames)
        stats[f"category_{job.category}"] += 1
        if on_sample is not None:
            on_sample(1)
    ds.finalize()
    rng = range(jobs[0].g, jobs[-1].g + 1)
    record = ShardRecord(
        shard,
        (rng.start, rng.stop),
        episodes,
        dict(sorted(stats.items())),
        time.perf_counter() - t0,
        sim_seconds,
        time.process_time() - c0,
        started_at,
        time.time(),
    )
    write_json_atomic(tmp / SHARD_INFO, record.to_dict())
    if on_sample is not None:
        on_sample(0)  # a last check-in before the rename (a worker whose build was killed exits here)
    final = Path(work_dir) / "shards" / shard_name(shard)
    final.parent.mkdir(parents=True, exist_ok=True)
    if final.exists():
        shutil.rmtree(final)
    os.replace(tmp, final)
    return record
