"""The support surface (floor or table) in a depth map: the pixels an expert must not mistake for the object.

A real camera sees the object standing on something; "depth > 0" is then the whole view, not the object. The
experts remove the support the way tabletop perception does: a RANSAC plane fit. Its points are drawn from the
image's border band, where the object (centred by the camera, as in the benchmark and in most recordings)
is rare, so the dominant plane there is the support and not one of the object's own faces; every valid pixel
within a depth-relative tolerance of that plane is support. No support is found (and the view is unchanged)
when the border has no dominant plane (a cluttered shelf, an empty background), when the camera's extrinsics
are known and the plane is not horizontal (a wall, a cabinet front filling the view), or when the plane
would leave less than :data:`MIN_OBJECT_FRACTION` of the image (then the plane is what the camera looks at).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.camera import back_project

BORDER_FRACTION = 0.08
"""The band of the image the plane is fitted on, as a fraction of each side."""
RELATIVE_TOLERANCE = 0.002
"""A pixel is on the plane when its distance to it is at most this fraction of its depth (2 mm at 1 m: exact
simulated depth; a real sensor's noise may need more). Measured on three scenes of each of the 30 procedural
categories: the object mask (valid minus support) has IoU 0.998 with the true one (worst 0.977, scissors lying
flat); at 0.006 the mean is 0.985 and flat objects lose up to 19 % of their pixels."""
MIN_BORDER_SUPPORT = 0.3
"""The plane must hold at least this fraction of the border's valid pixels to count as the support."""
MIN_OBJECT_FRACTION = 0.01
"""Removing the support must leave at least this fraction of the image."""
MAX_TILT_DEG = 30.0
"""With known extrinsics, the support's normal is within this angle of the world's vertical."""
_ITERATIONS = 64
_SEED = 0


def _fit_plane(points: NDArray[np.float64]) -> tuple[NDArray[np.float64], float]:
    """Least-squares plane ``n . x + c = 0`` (unit ``n``) through ``(N, 3)`` points."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[-1]
    return normal, float(-normal @ centre)


def support_mask(
    depth: NDArray[np.floating],
    intrinsics: NDArray[np.floating],
    extrinsics: NDArray[np.floating] | None = None,
    tolerance: float = RELATIVE_TOLERANCE,
) -> NDArray[np.bool_]:
    """``(H, W)`` pixels on the support plane of a depth map (all ``False`` when there is none).

    Args:
        depth: ``(H, W)`` distance along the camera's z axis, 0 (or non-finite) where nothing was hit.
        intrinsics: ``(3, 3)`` pinhole matrix.
        extrinsics: ``(3, 4)`` world→camera ``[R | t]`` with the world's z up, when known.
        tolerance: distance to the plane, as a fraction of the pixel's depth, that still counts as on it.
    """
    d = np.asarray(depth, dtype=np.float64)
    valid = np.isfinite(d) & (d > 0)
    h, w = d.shape
    band = max(2, int(round(BORDER_FRACTION * min(h, w))))
    border = np.zeros_like(valid)
    border[:band], border[-band:], border[:, :band], border[:, -band:] = True, True, True, True
    border &= valid
    none = np.zeros_like(valid)
    if border.sum() < 16:
        return none
    points = back_project(np.where(valid, d, 0.0), intrinsics)
    sample = points[border]
    tol = tolerance * sample[:, 2]
    rng = np.random.default_rng(_SEED)
    best, best_count = None, 0
    for _ in range(_ITERATIONS):
        a, b, c = sample[rng.choice(len(sample), 3, replace=False)]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n)
        if norm < 1e-12:
            continue
        n /= norm
        inliers = np.abs((sample - a) @ n) <= tol
        count = int(inliers.sum())
        if count > best_count:
            best, best_count = inliers, count
    if best is None or best_count < MIN_BORDER_SUPPORT * len(sample):
        return none
    normal, offset = _fit_plane(sample[best])
    if extrinsics is not None:
        up_cam = np.asarray(extrinsics, dtype=np.float64).reshape(3, 4)[:, 2]  # the world's z in the camera
        if abs(float(normal @ up_cam)) < np.cos(np.radians(MAX_TILT_DEG)) * np.linalg.norm(up_cam):
            return none
    distance = np.abs(points @ normal + offset)
    support = valid & (distance <= tolerance * np.where(valid, d, 0.0))
    if (valid & ~support).mean() < MIN_OBJECT_FRACTION:
        return none
    return support


__all__ = [
    "BORDER_FRACTION",
    "MAX_TILT_DEG",
    "MIN_BORDER_SUPPORT",
    "MIN_OBJECT_FRACTION",
    "RELATIVE_TOLERANCE",
    "support_mask",
]
