"""A part's affordance region and movable face, from its hulls (the rule the loader applies).

The pull direction ``n`` (:func:`pull_direction`) is the slide axis (prismatic) or, for a hinge, the mean
direction in which the link's far half (vertices with at least half the largest lever) moves as the joint
opens. Among the link's hull faces whose normal is within :data:`REGION_ANGLE_DEG` of ``n``, those within
:data:`FACE_DEPTH` (of the object radius) of the outermost one along ``n`` are kept, and the largest group of
parallel faces among them is the movable face: its normal is the part's ``normal``, and its faces, rasterized
into rectangles (:data:`GRID` cells along the longer side), minus a hinge strip of :data:`HINGE_STRIP` of the
face's largest lever (revolute), are the region (:func:`movable_face`).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.base import OBJECT_RADIUS, Rect, vec3
from lerobot_scvla.sim.objects.mesh import Mesh

REGION_ANGLE_DEG = 20.0
"""Hull faces within this angle of the pull direction can be the movable face."""
FACE_DEPTH = 0.02
"""Faces within this (times the object radius) of the outermost one along the pull direction are kept."""
HINGE_STRIP = 0.2
"""A hinged part's region leaves out points closer to the hinge than this fraction of the face's reach."""
GRID = 32
"""Cells along the longer side of the movable face when it is rasterized into rectangles."""


def pull_direction(
    meshes: list[Mesh], revolute: bool, axis: NDArray[np.float64], origin: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The unit direction a pull opens the part along (see the module), ``axis`` unit, object frame."""
    verts = np.concatenate([m.vertices for m in meshes])
    if not revolute:
        return axis
    rel = verts - origin
    vel = np.cross(axis, rel)
    lever = np.linalg.norm(vel, axis=1)
    far = lever >= 0.5 * lever.max()
    n_est = vel[far].sum(0)
    if np.linalg.norm(n_est) < 1e-6 * far.sum():
        n_est = vel[np.argmax(lever)]
    return n_est / np.linalg.norm(n_est)


def _facets(m: Mesh) -> list[tuple[NDArray[np.float64], float, NDArray[np.float64]]]:
    """``(normal, offset, polygon vertices)`` of each face of a hull (polygons ordered, convex)."""
    out = []
    scale = max(float(np.ptp(m.vertices, axis=0).max()), 1e-9)
    for p in m.planes:
        n, d = p[:3], p[3]
        on = m.vertices[np.abs(m.vertices @ n - d) < 1e-6 * scale + 1e-9]
        if on.shape[0] < 3:
            continue
        out.append((n, float(d), on))
    return out


def _polygon_2d(
    pts: NDArray[np.float64], u: NDArray[np.float64], v: NDArray[np.float64]
) -> NDArray[np.float64]:
    q = np.stack([pts @ u, pts @ v], 1)
    c = q.mean(0)
    order = np.argsort(np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]))
    return q[order]


def _inside(poly: NDArray[np.float64], pts: NDArray[np.float64], eps: float) -> NDArray[np.bool_]:
    """Points ``(K, 2)`` inside a convex counter-clockwise polygon (``eps`` inwards tolerance)."""
    ok = np.ones(pts.shape[0], dtype=bool)
    for k in range(poly.shape[0]):
        a, b = poly[k], poly[(k + 1) % poly.shape[0]]
        e = b - a
        ok &= (e[0] * (pts[:, 1] - a[1]) - e[1] * (pts[:, 0] - a[0])) >= -eps * np.linalg.norm(e)
    return ok


def movable_face(
    meshes: list[Mesh],
    n_est: NDArray[np.float64],
    axis: NDArray[np.float64],
    origin: NDArray[np.float64],
    revolute: bool,
) -> tuple[list[Rect], NDArray[np.float64], float]:
    """The region rectangles, the movable face's normal and its largest lever (see the module's rule)."""
    cos_max = math.cos(math.radians(REGION_ANGLE_DEG))
    cands = [f for m in meshes for f in _facets(m) if f[0] @ n_est >= cos_max]
    if not cands:
        return [], n_est, 0.0
    reach_out = [float((f[2] @ n_est).max()) for f in cands]
    top = max(reach_out)
    cands = [f for f, r in zip(cands, reach_out, strict=True) if r >= top - FACE_DEPTH * OBJECT_RADIUS]
    # The largest group of parallel faces.
    groups: list[list] = []
    for f in cands:
        for gr in groups:
            if f[0] @ gr[0][0] > math.cos(math.radians(0.5)):
                gr.append(f)
                break
        else:
            groups.append([f])

    def area(f) -> float:
        n = f[0]
        u = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        poly = _polygon_2d(f[2], u, np.cross(n, u))
        x, y = poly[:, 0], poly[:, 1]
        return 0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))

    best = max(groups, key=lambda gr: sum(area(f) for f in gr))
    weights = np.array([area(f) for f in best]) + 1e-12
    normal = (np.array([f[0] for f in best]) * weights[:, None]).sum(0)
    normal /= np.linalg.norm(normal)
    # In-plane axes: u along the hinge (so strips across it are cut cleanly), else any.
    u = axis - (axis @ normal) * normal if revolute else np.zeros(3)
    if np.linalg.norm(u) < 1e-3:
        u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    pts_all = np.concatenate([f[2] for f in best])

    def lever_of(p: NDArray[np.float64]) -> NDArray[np.float64]:
        rel = p - origin
        return np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)

    reach = float(lever_of(pts_all).max()) if revolute else 0.0
    strip = HINGE_STRIP * reach
    q_all = np.stack([pts_all @ u, pts_all @ v], 1)
    lo, hi = q_all.min(0), q_all.max(0)
    size = float((hi - lo).max())
    if size <= 1e-9:
        return [], normal, reach
    h = size / GRID
    nu, nv = max(1, int(math.ceil((hi[0] - lo[0]) / h))), max(1, int(math.ceil((hi[1] - lo[1]) / h)))
    rects: list[Rect] = []
    for f in best:
        nf, df = f[0], f[1]
        poly = _polygon_2d(f[2], u, v)
        if _signed_area(poly) < 0:
            poly = poly[::-1]
        cu = lo[0] + (np.arange(nu) + 0.5) * h
        cv = lo[1] + (np.arange(nv) + 0.5) * h
        gu, gv = np.meshgrid(cu, cv, indexing="ij")
        ok = np.ones(gu.shape, dtype=bool)
        corners = [(du, dv) for du in (-0.5, 0.5) for dv in (-0.5, 0.5)] + [(0.0, 0.0)]
        for du, dv in corners:
            q = np.stack([(gu + du * h).ravel(), (gv + dv * h).ravel()], 1)
            ok &= _inside(poly, q, 1e-9).reshape(gu.shape)
            if revolute:
                p3 = _lift(q, u, v, nf, df)
                ok &= (lever_of(p3) >= strip).reshape(gu.shape)
        for i0, i1, j0, j1 in _merge_cells(ok):
            uc = lo[0] + (i0 + i1) / 2.0 * h
            vc = lo[1] + (j0 + j1) / 2.0 * h
            c = _lift(np.array([[uc, vc]]), u, v, nf, df)[0]
            uf = u - (u @ nf) * nf
            rects.append(
                Rect(
                    vec3(c), vec3(nf), vec3(uf / np.linalg.norm(uf)), (i1 - i0) / 2.0 * h, (j1 - j0) / 2.0 * h
                )
            )
    return rects, normal, reach


def _signed_area(poly: NDArray[np.float64]) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def _lift(q: NDArray[np.float64], u, v, nf, df) -> NDArray[np.float64]:
    """In-plane coordinates ``(K, 2)`` back onto the plane ``nf·x = df`` along the face normal."""
    p = np.outer(q[:, 0], u) + np.outer(q[:, 1], v)
    w = (df - p @ nf) / max(float(nf @ np.cross(u, v)), 1e-9)
    return p + np.outer(w, np.cross(u, v))


def _merge_cells(ok: NDArray[np.bool_]) -> list[tuple[int, int, int, int]]:
    """Rectangles ``(i0, i1, j0, j1)`` covering the true cells (runs along ``j``, merged along ``i``)."""
    out: list[tuple[int, int, int, int]] = []
    open_runs: dict[tuple[int, int], int] = {}
    for i in range(ok.shape[0] + 1):
        runs = set()
        if i < ok.shape[0]:
            j = 0
            while j < ok.shape[1]:
                if ok[i, j]:
                    k = j
                    while k < ok.shape[1] and ok[i, k]:
                        k += 1
                    runs.add((j, k))
                    j = k
                else:
                    j += 1
        for run in list(open_runs):
            if run not in runs:
                out.append((open_runs.pop(run), i, run[0], run[1]))
        for run in runs:
            open_runs.setdefault(run, i)
    return out


__all__ = ["FACE_DEPTH", "GRID", "HINGE_STRIP", "REGION_ANGLE_DEG", "movable_face", "pull_direction"]
