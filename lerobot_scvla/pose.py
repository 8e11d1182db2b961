"""The end-effector contact pose: the 9-float ``action`` of every SC-VLA dataset, env and policy.

Layout ``[px, py, pz, ux, uy, uz, fx, fy, fz]``:

* ``p`` — the contact point,
* ``u`` — gripper *up*: the gripper's z-axis, the approach direction, pointing into the surface,
* ``f`` — gripper *forward*: the gripper's x-axis,

all expressed in the camera's OpenCV frame (x right, y down, z forward), in scene units.

Whatever produced a pose (a network, a text decoder, an expert), :func:`orthonormalize` turns it into a valid
rotation before it is used: ``u`` is normalized and ``f`` is Gram-Schmidt orthogonalized against it. The env
applies the same function before executing, after first checking for the :data:`STOP_POSE` (an up direction of
exactly zero), which a policy sends when its own failure detection judges the task done.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

POSE_DIM = 9
POSE_NAMES: tuple[str, ...] = ("px", "py", "pz", "ux", "uy", "uz", "fx", "fy", "fz")
POINT = slice(0, 3)
UP = slice(3, 6)
FORWARD = slice(6, 9)

ROTATION_ERROR_THRESHOLD_DEG = 30.0
"""A pose whose up direction is more than this many degrees away from ``-normal`` is a rotation error."""

STOP_POSE: NDArray[np.float32] = np.zeros(POSE_DIM, dtype=np.float32)
"""The stop action: up (and everything else) exactly zero. Ends an episode as it stands."""

_EPS = 1e-8


def as_pose(pose: ArrayLike) -> NDArray[np.float64]:
    """Returns ``pose`` as a float64 array whose last axis has length 9.

    Raises:
        ValueError: if the last axis is not 9 long.
    """
    arr = np.asarray(pose, dtype=np.float64)
    if arr.shape[-1:] != (POSE_DIM,):
        raise ValueError(
            f"A pose has {POSE_DIM} values [px, py, pz, ux, uy, uz, fx, fy, fz]; got shape {arr.shape}."
        )
    return arr


def is_stop(pose: ArrayLike) -> NDArray[np.bool_] | bool:
    """Whether ``pose`` is the stop action: up exactly zero (check before orthonormalizing)."""
    arr = as_pose(pose)
    stop = np.all(arr[..., UP] == 0.0, axis=-1)
    return bool(stop) if stop.ndim == 0 else stop


def _any_perpendicular(u: NDArray[np.float64]) -> NDArray[np.float64]:
    """A unit vector perpendicular to each unit vector ``u`` (used when forward is degenerate)."""
    # Cross with the coordinate axis least aligned with u: always well conditioned.
    axis = np.zeros_like(u)
    idx = np.argmin(np.abs(u), axis=-1)
    np.put_along_axis(axis, idx[..., None], 1.0, axis=-1)
    perp = np.cross(u, axis)
    return perp / np.linalg.norm(perp, axis=-1, keepdims=True)


def orthonormalize(pose: ArrayLike) -> NDArray[np.float64]:
    """Normalizes up and Gram-Schmidt orthogonalizes forward against it.

    If forward is (nearly) parallel to up or zero, a deterministic perpendicular direction is chosen.

    Args:
        pose: ``(..., 9)`` pose(s). Up must be non-zero (check :func:`is_stop` first).

    Returns:
        ``(..., 9)`` float64 pose(s) with unit ``u``, unit ``f`` and ``u · f = 0``; the point is unchanged.

    Raises:
        ValueError: if an up direction is zero (the stop action is not a pose to execute).
    """
    arr = as_pose(pose).copy()
    up = arr[..., UP]
    up_norm = np.linalg.norm(up, axis=-1, keepdims=True)
    if np.any(up_norm < _EPS):
        raise ValueError("Cannot orthonormalize a pose whose up direction is zero (the stop action).")
    up = up / up_norm
    fwd = arr[..., FORWARD]
    fwd = fwd - np.sum(fwd * up, axis=-1, keepdims=True) * up
    fwd_norm = np.linalg.norm(fwd, axis=-1, keepdims=True)
    degenerate = fwd_norm < 1e-6
    fwd = np.where(degenerate, _any_perpendicular(up), fwd / np.maximum(fwd_norm, _EPS))
    arr[..., UP] = up
    arr[..., FORWARD] = fwd
    return arr


def rotation_matrix(pose: ArrayLike) -> NDArray[np.float64]:
    """The gripper's rotation in the pose's frame: columns x (forward), y (up × forward), z (up).

    Args:
        pose: ``(..., 9)`` pose(s); orthonormalized here.

    Returns:
        ``(..., 3, 3)`` rotation matrices.
    """
    arr = orthonormalize(pose)
    z = arr[..., UP]
    x = arr[..., FORWARD]
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=-1)


def angle_deg(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64] | float:
    """Angle in degrees between direction vectors ``a`` and ``b`` (any non-zero length)."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    norms = np.maximum(np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1), _EPS)
    cos = np.sum(a * b, axis=-1) / norms
    out = np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))
    return float(out) if np.ndim(out) == 0 else out


def rotation_error_deg(pose: ArrayLike, normal: ArrayLike) -> NDArray[np.float64] | float:
    """Angle between the pose's up direction and ``-normal``, ``normal`` the movable plane's outward normal.

    Both must be in the same frame.
    """
    return angle_deg(as_pose(pose)[..., UP], -np.asarray(normal, dtype=np.float64))


def is_rotation_error(pose: ArrayLike, normal: ArrayLike) -> NDArray[np.bool_] | bool:
    """The paper's rule: the up direction is more than 30° away from ``-normal``."""
    err = np.asarray(rotation_error_deg(pose, normal))
    out = err > ROTATION_ERROR_THRESHOLD_DEG
    return bool(out) if out.ndim == 0 else out


def transform_pose(pose: ArrayLike, rotation: ArrayLike, translation: ArrayLike) -> NDArray[np.float64]:
    """Applies the rigid transform ``x -> R x + t`` to a pose: the point moves, the directions rotate.

    Args:
        pose: ``(..., 9)`` pose(s).
        rotation: ``(3, 3)`` rotation matrix.
        translation: ``(3,)`` translation.
    """
    arr = as_pose(pose)
    rot = np.asarray(rotation, dtype=np.float64)
    t = np.asarray(translation, dtype=np.float64)
    out = np.empty_like(arr)
    out[..., POINT] = arr[..., POINT] @ rot.T + t
    out[..., UP] = arr[..., UP] @ rot.T
    out[..., FORWARD] = arr[..., FORWARD] @ rot.T
    return out


def world_to_camera(pose_world: ArrayLike, extrinsics: ArrayLike) -> NDArray[np.float64]:
    """Expresses a world-frame pose in the camera's OpenCV frame.

    Args:
        pose_world: ``(..., 9)`` pose(s) in the world frame.
        extrinsics: ``(3, 4)`` world→camera matrix ``[R | t]`` (OpenCV convention).
    """
    ext = np.asarray(extrinsics, dtype=np.float64)
    return transform_pose(pose_world, ext[:, :3], ext[:, 3])


def camera_to_world(pose_cam: ArrayLike, extrinsics: ArrayLike) -> NDArray[np.float64]:
    """Expresses a camera-frame (OpenCV) pose in the world frame; the inverse of :func:`world_to_camera`."""
    ext = np.asarray(extrinsics, dtype=np.float64)
    rot = ext[:, :3]
    return transform_pose(pose_cam, rot.T, -rot.T @ ext[:, 3])


def project_point(point_cam: ArrayLike, intrinsics: ArrayLike) -> NDArray[np.float64]:
    """Projects camera-frame (OpenCV) points to pixel coordinates ``(u, v)`` with the 3×3 intrinsics."""
    p = np.asarray(point_cam, dtype=np.float64)
    k = np.asarray(intrinsics, dtype=np.float64)
    uvw = p @ k.T
    return uvw[..., :2] / np.maximum(uvw[..., 2:3], _EPS)
