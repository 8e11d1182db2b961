"""Small direction and pose helpers shared by the sample and candidate generators."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.pose import orthonormalize
from lerobot_scvla.sim.labels import region_rects
from lerobot_scvla.sim.oracle import random_forward
from lerobot_scvla.sim.spec import SceneSpec


def unit(v: ArrayLike) -> NDArray[np.float64]:
    """``v`` normalized along its last axis."""
    arr = np.asarray(v, dtype=np.float64)
    return arr / np.linalg.norm(arr, axis=-1, keepdims=True)


def tilt(direction: ArrayLike, angle_deg: ArrayLike, rng: np.random.Generator) -> NDArray[np.float64]:
    """Unit ``direction`` rows ``(N, 3)`` turned by ``angle_deg`` about a random axis orthogonal to each."""
    d = np.atleast_2d(unit(direction))
    angle = np.radians(np.broadcast_to(np.asarray(angle_deg, dtype=np.float64), d.shape[:1]))[:, None]
    axis = random_forward(d, rng)  # a random unit vector orthogonal to d
    return unit(np.cos(angle) * d + np.sin(angle) * axis)


def make_poses(
    points: ArrayLike, ups: ArrayLike, forwards: ArrayLike | None, rng: np.random.Generator
) -> NDArray[np.float32]:
    """``(N, 9)`` orthonormalized float32 poses; a missing forward is random and orthogonal to up.

    Poses are rounded to float32 *before* they are executed, so a stored pose replays exactly.
    """
    p = np.atleast_2d(np.asarray(points, dtype=np.float64))
    u = np.atleast_2d(unit(ups))
    f = random_forward(u, rng) if forwards is None else np.broadcast_to(np.asarray(forwards), u.shape)
    poses = orthonormalize(np.concatenate([p, u, f], axis=-1))
    return poses.astype(np.float32)


def region_scale(spec: SceneSpec) -> float:
    """The square root of the target's affordance-region area (scene units): the position-noise scale."""
    return float(np.sqrt(sum(r.area for r in region_rects(spec))))


def to_camera_points(spec: SceneSpec, points_world: ArrayLike) -> NDArray[np.float64]:
    """World points in the camera's OpenCV frame."""
    cam = spec.camera
    return np.atleast_2d(np.asarray(points_world, dtype=np.float64)) @ cam.rotation.T + cam.extrinsics[:, 3]


def to_world_points(spec: SceneSpec, points_cam: ArrayLike) -> NDArray[np.float64]:
    """Camera-frame (OpenCV) points in the world frame."""
    cam = spec.camera
    return (np.atleast_2d(np.asarray(points_cam, dtype=np.float64)) - cam.extrinsics[:, 3]) @ cam.rotation
