"""The CPL buffer: the corrected samples as LeRobotDataset shards, one shard per round, written atomically.

Layout (``<output_dir>/buffer``)::

    manifest.json              the finished shards (lerobot_scvla.dataset_io.Manifest), rewritten atomically
    shards/shard-00003/        round 3's samples: data/ (a finalized LeRobotDataset), cpl_samples.json,
                               cpl_round.json (the rollout's figures), scvla_shard.json
    tmp/                       shards being written (removed on every start)
    train/                     the merged training set of the latest fine-tune (rebuilt for each)

A round's shard is written in ``tmp/`` and renamed into ``shards/`` only when complete, and the manifest lists
it only after that: after a kill a round either has its whole shard or none, and a rerun rewrites a missing
one from the round's rollout log, so no sample is lost or written twice.

Each sample is a frame of the SC-VLA schema (:func:`lerobot_scvla.schema.dataset_features`) in the form of a
success sample: the front image re-rendered from the scene key (exactly the env's initial view), the verified
pose as ``attempt.pose`` and ``action``, the end state after executing it again (which re-verifies it: a
pose that does not open the part again is dropped and counted), no candidates.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_scvla import keys, schema
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.cpl.samples import CorrectedSample
from lerobot_scvla.dataset_io import SHARD_INFO, Manifest, ShardRecord, replace_dir, write_json_atomic
from lerobot_scvla.scenes import PROCEDURAL, SPLITS
from lerobot_scvla.schema import CandidateSource, FailureCause

SAMPLES_FILE = "cpl_samples.json"
ROUND_FILE = "cpl_round.json"
DATASET_FPS = 1
"""The frame rate of 1-frame episodes (the builders' value)."""
ROBOT_TYPE = "suction_gripper"
BUFFER_REPO_ID = "local/scvla_cpl_buffer"


def _scalar(value: float | int, dtype: type) -> np.ndarray:
    return np.array([value], dtype=dtype)


def sample_frame(world: Any, sample: CorrectedSample, assets: str = PROCEDURAL) -> dict[str, Any] | None:
    """The schema frame of ``sample`` rendered in ``world``, or ``None`` if its pose fails when re-executed.

    Args:
        world: ``lerobot_scvla.sim.world.get_world(render=True, image_size=<the env's>)``.
        sample: the corrected sample.
        assets: the scenes' assets (as in the rollout).
    """
    spec = world.load(sample.scene_key, assets=assets)
    front = world.render()
    pose = np.asarray(sample.pose, dtype=np.float32)
    result = world.execute(pose.astype(np.float64), render_end_state=True)
    world.restore()
    if not result.success or result.end_state is None:
        return None
    no_cand = np.zeros(schema.MAX_CANDIDATES * 9, dtype=np.float32)
    return {
        keys.FRONT: front.rgb,
        keys.END_STATE: result.end_state.rgb,
        keys.DEPTH: front.depth.astype(np.float32),
        keys.INTRINSICS: front.intrinsics.astype(np.float32).reshape(-1),
        keys.EXTRINSICS: front.extrinsics.astype(np.float32).reshape(-1),
        keys.ATTEMPT_POSE: pose,
        keys.ATTEMPT_SUCCESS: _scalar(1, np.int64),
        keys.ATTEMPT_CAUSE: _scalar(int(FailureCause.NONE), np.int64),
        keys.CANDIDATES: no_cand,
        keys.CANDIDATE_SCORES: np.zeros(schema.MAX_CANDIDATES, dtype=np.float32),
        keys.CANDIDATE_MASK: np.zeros(schema.MAX_CANDIDATES, dtype=np.int64),
        keys.CANDIDATE_SOURCE: _scalar(int(CandidateSource.NONE), np.int64),
        keys.ACTION: pose,
        keys.FAILURE_ID: _scalar(-1, np.int64),
        keys.CANDIDATE_INDEX: _scalar(-1, np.int64),
        keys.SCENE_INDEX: _scalar(sample.scene_index, np.int64),
        keys.SCENE_CATEGORY: _scalar(list(ALL_CATEGORIES).index(sample.category), np.int64),
        keys.SCENE_SPLIT: _scalar(SPLITS.index(sample.split), np.int64),
        keys.SCENE_SEED: _scalar(sample.seed, np.int64),
        keys.DISPLACEMENT: _scalar(result.displacement, np.float32),
        "task": spec.task,
    }


def _conform(frame: dict[str, Any], features: dict[str, dict[str, Any]]) -> dict[str, Any]:
    out = dict(frame)
    for key, ft in features.items():
        if ft["dtype"] not in ("image", "video", "string"):
            out[key] = np.asarray(out[key]).reshape(tuple(ft["shape"]))
    return out


def params_hash(params: dict[str, Any]) -> str:
    """A short hash of the buffer's parameters."""
    return hashlib.sha256(json.dumps(params, sort_keys=True).encode()).hexdigest()[:16]


class SampleBuffer:
    """The shards of one CPL run (see the module's docstring).

    Args:
        root: ``<output_dir>/buffer``.
        image_size: the env's (and the frames') image size.
        assets: the scenes' assets.
        params: the run's parameters (a buffer with other parameters is an error unless ``discard``).
        discard: start over when ``root`` holds a buffer made with other parameters.
    """

    def __init__(
        self,
        root: str | Path,
        image_size: int,
        assets: str = PROCEDURAL,
        params: dict[str, Any] | None = None,
        discard: bool = False,
    ) -> None:
        self.root = Path(root)
        self.image_size = image_size
        self.assets = assets
        full = {"image_size": image_size, "assets": assets, **(params or {})}
        self.manifest = Manifest.open(self.root, full, params_hash(full), discard=discard)

    @property
    def features(self) -> dict[str, dict[str, Any]]:
        """The frames' features."""
        return schema.dataset_features(self.image_size)

    def has_round(self, round_index: int) -> bool:
        """Whether round ``round_index``'s shard is complete."""
        return self.manifest.is_done(round_index)

    def rounds(self) -> list[int]:
        """The rounds with a complete shard, in order."""
        return sorted(self.manifest.shards)

    def add_round(
        self,
        round_index: int,
        samples: Sequence[CorrectedSample],
        world: Any,
        info: dict[str, Any] | None = None,
    ) -> ShardRecord:
        """Writes round ``round_index``'s samples as one shard (a no-op returning it when already written).

        Args:
            round_index: the round.
            samples: its corrected samples (:func:`lerobot_scvla.cpl.samples.select_corrected`).
            world: a render world of ``image_size`` (:func:`sample_frame`).
            info: more JSON facts to keep with the shard (the round's rollout figures).
        """
        if self.has_round(round_index):
            return self.manifest.shards[round_index]
        import datasets
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        from lerobot_scvla.dataset_io import shard_name
        from lerobot_scvla.video_decoding import video_backend

        datasets.disable_progress_bars()
        tmp = self.root / "tmp" / f"{shard_name(round_index)}.{os.getpid()}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.parent.mkdir(parents=True, exist_ok=True)
        kept: list[CorrectedSample] = []
        frames = []
        for sample in samples:
            frame = sample_frame(world, sample, self.assets)
            if frame is not None:
                kept.append(sample)
                frames.append(frame)
        if frames:
            features = self.features
            ds = LeRobotDataset.create(
                repo_id=f"{BUFFER_REPO_ID}-{shard_name(round_index)}",
                fps=DATASET_FPS,
                features=features,
                root=tmp / "data",
                robot_type=ROBOT_TYPE,
                use_videos=False,
                video_backend=video_backend(),
            )
            for frame in frames:
                ds.add_frame(_conform(frame, features))
                ds.save_episode()
            ds.finalize()
        start = sum(r.episodes for r in self.manifest.shards.values())
        stats = {"corrected": len(samples), "kept": len(kept), "unverified": len(samples) - len(kept)}
        record = ShardRecord(round_index, (start, start + len(kept)), len(kept), stats)
        write_json_atomic(tmp / SAMPLES_FILE, [s.to_dict() for s in kept])
        write_json_atomic(tmp / ROUND_FILE, info or {})
        write_json_atomic(tmp / SHARD_INFO, record.to_dict())
        replace_dir(tmp, self.manifest.shard_dir(round_index))
        self.manifest.mark_done(record)
        return record

    def samples(self, rounds: Sequence[int] | None = None) -> list[CorrectedSample]:
        """The samples of the complete shards (of ``rounds`` only, if given), in round order."""
        out = []
        for r in self.rounds():
            if rounds is None or r in rounds:
                data = json.loads((self.manifest.shard_dir(r) / SAMPLES_FILE).read_text())
                out += [CorrectedSample.from_dict(d) for d in data]
        return out

    def round_info(self, round_index: int) -> dict[str, Any]:
        """The facts kept with round ``round_index``'s shard."""
        return json.loads((self.manifest.shard_dir(round_index) / ROUND_FILE).read_text())

    def count(self, rounds: Sequence[int] | None = None) -> int:
        """Samples in the complete shards (of ``rounds`` only, if given)."""
        return sum(rec.episodes for r, rec in self.manifest.shards.items() if rounds is None or r in rounds)

    def build_training_set(
        self,
        out: str | Path,
        rounds: Sequence[int],
        stats: dict[str, dict[str, list[Any]]],
        replay: str | Path | None = None,
        replay_fraction: float = 0.0,
        seed: int = 0,
    ) -> Path:
        """Merges the shards of ``rounds`` (plus replay frames) into one LeRobotDataset at ``out``.

        Its ``meta/stats.json`` gets ``stats`` (the base checkpoint's normalizer statistics), so the
        fine-tune keeps the base's pose bins.

        Args:
            out: the dataset folder (written through ``<out>.tmp`` and a rename).
            rounds: the rounds whose samples train.
            stats: the statistics to keep (:func:`lerobot_scvla.cpl.checkpoints.normalizer_stats`).
            replay: the original training dataset's folder; success frames of it are mixed in.
            replay_fraction: the fraction of the merged set's frames drawn from ``replay``.
            seed: seed of the replay draw.
        """
        from lerobot.datasets.aggregate import aggregate_datasets

        from lerobot_scvla.cpl.checkpoints import write_dataset_stats
        from lerobot_scvla.dataset_io import shard_name

        out = Path(out)
        tmp = out.with_name(out.name + ".tmp")
        shutil.rmtree(tmp, ignore_errors=True)
        sources = [
            self.manifest.shard_dir(r) / "data"
            for r in rounds
            if self.manifest.is_done(r) and self.manifest.shards[r].episodes > 0
        ]
        repo_ids = [f"{BUFFER_REPO_ID}-{shard_name(r)}" for r in rounds if self.manifest.shard_dir(r) / "data"
                    in sources]  # fmt: skip
        if not sources:
            raise ValueError(f"No samples in rounds {list(rounds)} of {self.root}.")
        n = self.count(rounds)
        if replay is not None and replay_fraction > 0:
            n_replay = int(round(n * replay_fraction / (1.0 - replay_fraction)))
            if n_replay > 0:
                replay_dir = out.with_name(out.name + ".replay")
                self._write_replay(Path(replay), replay_dir, n_replay, seed)
                sources.append(replay_dir)
                repo_ids.append(f"{BUFFER_REPO_ID}-replay")
        # One data file per source (concatenating goes through pandas, which breaks on Array2D columns).
        aggregate_datasets(
            repo_ids=repo_ids, aggr_repo_id=BUFFER_REPO_ID, roots=sources, aggr_root=tmp,
            concatenate_data=False,
        )  # fmt: skip
        write_dataset_stats(tmp, stats)
        shutil.rmtree(out.with_name(out.name + ".replay"), ignore_errors=True)
        replace_dir(tmp, out)
        return out

    def _write_replay(self, source: Path, out: Path, n: int, seed: int) -> None:
        """``n`` success frames of the dataset at ``source`` (drawn with ``seed``) at ``image_size``."""
        import datasets
        import torch
        from lerobot.datasets.lerobot_dataset import LeRobotDataset

        datasets.disable_progress_bars()
        shutil.rmtree(out, ignore_errors=True)
        info = json.loads((source / "meta" / "info.json").read_text())
        src = LeRobotDataset(info.get("repo_id", "local/replay"), root=source, depth_output_unit="m")
        # LeRobot stores a (1,) feature as a scalar column: 0-dim when read back.
        success = [
            i for i in range(len(src.hf_dataset))
            if int(torch.as_tensor(src.hf_dataset[i][keys.FAILURE_ID]).reshape(-1)[0]) == -1
        ] if keys.FAILURE_ID in src.features else list(range(len(src.hf_dataset)))  # fmt: skip
        rng = np.random.default_rng(seed)
        picks = rng.choice(success, size=n, replace=len(success) < n) if success else []
        features = self.features
        ds = LeRobotDataset.create(
            repo_id=f"{BUFFER_REPO_ID}-replay", fps=DATASET_FPS, features=features, root=out,
            robot_type=ROBOT_TYPE, use_videos=False,
        )  # fmt: skip
        size = self.image_size
        for i in picks:
            item = src[int(i)]
            frame: dict[str, Any] = {"task": item["task"]}
            for key, ft in features.items():
                value = item[key]
                if ft["dtype"] == "image":
                    img = value.float()
                    if img.shape[-1] != size:
                        img = torch.nn.functional.interpolate(img[None], size=(size, size), mode="nearest")[0]
                    arr = img.permute(1, 2, 0).numpy()
                    if key != keys.DEPTH:
                        arr = (np.clip(arr, 0.0, 1.0) * 255.0 + 0.5).astype(np.uint8)
                    frame[key] = arr
                else:
                    frame[key] = value.numpy().astype(ft["dtype"])
            ds.add_frame(_conform(frame, features))
            ds.save_episode()
        ds.finalize()
