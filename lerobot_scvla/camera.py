"""Camera facts (numpy only): the default image size, back-projection of a depth map and its normals.

Everything here is in the camera's OpenCV frame (x right, y down, z forward; :mod:`lerobot_scvla.pose`), with
depth the distance along the camera's z axis (not along the ray) and a 3x3 pinhole ``intrinsics`` matrix.
Pixel ``(u, v)`` covers ``[u, u + 1) x [v, v + 1)``, so its centre is ``(u + 0.5, v + 0.5)``: the
simulator's cameras (``cx = width / 2``) and OpenCV's calibration agree on this.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

DEFAULT_IMAGE_SIZE = 128
"""Square camera image size that the env, the dataset builders and the policy default to, so that a policy
sees at evaluation the images it was trained on (every one of them takes a flag to change it)."""

PIXEL_CENTER = 0.5
"""Where a pixel's ray passes, from its top-left corner (the same offset in ``u`` and ``v``)."""


def back_project(
    depth: ArrayLike, intrinsics: ArrayLike, pixel_center: float = PIXEL_CENTER
) -> NDArray[np.float64]:
    """``(H, W, 3)`` camera-frame points of a depth map, one through each pixel.

    A pixel without a depth return (0 or non-finite) gives the point its depth gives (the origin for 0,
    non-finite coordinates for NaN): mask with ``np.isfinite(depth) & (depth > 0)``.

    Args:
        depth: ``(H, W)`` or ``(H, W, 1)`` distances along the camera's z axis.
        intrinsics: the pinhole matrix (9 values, flattened or not).
        pixel_center: where in each pixel the ray passes (``0.5``: its centre; ``0.0``: its top-left corner).

    Raises:
        ValueError: for a depth map of another shape.
    """
    k = np.asarray(intrinsics, dtype=np.float64).reshape(3, 3)
    z = np.asarray(depth, dtype=np.float64)
    if z.ndim == 3 and z.shape[-1] == 1:
        z = z[..., 0]
    if z.ndim != 2:
        raise ValueError(f"A depth map is (H, W) or (H, W, 1); got shape {z.shape}.")
    v, u = np.mgrid[0 : z.shape[0], 0 : z.shape[1]].astype(np.float64) + pixel_center
    x = (u - k[0, 2]) * z / k[0, 0]
    y = (v - k[1, 2]) * z / k[1, 1]
    return np.stack([x, y, z], axis=-1)


def normal_map(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Unit surface normals ``(H, W, 3)`` of a point map (central differences), oriented towards the camera.

    Args:
        points: ``(H, W, 3)`` camera-frame points (:func:`back_project`).

    Returns:
        Zeros where the neighbours give no normal (a degenerate patch).
    """
    pad = np.pad(points, ((1, 1), (1, 1), (0, 0)), mode="edge")
    du = pad[1:-1, 2:] - pad[1:-1, :-2]
    dv = pad[2:, 1:-1] - pad[:-2, 1:-1]
    n = np.cross(du, dv)
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    n = np.where(norm > 1e-12, n / np.maximum(norm, 1e-12), 0.0)
    facing = np.sum(n * points, axis=-1, keepdims=True) > 0  # outward normals point back at the camera
    return np.where(facing, -n, n)
