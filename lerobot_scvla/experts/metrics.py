"""Scores of the experts against privileged labels, and the simple baselines they are compared with.

* :func:`hit_rates`: the share of scenes whose first ``k`` contact points include one on the affordance
  region (top-1 / top-5 hit rate).
* :func:`angle_errors`: the angle between a predicted up direction and the inward normal ``-n``.
* Baselines that see the same view: :func:`blob_centre_pixels` (the centre of the object's depth blob),
  :func:`random_object_pixels`, :func:`camera_ray_up` (approach along the viewing ray),
  :func:`pixel_normal_up` (the central-difference normal at the pixel) and
  :class:`NearestPlaneBaseline` (the normal of the nearest dominant plane of the object's point cloud).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.experts.views import RGBDView
from lerobot_scvla.pose import angle_deg


def hit_rates(
    picks: Sequence[NDArray[np.integer]], masks: Sequence[NDArray[np.bool_]], ks: Sequence[int] = (1, 5)
) -> dict[int, float]:
    """Per ``k``: the fraction of scenes where one of the first ``k`` picked pixels lies in the mask.

    Args:
        picks: per scene, ``(m, 2)`` ``(u, v)`` pixels, best first (a scene with none is a miss).
        masks: per scene, the ``(H, W)`` region mask.
        ks: the cut-offs.

    Raises:
        ValueError: for mismatched lengths or an empty list.
    """
    if len(picks) != len(masks):
        raise ValueError(f"{len(picks)} pick lists for {len(masks)} masks.")
    if not picks:
        raise ValueError("No scenes to score.")
    out = {}
    for k in ks:
        hits = 0
        for p, m in zip(picks, masks, strict=True):
            p = np.asarray(p, dtype=np.int64).reshape(-1, 2)[:k]
            hits += int(bool(p.size) and bool(np.any(m[p[:, 1], p[:, 0]])))
        out[int(k)] = hits / len(picks)
    return out


def angle_errors(ups: NDArray[np.floating], normals: NDArray[np.floating]) -> NDArray[np.float64]:
    """``(N,)`` degrees between each up direction and ``-normal`` (``normal`` outward)."""
    return np.atleast_1d(np.asarray(angle_deg(np.asarray(ups), -np.asarray(normals)), dtype=np.float64))


def blob_centre_pixels(view: RGBDView, k: int = 1) -> NDArray[np.int64]:
    """The object's depth-blob centre (snapped to the blob), then ``k - 1`` points on a cross around it.

    The cross arms are a quarter of the blob's bounding box; each point is snapped to the nearest blob pixel.
    """
    vs, us = np.nonzero(view.valid)
    if len(us) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    cu, cv = float(us.mean()), float(vs.mean())
    du, dv = (us.max() - us.min()) / 4.0, (vs.max() - vs.min()) / 4.0
    offsets = [(0, 0), (du, 0), (-du, 0), (0, dv), (0, -dv), (du, dv), (-du, -dv), (du, -dv), (-du, dv)]
    out: list[tuple[int, int]] = []
    for ou, ov in offsets:
        if len(out) >= k:
            break
        u = int(np.clip(round(cu + ou), 0, view.width - 1))
        v = int(np.clip(round(cv + ov), 0, view.height - 1))
        out.append(view.nearest_valid(u, v))
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)


def random_object_pixels(view: RGBDView, k: int, rng: np.random.Generator) -> NDArray[np.int64]:
    """``k`` distinct object pixels drawn uniformly."""
    vs, us = np.nonzero(view.valid)
    if len(us) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    idx = rng.choice(len(us), size=min(k, len(us)), replace=False)
    return np.stack([us[idx], vs[idx]], axis=1).astype(np.int64)


def camera_ray_up(view: RGBDView, u: int, v: int) -> NDArray[np.float64]:
    """Up along the camera ray through pixel ``(u, v)`` (approach straight from the camera)."""
    p = view.points[v, u]
    if np.linalg.norm(p) < 1e-9:
        return np.array([0.0, 0.0, 1.0])
    return p / np.linalg.norm(p)


def pixel_normal_up(view: RGBDView, u: int, v: int) -> NDArray[np.float64]:
    """Up = minus the central-difference normal at ``(u, v)`` (the depth stand-in expert's rule)."""
    n = view.normals[v, u]
    if np.linalg.norm(n) < 1e-9:
        return camera_ray_up(view, u, v)
    return -n / np.linalg.norm(n)


class NearestPlaneBaseline:
    """Up = minus the normal of the dominant object plane nearest to the contact point.

    The object's point cloud is segmented into up to ``max_planes`` planes by sequential RANSAC; a contact
    point takes the plane it is closest to (its inlier distance), so a flat front face, a lid or a side gives
    its normal wherever the contact lies on it.

    Args:
        view: the view.
        rng: the RANSAC draws.
        max_planes: planes to extract.
        iterations: RANSAC hypotheses per plane.
        tolerance: inlier distance, as a fraction of the object's extent.
        min_inliers: a plane needs this fraction of the object's points.
    """

    def __init__(
        self,
        view: RGBDView,
        rng: np.random.Generator,
        max_planes: int = 6,
        iterations: int = 200,
        tolerance: float = 0.01,
        min_inliers: float = 0.03,
    ):
        self.view = view
        pts = view.points[view.valid]
        self.planes: list[tuple[NDArray[np.float64], float]] = []
        if len(pts) < 3:
            return
        extent = float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))
        tol = tolerance * max(extent, 1e-6)
        remaining = pts
        for _ in range(max_planes):
            if len(remaining) < max(3, min_inliers * len(pts)):
                break
            best, best_count = None, 0
            for _ in range(iterations):
                a, b, c = remaining[rng.choice(len(remaining), 3, replace=False)]
                n = np.cross(b - a, c - a)
                norm = np.linalg.norm(n)
                if norm < 1e-12:
                    continue
                n /= norm
                count = int(np.sum(np.abs((remaining - a) @ n) < tol))
                if count > best_count:
                    best, best_count = (n, float(n @ a)), count
            if best is None or best_count < min_inliers * len(pts):
                break
            n, d = best
            inliers = np.abs(remaining @ n - d) < tol
            q = remaining[inliers]  # refit by PCA on the inliers
            centre = q.mean(axis=0)
            n = np.linalg.svd(q - centre, full_matrices=False)[2][-1]
            if n @ centre > 0:  # outward: towards the camera
                n = -n
            self.planes.append((n, float(n @ centre)))
            remaining = remaining[~inliers]

    def up(self, u: int, v: int) -> NDArray[np.float64]:
        """Up at pixel ``(u, v)``: minus the normal of the nearest plane (camera ray if no plane)."""
        if not self.planes:
            return camera_ray_up(self.view, u, v)
        p = self.view.points[v, u]
        dists = [abs(float(n @ p) - d) for n, d in self.planes]
        return -self.planes[int(np.argmin(dists))][0]
