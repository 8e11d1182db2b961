"""The viewer's geometry (numpy only): depth to points, camera and poses in the world frame, 2-D projections.

The world frame is the frame of every 3-D entity; camera-frame (OpenCV) poses and points are moved into it
with the 3×4 world→camera extrinsics (:func:`lerobot_scvla.pose.camera_to_world`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.camera import back_project
from lerobot_scvla.pose import FORWARD, POINT, UP, camera_to_world, is_stop, orthonormalize, project_point

ARROW_LENGTH = 0.3
"""Length of the pose arrows in scene units (objects are normalized to radius 1)."""


def camera_in_world(extrinsics: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The camera's pose in the world: ``(R_wc, t_wc)`` with ``x_world = R_wc x_cam + t_wc``."""
    ext = np.asarray(extrinsics, dtype=np.float64).reshape(3, 4)
    rot = ext[:, :3]
    return rot.T, -rot.T @ ext[:, 3]


def cam_points_to_world(points_cam: ArrayLike, extrinsics: ArrayLike) -> NDArray[np.float64]:
    """Camera-frame points ``(..., 3)`` in the world frame."""
    r_wc, t_wc = camera_in_world(extrinsics)
    return np.asarray(points_cam, dtype=np.float64) @ r_wc.T + t_wc


def world_points_to_cam(points_world: ArrayLike, extrinsics: ArrayLike) -> NDArray[np.float64]:
    """World points ``(..., 3)`` in the camera's OpenCV frame."""
    ext = np.asarray(extrinsics, dtype=np.float64).reshape(3, 4)
    return np.asarray(points_world, dtype=np.float64) @ ext[:, :3].T + ext[:, 3]


def depth_to_points(depth: ArrayLike, intrinsics: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Back-projects a depth map (distance along the camera z axis) through pixel centres.

    Args:
        depth: ``(H, W)`` or ``(H, W, 1)`` depth; 0 (or non-finite) where nothing was seen.
        intrinsics: ``(3, 3)`` pinhole matrix.

    Returns:
        ``(points, valid)``: ``(H, W, 3)`` camera-frame points and the ``(H, W)`` mask of seen pixels.
    """
    z = np.asarray(depth, dtype=np.float64)
    z = z.reshape(z.shape[:2])
    # The rays at unit depth, scaled by the depth: the viewer's own rounding order, ((u - cx) / fx) * z.
    rays = back_project(np.ones_like(z), intrinsics)
    valid = np.isfinite(z) & (z > 0)
    return rays * z[..., None], valid


def pose_to_world(pose_cam: ArrayLike, extrinsics: ArrayLike) -> NDArray[np.float64]:
    """An orthonormalized camera-frame pose in the world frame (9 floats)."""
    return camera_to_world(orthonormalize(pose_cam), extrinsics)


@dataclass(frozen=True)
class PoseArrows:
    """A pose drawn as arrows at its contact point.

    Attributes:
        point: ``(3,)`` the contact point.
        up: ``(3,)`` the up arrow's vector (``length`` × unit up, pointing into the surface).
        forward: ``(3,)`` the forward arrow's vector.
    """

    point: NDArray[np.float64]
    up: NDArray[np.float64]
    forward: NDArray[np.float64]


def pose_arrows(pose: ArrayLike, length: float = ARROW_LENGTH) -> PoseArrows:
    """The arrows of an (already framed) pose; directions are orthonormalized first."""
    p = orthonormalize(pose)
    return PoseArrows(p[POINT].copy(), length * p[UP], length * p[FORWARD])


def world_arrows(pose_cam: ArrayLike, extrinsics: ArrayLike, length: float = ARROW_LENGTH) -> PoseArrows:
    """The arrows of a camera-frame pose, in the world frame."""
    return pose_arrows(pose_to_world(pose_cam, extrinsics), length)


@dataclass(frozen=True)
class ImageArrows:
    """A pose projected on the image (pixels, ``(u, v)``).

    Attributes:
        point: ``(2,)`` the contact point's pixel.
        up: ``(2,)`` from the point to the projected tip of the up arrow.
        forward: ``(2,)`` from the point to the projected tip of the forward arrow.
        in_front: the contact point is in front of the camera (otherwise nothing is drawn).
    """

    point: NDArray[np.float64]
    up: NDArray[np.float64]
    forward: NDArray[np.float64]
    in_front: bool


def image_arrows(pose_cam: ArrayLike, intrinsics: ArrayLike, length: float = ARROW_LENGTH) -> ImageArrows:
    """Projects a camera-frame pose's arrows (tips clamped in front of the camera) onto the image."""
    arr = pose_arrows(pose_cam, length)
    near = 1e-3
    if arr.point[2] <= near:
        z = np.zeros(2)
        return ImageArrows(z, z, z, False)
    p = project_point(arr.point, intrinsics)
    tips = []
    for vec in (arr.up, arr.forward):
        tip = arr.point + vec
        if tip[2] <= near:  # shorten until the tip is in front of the camera
            s = (arr.point[2] - near) / max(arr.point[2] - tip[2], 1e-9)
            tip = arr.point + s * vec
        tips.append(project_point(tip, intrinsics) - p)
    return ImageArrows(p, tips[0], tips[1], True)


def drawable(pose: ArrayLike | None) -> bool:
    """Whether a pose has something to draw (not ``None``, finite, and not the stop pose)."""
    if pose is None:
        return False
    arr = np.asarray(pose, dtype=np.float64)
    return arr.shape == (9,) and bool(np.all(np.isfinite(arr))) and not is_stop(arr)


def subsample(n: int, max_points: int, seed: int = 0) -> NDArray[np.int64]:
    """At most ``max_points`` sorted indices of ``range(n)`` (all of them when ``n`` is small enough)."""
    if n <= max_points:
        return np.arange(n)
    return np.sort(np.random.default_rng(seed).choice(n, size=max_points, replace=False))
