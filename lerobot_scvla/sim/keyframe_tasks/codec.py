"""The keyframe env's action and state: the library's 7-DoF layout (``docs/contracts.md``), 10 floats.

``[px, py, pz, ux, uy, uz, fx, fy, fz, gripper_open]``: the 9-float pose of :mod:`lerobot_scvla.pose` (the
point is the tool point, the fingertip centre; ``u`` the tool's z axis, the approach direction; ``f`` its x
axis, across the fingers' travel), then ``gripper_open`` (1 open, 0 closed; above :data:`GRIPPER_THRESHOLD`
reads open). The pose is in the camera's OpenCV frame (``frame="camera"``, with the camera's ``(3, 4)``
world→camera extrinsics) or in the world frame (``frame="world"``, the floating gripper's base frame). An up
direction of exactly zero is the stop action (:data:`lerobot_scvla.pose.STOP_POSE`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.pose import (
    POSE_DIM,
    camera_to_world,
    is_stop,
    orthonormalize,
    rotation_matrix,
    world_to_camera,
)
from lerobot_scvla.sim.keyframe_tasks.demonstrator import CONTACT_SPEED, Keyframe7

KEYFRAME_ACTION_DIM = POSE_DIM + 1
"""The 7-DoF action's width: the 9-float pose and ``gripper_open``."""

GRIPPER_THRESHOLD = 0.5
"""A ``gripper_open`` value above this commands open."""

POSE_FRAMES = ("camera", "world")
"""The frames an action's pose can be in."""


def check_frame(frame: str) -> str:
    """Returns ``frame`` if it is one of :data:`POSE_FRAMES`.

    Raises:
        ValueError: otherwise.
    """
    if frame not in POSE_FRAMES:
        raise ValueError(f"pose_frame must be one of {POSE_FRAMES}, got {frame!r}.")
    return frame


def _to_frame(
    pose_world: NDArray[np.float64], frame: str, extrinsics: ArrayLike | None
) -> NDArray[np.float64]:
    if check_frame(frame) == "world":
        return pose_world
    if extrinsics is None:
        raise ValueError("A camera-frame pose needs the camera's extrinsics.")
    return world_to_camera(pose_world, np.asarray(extrinsics, float).reshape(3, 4))


def encode_pose(
    position: ArrayLike,
    rotation: ArrayLike,
    gripper_open: float,
    frame: str = "camera",
    extrinsics: ArrayLike | None = None,
) -> NDArray[np.float32]:
    """``(10,)``: a world tool pose (position, ``(3, 3)`` rotation) and gripper value, in ``frame``."""
    rot = np.asarray(rotation, float)
    pose = np.concatenate([np.asarray(position, float), rot[:, 2], rot[:, 0]])
    out = np.concatenate([_to_frame(pose, frame, extrinsics), [float(gripper_open)]])
    return out.astype(np.float32)


def encode_keyframe(
    keyframe: Keyframe7, frame: str = "camera", extrinsics: ArrayLike | None = None
) -> NDArray[np.float32]:
    """``(10,)``: a keyframe as the env's action (``gripper_open`` 1 or 0)."""
    return encode_pose(keyframe.position, keyframe.rotation, float(keyframe.gripper_open), frame, extrinsics)


def is_stop_action(action: ArrayLike) -> bool:
    """Whether a 10-float action is the stop action (its pose's up direction exactly zero)."""
    return bool(is_stop(np.asarray(action, float).reshape(-1)[:POSE_DIM]))


def decode_action(
    action: ArrayLike,
    frame: str = "camera",
    extrinsics: ArrayLike | None = None,
    speed: float = CONTACT_SPEED,
    label: str = "action",
) -> Keyframe7:
    """The world keyframe of a 10-float action (its pose orthonormalized).

    Raises:
        ValueError: for an action that is not 10 finite floats, or the stop action.
    """
    values = np.asarray(action, dtype=np.float64).reshape(-1)
    if values.shape != (KEYFRAME_ACTION_DIM,) or not np.all(np.isfinite(values)):
        raise ValueError(f"A keyframe action is 10 finite floats [px..fz, gripper_open]; got {values!r}.")
    if is_stop_action(values):
        raise ValueError("The stop action is not a keyframe to execute.")
    pose = orthonormalize(values[:POSE_DIM])
    if check_frame(frame) == "camera":
        if extrinsics is None:
            raise ValueError("A camera-frame pose needs the camera's extrinsics.")
        pose = camera_to_world(pose, np.asarray(extrinsics, float).reshape(3, 4))
    return Keyframe7(
        pose[:3].copy(), rotation_matrix(pose), bool(values[POSE_DIM] > GRIPPER_THRESHOLD), label, speed
    )


__all__ = [
    "GRIPPER_THRESHOLD",
    "KEYFRAME_ACTION_DIM",
    "POSE_FRAMES",
    "check_frame",
    "decode_action",
    "encode_keyframe",
    "encode_pose",
    "is_stop_action",
]
