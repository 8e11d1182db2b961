"""Crash-safe dataset writing: atomic JSON files, atomic folder renames, a manifest of finished shards.

A shard is a small, finalized LeRobotDataset (or any folder) written in a temporary folder and renamed into
``<work>/shards/shard-NNNNN`` (an atomic rename on one file system), so a folder under ``shards/`` is always
complete. The manifest (``<work>/manifest.json``, written to a temporary file, fsynced and renamed over the
old one) lists the finished shards with their counts, under the generation parameters of the work; a rerun
keeps exactly those and removes everything else in the work folder.

Used by the dataset builders (``dataset_builders.shards`` re-exports these names) and by continuous policy
learning's sample buffer (:mod:`lerobot_scvla.cpl.buffer`).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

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
    fsync_dir(path.parent)  # make the rename itself durable


def fsync_dir(path: Path) -> None:
    """Makes the renames inside folder ``path`` durable (best effort)."""
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def replace_dir(tmp: Path, final: Path) -> None:
    """Renames the finished folder ``tmp`` to ``final`` (replacing an old one): never a half folder there.

    The old folder, if any, is first renamed aside and removed after the new one is in place, so a kill leaves
    either the old or the new folder at ``final`` (or, between the two renames, none: a rerun redoes it).
    """
    tmp, final = Path(tmp), Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    old = final.with_name(f".{final.name}.old.{os.getpid()}")
    if final.exists():
        os.replace(final, old)
    os.replace(tmp, final)
    fsync_dir(final.parent)
    shutil.rmtree(old, ignore_errors=True)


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
    """The finished shards of one piece of work (a build, a CPL buffer), under its generation parameters.

    Args:
        work_dir: the work folder.
        params: the generation parameters (e.g. the builders' ``BuildDatasetConfig.generation_params``).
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
