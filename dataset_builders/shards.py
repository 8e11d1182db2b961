"""Shards and the manifest: the units a build can lose to a kill and regenerate from their seeds.

A shard is a small, finalized LeRobotDataset of a contiguous range of samples. It is written in
``<work>/tmp/shard-NNNNN.<pid>``, finalized, and renamed to ``<work>/shards/shard-NNNNN`` (an atomic rename on
one file system), so a folder under ``shards/`` is always complete. The manifest (``<work>/manifest.json``,
written to a temporary file, fsynced and renamed over the old one) lists the finished shards with their
counts and statistics, under the build's generation parameters; a rerun skips exactly those, removes
everything else in the work folder, and rebuilds the rest.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dataset_builders.config import DATASET_FPS, BuildDatasetConfig
from dataset_builders.jobs import shard_jobs
from lerobot_scvla.schema import FailureCause, dataset_features

MANIFEST = "manifest.json"
SHARD_INFO = "scvla_shard.json"
MANIFEST_VERSION = 1


def shard_name(shard: int) -> str:
    """``shard-00012``."""
    return f"shard-{shard:05d}"


def write_json_atomic(path: Path, data: Any) -> None:
    """Writes JSON to ``path`` through a temporary file, fsync and rename: never a torn file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as f:
        json.dump(data, f, indent=2, sort_keys=True)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    with contextlib.suppress(OSError):  # make the rename itself durable
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@dataclass
class ShardRecord:
    """A finished shard, as the manifest lists it.

    Attributes:
        shard: its index.
        samples: ``[start, stop)`` of its sample range.
        episodes: episodes (= frames) written.
        stats: deterministic counters (causes, categories, tries, moves, candidates executed / succeeded).
        seconds: wall time of the shard (simulation and writing), not part of the dataset.
        sim_seconds: time spent making samples (loading, rendering, executing).
        cpu_seconds: CPU time of the building process for the shard (robust to other load on the machine).
        started_at: wall-clock start (``time.time()``), for throughput measurements.
        finished_at: wall-clock end.
    """

    shard: int
    samples: tuple[int, int]
    episodes: int
    stats: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    sim_seconds: float = 0.0
    cpu_seconds: float = 0.0
    started_at: float = 0.0
    finished_at: float = 0.0

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        return {
            "shard": self.shard,
            "samples": list(self.samples),
            "episodes": self.episodes,
            "stats": dict(self.stats),
            "seconds": self.seconds,
            "sim_seconds": self.sim_seconds,
            "cpu_seconds": self.cpu_seconds,
            "started_at": self.started_at,
            "finished_at": self.finished_at,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ShardRecord:
        """Inverse of :meth:`to_dict`."""
        return cls(
            int(data["shard"]),
            (int(data["samples"][0]), int(data["samples"][1])),
            int(data["episodes"]),
            {k: int(v) for k, v in data.get("stats", {}).items()},
            float(data.get("seconds", 0.0)),
            float(data.get("sim_seconds", 0.0)),
            float(data.get("cpu_seconds", 0.0)),
            float(data.get("started_at", 0.0)),
            float(data.get("finished_at", 0.0)),
        )


class Manifest:
    """The finished shards of one build, under its generation parameters.

    Args:
        work_dir: the build's work folder.
        params: :meth:`BuildDatasetConfig.generation_params`.
        params_hash: their hash.
    """

    def __init__(self, work_dir: Path, params: dict[str, Any], params_hash: str) -> None:
        self.work_dir = Path(work_dir)
        self.params = params
        self.params_hash = params_hash
        self.shards: dict[int, ShardRecord] = {}

    @property
    def path(self) -> Path:
        """``<work>/manifest.json``."""
        return self.work_dir / MANIFEST

    def shard_dir(self, shard: int) -> Path:
        """Where finished shard ``shard`` lives."""
        return self.work_dir / "shards" / shard_name(shard)

    @classmethod
    def open(
        cls, work_dir: Path, params: dict[str, Any], params_hash: str, discard: bool = False
    ) -> Manifest:
        """Loads the manifest of ``work_dir`` or starts one; keeps only shards that are really there.

        Args:
            work_dir: the work folder.
            params: the generation parameters of this build.
            params_hash: their hash.
            discard: start over when the folder holds a build with other parameters (else an error).

        Raises:
            FileExistsError: the work folder holds an unfinished build with other parameters.
        """
        work_dir = Path(work_dir)
        man = cls(work_dir, params, params_hash)
        if man.path.is_file():
            data = json.loads(man.path.read_text())
            if data.get("params_hash") != params_hash:
                if not discard:
                    raise FileExistsError(
                        f"{work_dir} holds an unfinished build with other generation parameters "
                        f"(hash {data.get('params_hash')} != {params_hash}). Rerun it with the same flags to "
                        "finish it, delete that folder, or pass --overwrite=true to discard it."
                    )
                shutil.rmtree(work_dir)
            else:
                for entry in data.get("shards", []):
                    rec = ShardRecord.from_dict(entry)
                    if (man.shard_dir(rec.shard) / SHARD_INFO).is_file():
                        man.shards[rec.shard] = rec
        work_dir.mkdir(parents=True, exist_ok=True)
        man.clean()
        man.save()
        return man

    def clean(self) -> None:
        """Removes temporary folders and shard folders the manifest does not list (unfinished work)."""
        shutil.rmtree(self.work_dir / "tmp", ignore_errors=True)
        shards = self.work_dir / "shards"
        if shards.is_dir():
            listed = {shard_name(s) for s in self.shards}
            for child in shards.iterdir():
                if child.name not in listed:
                    shutil.rmtree(child, ignore_errors=True)

    def is_done(self, shard: int) -> bool:
        """Whether shard ``shard`` is finished."""
        return shard in self.shards

    def mark_done(self, record: ShardRecord) -> None:
        """Adds a finished shard and rewrites the manifest atomically."""
        self.shards[record.shard] = record
        self.save()

    def save(self) -> None:
        """Writes the manifest atomically."""
        write_json_atomic(
            self.path,
            {
                "version": MANIFEST_VERSION,
                "params_hash": self.params_hash,
                "params": self.params,
                "shards": [self.shards[s].to_dict() for s in sorted(self.shards)],
            },
        )

    def total_stats(self) -> dict[str, int]:
        """The shards' counters, summed (deterministic: no timings)."""
        total: Counter[str] = Counter()
        for rec in self.shards.values():
            total.update(rec.stats)
        return dict(sorted(total.items()))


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
