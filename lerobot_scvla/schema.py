"""The dataset schema: feature names, shapes and dtypes of SC-VLA's LeRobotDatasets (v3.0).

One frame per sample (1-frame episodes), so every LeRobot policy and sampler works on the data. Images are
image features (lossless PNG; depth as lossless float32 in metres), not videos. Facts are stored numerically;
prompts and answers are rendered late by the policy's processor.

A failure sample with several correction prompts is one frame per (failure, candidate k): the frames share
``failure_id`` and differ in ``candidate_index``; each frame's ``action`` is the verified correction for that
candidate. A success sample has ``failure_id = -1`` and ``candidate_index = -1``; its attempt is the
successful pull itself (``attempt.pose == action``).

``task`` (the plain task, e.g. ``"open the drawer"``) is LeRobot's own per-frame task string.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Any

from lerobot_scvla import keys
from lerobot_scvla.pose import POSE_DIM, POSE_NAMES

MAX_CANDIDATES = 8
"""Expert candidates are padded to this many rows; ``observation.expert.mask`` marks the real ones."""

INTRINSICS_NAMES = tuple(f"k{r}{c}" for r in range(3) for c in range(3))
"""The 3x3 camera matrix, stored flat in row-major order (``reshape(3, 3)`` to read it)."""
EXTRINSICS_NAMES = tuple(f"t{r}{c}" for r in range(3) for c in range(4))
"""The 3x4 world-to-camera matrix (OpenCV frame), stored flat in row-major order (``reshape(3, 4)``)."""


class FailureCause(IntEnum):
    """Why an attempt failed (``observation.attempt.cause``).

    ``OTHER`` (touched the right part within 30° and still failed) is kept in the data but is not a class the
    model answers. ``GRIPPER`` (a keyframe's gripper command was wrong: a missed grasp) labels the keyframe
    tasks' fault samples (``scvla-build-keyframe-faults``); only the keyframe cause prompt answers it
    (``prompts.KEYFRAME_CAUSES``), not the articulated tasks' one.
    """

    NONE = 0
    POSITION = 1
    ROTATION = 2
    BOTH = 3
    OTHER = 4
    GRIPPER = 5

    @property
    def word(self) -> str:
        """The lower-case name used in prompts and logs."""
        return self.name.lower()

    @classmethod
    def from_word(cls, word: str) -> FailureCause:
        """Parses ``none`` / ``position`` / ``rotation`` / ``both`` / ``other``."""
        try:
            return cls[word.strip().upper()]
        except KeyError as exc:
            raise ValueError(f"Unknown failure cause {word!r}; use one of {[c.word for c in cls]}.") from exc

    @classmethod
    def from_errors(cls, position_error: bool, rotation_error: bool) -> FailureCause:
        """The cause of a failed attempt from the two simulator checks."""
        if position_error and rotation_error:
            return cls.BOTH
        if position_error:
            return cls.POSITION
        if rotation_error:
            return cls.ROTATION
        return cls.OTHER


ANSWERED_CAUSES = (FailureCause.POSITION, FailureCause.ROTATION, FailureCause.BOTH)
"""The causes the model is trained to answer."""


class CandidateSource(IntEnum):
    """Where a sample's expert candidates came from (``observation.expert.source``)."""

    NONE = 0
    PRIVILEGED_NOISE = 1
    """Privileged simulator labels plus calibrated noise (the builders' stand-in generator)."""
    LEARNED = 2
    """The learned experts (position / rotation / reasoning), relabelled after they exist."""


EXCLUDED_FROM_NORMALIZATION = (
    keys.INTRINSICS,
    keys.EXTRINSICS,
    keys.ATTEMPT_POSE,
    keys.ATTEMPT_SUCCESS,
    keys.ATTEMPT_CAUSE,
    keys.CANDIDATES,
    keys.CANDIDATE_SCORES,
    keys.CANDIDATE_MASK,
    keys.CANDIDATE_SOURCE,
)
"""Geometry and labels: never normalized by LeRobot's normalizer (constants would be zeroed by MEAN_STD).

Poses among them (the attempt pose, candidates) are binned by the policy's processor with the *action*
statistics, so a bin means the same in a prompt and in an answer.
"""


def _image(height: int, width: int, channels: int) -> dict[str, Any]:
    return {"dtype": "image", "shape": (height, width, channels), "names": ["height", "width", "channels"]}


def _vector(dim: int, names: list[str] | None = None, dtype: str = "float32") -> dict[str, Any]:
    return {"dtype": dtype, "shape": (dim,), "names": names}


def dataset_features(image_size: int, max_candidates: int = MAX_CANDIDATES) -> dict[str, dict[str, Any]]:
    """The ``features`` argument of ``LeRobotDataset.create`` for an SC-VLA dataset.

    Args:
        image_size: height and width of the square camera images.
        max_candidates: rows of the padded expert-candidate arrays.
    """
    if image_size < 16:
        raise ValueError(f"image_size must be at least 16 pixels, got {image_size}.")
    depth = _image(image_size, image_size, 1)
    depth["info"] = {"is_depth_map": True, "depth_unit": "m"}
    return {
        keys.FRONT: _image(image_size, image_size, 3),
        keys.END_STATE: _image(image_size, image_size, 3),
        keys.DEPTH: depth,
        keys.INTRINSICS: _vector(9, list(INTRINSICS_NAMES)),
        keys.EXTRINSICS: _vector(12, list(EXTRINSICS_NAMES)),
        keys.ATTEMPT_POSE: _vector(POSE_DIM, list(POSE_NAMES)),
        keys.ATTEMPT_SUCCESS: _vector(1, ["success"], "int64"),
        keys.ATTEMPT_CAUSE: _vector(1, ["cause"], "int64"),
        keys.CANDIDATES: _vector(max_candidates * POSE_DIM),
        keys.CANDIDATE_SCORES: _vector(max_candidates),
        keys.CANDIDATE_MASK: _vector(max_candidates, None, "int64"),
        keys.CANDIDATE_SOURCE: _vector(1, ["source"], "int64"),
        keys.ACTION: _vector(POSE_DIM, list(POSE_NAMES)),
        keys.FAILURE_ID: _vector(1, None, "int64"),
        keys.CANDIDATE_INDEX: _vector(1, None, "int64"),
        keys.SCENE_INDEX: _vector(1, None, "int64"),
        keys.SCENE_CATEGORY: _vector(1, None, "int64"),
        keys.SCENE_SPLIT: _vector(1, None, "int64"),
        keys.SCENE_SEED: _vector(1, None, "int64"),
        keys.DISPLACEMENT: _vector(1),
    }


def check_features(features: dict[str, Any], required: tuple[str, ...] = (keys.FRONT, keys.ACTION)) -> None:
    """Raises ``KeyError`` naming each missing feature and what provides it."""
    missing = [k for k in required if k not in features]
    if missing:
        raise KeyError(
            f"The dataset lacks feature(s) {missing}. SC-VLA datasets are built with scvla-build-dataset; "
            "for another dataset, name its keys (e.g. --policy.front_key=<its RGB camera> for "
            f"{keys.FRONT!r}; "
            "LeRobot's --rename_map when fine-tuning a checkpoint)."
        )
