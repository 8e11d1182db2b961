"""The configuration of ``scvla-build-dataset`` (a draccus dataclass, like LeRobot's CLIs).

:class:`BuildDatasetConfig` inherits the shared scene flags (``--task --split --assets --seed``) from
:class:`lerobot_scvla.scenes.SceneFlags`, so the builder and the env name scenes the same way. Everything
that changes the *content* of the dataset is listed by :meth:`BuildDatasetConfig.generation_params`; a rerun
resumes an interrupted build only when those are unchanged.
"""

from __future__ import annotations

import hashlib
import json
import logging
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.scenes import PROCEDURAL, SceneFlags
from lerobot_scvla.schema import MAX_CANDIDATES

logger = logging.getLogger(__name__)

DATASET_FPS = 1
"""Frames per second written to ``info.json``: every episode is one frame, so the value is nominal."""

GENERATOR_VERSION = 2
"""Bumped when the sample or candidate generators change what a given seed produces."""


@dataclass
class SamplingConfig:
    """How success and failure attempts are drawn (the Where2Act / ManipLLM recipe plus targeted failures).

    Attributes:
        success_up_noise_deg: a success sample's up is ``-normal`` tilted by an angle uniform in
            ``[0, success_up_noise_deg]`` (forward is random and orthogonal).
        position_up_noise_deg: a position failure's up is ``-normal`` tilted by at most this (< 30°, so its
            rotation is right and only the position is wrong).
        rotation_error_deg: ``(min, max)`` tilt of up away from ``-normal`` for rotation and both failures
            (the paper's rotation error starts at 30°).
        near_sigma: off-region contacts of position failures are drawn among the object's visible pixels
            outside the affordance region, weighted by ``exp(-d² / 2σ²)`` with ``d`` the pixel distance to the
            region and ``σ = near_sigma · image_size`` (a model's position errors are mostly near the part).
        max_tries: attempts at one sample in one scene before it moves to the next scene slot.
        max_scene_moves: how many times a sample may move (scene slot ``m = 1 .. max_scene_moves``).
    """

    success_up_noise_deg: float = 10.0
    position_up_noise_deg: float = 15.0
    rotation_error_deg: tuple[float, float] = (35.0, 75.0)
    near_sigma: float = 0.15
    max_tries: int = 12
    max_scene_moves: int = 7

    def validate(self) -> None:
        """Raises ``ValueError`` naming a bad value."""
        lo, hi = self.rotation_error_deg
        if not 30.0 < lo <= hi < 90.0:
            raise ValueError(
                f"sampling.rotation_error_deg={self.rotation_error_deg}: need 30 < min <= max < 90 (degrees)."
            )
        if not 0.0 <= self.position_up_noise_deg < 30.0:
            raise ValueError("sampling.position_up_noise_deg must be in [0, 30) degrees.")
        if not 0.0 <= self.success_up_noise_deg < 30.0:
            raise ValueError("sampling.success_up_noise_deg must be in [0, 30) degrees.")
        if self.max_tries < 1:
            raise ValueError("sampling.max_tries must be at least 1.")
        if not 0 <= self.max_scene_moves < SCENE_SLOTS:
            raise ValueError(f"sampling.max_scene_moves must be in [0, {SCENE_SLOTS - 1}].")


_WARNED: set[tuple[str, tuple[str, ...]]] = set()

SCENE_SLOTS = 8
"""Scene indices reserved per sample: slot 0 is its own scene, slots 1.. the scenes it may move to."""


@dataclass
class CandidateNoiseConfig:
    """The privileged-labels-plus-noise stand-in for the learned experts (see ``docs/datasets.md``).

    Attributes:
        num_candidates: candidate rows per failure (at least ``corrections_per_failure``, at most
            ``MAX_CANDIDATES``); the best ``corrections_per_failure`` by score become correction frames.
        position_noise: the position expert's contact error: Gaussian, per axis, with this standard deviation
            as a fraction of the square root of the target region's area.
        rotation_noise_deg: the rotation expert's error: up is ``-normal`` tilted by ``|N(0, σ²)|`` degrees.
        score_noise: standard deviation of the Gaussian noise added to the candidates' scores.
        fallback_tries: when candidate k fails, at most this many region contacts (nearest first) are executed
            to find the verified correction stored as that frame's ``action``.
    """

    num_candidates: int = MAX_CANDIDATES
    position_noise: float = 0.2
    rotation_noise_deg: float = 30.0
    score_noise: float = 0.1
    fallback_tries: int = 16

    def validate(self, corrections_per_failure: int) -> None:
        """Raises ``ValueError`` naming a bad value."""
        if not corrections_per_failure <= self.num_candidates <= MAX_CANDIDATES:
            raise ValueError(
                f"candidates.num_candidates={self.num_candidates} must be between corrections_per_failure "
                f"({corrections_per_failure}) and MAX_CANDIDATES ({MAX_CANDIDATES})."
            )
        if self.position_noise < 0 or self.rotation_noise_deg < 0 or self.score_noise < 0:
            raise ValueError("candidate noise parameters must be non-negative.")
        if self.fallback_tries < 1:
            raise ValueError("candidates.fallback_tries must be at least 1.")


@dataclass
class BuildDatasetConfig(SceneFlags):
    """``scvla-build-dataset``: success / failure / correction samples from SAPIEN scenes.

    Attributes:
        split: which scenes (``train`` by default: the builder makes training data).
        repo_id: the dataset's Hub id (also its name locally).
        root: where the dataset is written; default ``$HF_LEROBOT_HOME/<repo_id>``.
        num_success: success samples (one frame each).
        num_failure: failure samples (``corrections_per_failure`` frames each).
        corrections_per_failure: correction prompts per failure (paper: about 4, 60k prompts / 15k failures).
        image_size: height and width of the camera images.
        num_workers: worker processes (each with one SAPIEN Scene); 0 builds in this process.
        shard_size: samples per shard (a shard is finalized on its own; a killed build loses at most the
            shards in flight). The shard count (total samples / shard_size) is part of the determinism.
        merge_group: shards merged at once; more are merged in groups of this many first (in parallel), then
            the groups. Part of the determinism, like the shard count.
        push_to_hub: upload the finished dataset with a dataset card.
        private: create the Hub repository as private.
        tags: extra Hub tags.
        work_dir: where shards and the manifest live while building; default ``<root>.build`` beside root.
        overwrite: replace an existing dataset at root (and discard an incompatible unfinished build).
        keep_shards: keep the work folder after the merge.
        progress: show a progress bar (rate and ETA over samples).
        state_placeholder: add ``observation.state = [0.0]`` to every frame (not part of the schema). LeRobot
            0.6.1's ACT reads ``batch["observation.state"].device`` even when its only input is an image, so
            ``policy_configs/act_scvla.json`` (RGB only) needs the key to exist; its value is never an input.
        sampling: how attempts are drawn.
        candidates: the candidate generator's noise.
    """

    split: str = "train"
    repo_id: str = "local/scvla_sapien"
    root: str | None = None
    num_success: int = 12000
    num_failure: int = 15000
    corrections_per_failure: int = 4
    image_size: int = DEFAULT_IMAGE_SIZE
    num_workers: int = 1
    shard_size: int = 50
    merge_group: int = 32
    push_to_hub: bool = False
    private: bool = False
    tags: list[str] | None = None
    work_dir: str | None = None
    overwrite: bool = False
    keep_shards: bool = False
    progress: bool = True
    state_placeholder: bool = False
    sampling: SamplingConfig = field(default_factory=SamplingConfig)
    candidates: CandidateNoiseConfig = field(default_factory=CandidateNoiseConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        self.validate()

    def validate(self) -> None:
        """Checks every flag; raises ``ValueError`` naming the flag and the fix."""
        if self.num_success < 0 or self.num_failure < 0 or self.num_success + self.num_failure == 0:
            raise ValueError("num_success and num_failure must be >= 0 and not both 0.")
        if self.num_failure and self.corrections_per_failure < 1:
            raise ValueError("corrections_per_failure must be at least 1.")
        if self.image_size < 16:
            raise ValueError(f"image_size must be at least 16, got {self.image_size}.")
        if self.num_workers < 0:
            raise ValueError("num_workers must be >= 0.")
        if self.shard_size < 1:
            raise ValueError("shard_size must be >= 1.")
        if self.merge_group < 2:
            raise ValueError("merge_group must be >= 2.")
        self.sampling.validate()
        self.candidates.validate(self.corrections_per_failure)
        self.build_categories  # noqa: B018 - raises for categories without a generator

    @property
    def build_categories(self) -> list[str]:
        """The categories samples cycle through: the task's categories the assets can build.

        With ``--assets=procedural`` those with a procedural generator; with a PartNet-Mobility folder those
        it has objects of (:func:`lerobot_scvla.sim.partnet.categories_with_assets`). A group (``seen`` /
        ``unseen`` / ``all``) keeps the categories it can build (with a warning naming the rest); an
        explicitly named category that cannot be built is an error.
        """
        from lerobot_scvla.sim.sources import categories_with_assets

        available = categories_with_assets(self.assets, self.split, self.split_file)
        what = "procedural generator" if self.assets == PROCEDURAL else f"object in {self.assets}"
        wanted = self.categories
        have = [c for c in wanted if c in available]
        missing = [c for c in wanted if c not in available]
        if self.task not in ("seen", "unseen", "all") and missing:
            raise ValueError(
                f"No {what} for {', '.join(missing)}; available: {', '.join(available) or 'none'}."
            )
        if not have:
            raise ValueError(
                f"task={self.task!r} names no category with a {what}; available: "
                f"{', '.join(available) or 'none'}."
            )
        if missing and (self.task, tuple(missing)) not in _WARNED:
            _WARNED.add((self.task, tuple(missing)))
            logger.warning("task=%s: no %s for %s; building %s.", self.task, what, missing, have)
        return have

    @property
    def num_samples(self) -> int:
        """Success plus failure samples."""
        return self.num_success + self.num_failure

    @property
    def num_shards(self) -> int:
        """How many shards the samples are cut into."""
        return -(-self.num_samples // self.shard_size)

    def dataset_root(self) -> Path:
        """The final dataset folder."""
        if self.root is not None:
            return Path(self.root).expanduser().resolve()
        from lerobot.utils.constants import HF_LEROBOT_HOME

        return (Path(HF_LEROBOT_HOME) / self.repo_id).resolve()

    def build_dir(self) -> Path:
        """The work folder: shards, temporary folders and the manifest."""
        if self.work_dir is not None:
            return Path(self.work_dir).expanduser().resolve()
        root = self.dataset_root()
        return root.with_name(root.name + ".build")

    def generation_params(self) -> dict[str, Any]:
        """Everything that determines the dataset's content (not the worker count, paths or Hub options)."""
        return {
            "generator_version": GENERATOR_VERSION,
            "task": self.task,
            "categories": self.build_categories,
            "split": self.split,
            "assets": self.assets,
            **({"split_file": self.split_file} if self.split_file else {}),
            "seed": self.seed,
            "num_success": self.num_success,
            "num_failure": self.num_failure,
            "corrections_per_failure": self.corrections_per_failure,
            "image_size": self.image_size,
            "state_placeholder": self.state_placeholder,
            "shard_size": self.shard_size,
            "num_shards": self.num_shards,
            "merge_group": self.merge_group,
            "sampling": _jsonable(asdict(self.sampling)),
            "candidates": _jsonable(asdict(self.candidates)),
        }

    def params_hash(self) -> str:
        """A short hash of :meth:`generation_params` (a manifest or a finished dataset records it)."""
        blob = json.dumps(self.generation_params(), sort_keys=True).encode()
        return hashlib.sha256(blob).hexdigest()[:16]


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_jsonable(v) for v in value]
    return value
