"""A part's affordance region: the surface of its hulls that a pull along the surface normal opens.

As Where2Act samples interaction points on the movable part's visible surface, the region is sampled from the
part's own (collision) surface, not taken from one face:

1. A hull face is a candidate where a pull along its outward normal ``n`` opens the part: ``n`` is within
   :data:`REGION_ANGLE_DEG` of the direction the face's centre moves as the joint opens (the slide axis, or
   ``axis x (centre - origin)`` for a hinge).
2. Candidate faces are rasterized into square cells (:data:`GRID` along the part's largest extent, at least
   three across a narrower face; slivers under :data:`MIN_FACE` are left out); a cell is
   kept when an approach to its centre along ``-n`` from outside the object meets this face first: nothing
   else (the base, another part, another piece of this part) covers it at the closed state.
3. For a hinge, cells nearer the hinge than :data:`HINGE_STRIP` of the farthest kept cell's lever are dropped.
4. The part's ``normal`` (the movable plane's, used by the rotation labels) is the area-weighted mean normal
   of the largest set of kept cells within :data:`REGION_ANGLE_DEG` of one face's normal; the region is the
   kept cells within that angle of it, merged into rectangles.

Which of these cells a scene's camera sees is decided per scene (the oracle and the builders prefer visible
contacts), since the region lives in the part's frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.base import Rect, vec3
from lerobot_scvla.sim.objects.mesh import Mesh

REGION_ANGLE_DEG = 20.0
"""A face is in the region if its normal is within this angle of its opening direction and of the normal."""
HINGE_STRIP = 0.2
"""A hinged part's region leaves out points closer to the hinge than this fraction of its reach."""
GRID = 32
"""Cells along the part's largest extent when its faces are rasterized (narrower faces get finer cells)."""
MIN_FACE = 0.002
"""Faces narrower than this fraction of the part's largest extent (slivers) are left out."""


@dataclass(frozen=True)
class Region:
    """A part's affordance region.

    Attributes:
        rects: the region's rectangles (object frame, closed state).
        normal: the movable plane's outward normal.
        reach: a hinged part's largest lever over the region (0 for a slider).
    """

    rects: tuple[Rect, ...]
    normal: NDArray[np.float64]
    reach: float


@dataclass
class _Face:
    normal: NDArray[np.float64]
    offset: float
    u: NDArray[np.float64]
    v: NDArray[np.float64]
    lo: NDArray[np.float64]
    shape: tuple[int, int]
    first: int  # index of its first cell in the flat cell arrays
    cell: float  # its cells' side


def _facets(m: Mesh) -> list[tuple[NDArray[np.float64], float, NDArray[np.float64]]]:
    """``(normal, offset, vertices on the face)`` of each face of a hull."""
    out = []
    scale = max(float(np.ptp(m.vertices, axis=0).max()), 1e-9)
    for p in m.planes:
        on = m.vertices[np.abs(m.vertices @ p[:3] - p[3]) < 1e-6 * scale + 1e-9]
        if on.shape[0] >= 3:
            out.append((p[:3], float(p[3]), on))
    return out


def _ccw_polygon(q: NDArray[np.float64]) -> NDArray[np.float64]:
    c = q.mean(0)
    return q[np.argsort(np.arctan2(q[:, 1] - c[1], q[:, 0] - c[0]))]


def _inside(poly: NDArray[np.float64], pts: NDArray[np.float64], eps: float) -> NDArray[np.bool_]:
    """Points ``(K, 2)`` inside a convex counter-clockwise polygon (``eps`` tolerance outwards)."""
    ok = np.ones(pts.shape[0], dtype=bool)
    for k in range(poly.shape[0]):
        a, b = poly[k], poly[(k + 1) % poly.shape[0]]
        e = b - a
        ok &= (e[0] * (pts[:, 1] - a[1]) - e[1] * (pts[:, 0] - a[0])) >= -eps * np.linalg.norm(e)
    return ok


def _in_plane_axis(normal: NDArray[np.float64], axis: NDArray[np.float64], revolute: bool) -> NDArray:
    u = axis - (axis @ normal) * normal if revolute else np.zeros(3)
    if np.linalg.norm(u) < 1e-3:
        u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    return u / np.linalg.norm(u)


def first_hits(
    meshes: list[Mesh], owner: NDArray[np.int64], origins: NDArray[np.float64], dirs: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Each ray's first hit among convex ``meshes``: ``(distance (inf if none), owner of the mesh hit (-1))``.

    The labels' slab test (a ray meets a convex hull where it has entered every half-space and left none),
    with a bounding-sphere pre-test per mesh.
    """
    n = origins.shape[0]
    best = np.full(n, np.inf)
    who = np.full(n, -1, dtype=np.int64)
    for k, m in enumerate(meshes):
        lo, hi = m.aabb()
        c = (lo + hi) / 2.0
        r = float(np.linalg.norm(m.vertices - c, axis=1).max()) + 1e-9
        rel = c - origins
        along = np.einsum("ij,ij->i", rel, dirs)
        near = np.flatnonzero(np.einsum("ij,ij->i", rel, rel) - along**2 <= r * r)
        if not near.size:
            continue
        nrm, d = m.planes[:, :3], m.planes[:, 3]
        den = dirs[near] @ nrm.T
        num = d[None, :] - origins[near] @ nrm.T
        with np.errstate(divide="ignore", invalid="ignore"):
            t = num / den
        t_in = np.where(den < -1e-12, t, -np.inf).max(1)
        t_out = np.where(den > 1e-12, t, np.inf).min(1)
        missed = ((np.abs(den) <= 1e-12) & (num < 0)).any(1)
        hit = ~missed & (t_out >= np.maximum(t_in, 0.0)) & (t_in < np.inf)
        t_hit = np.where(hit, np.maximum(t_in, 0.0), np.inf)
        better = t_hit < best[near]
        best[near[better]] = t_hit[better]
        who[near[better]] = owner[k]
    return best, who


def surface_region(
    part: list[Mesh],
    others: list[Mesh],
    kind: str,
    axis: NDArray[np.float64],
    origin: NDArray[np.float64],
    backoff: float,
) -> Region | str:
    """The part's :class:`Region` (see the module), or why it has none.

    Args:
        part: its hulls (object frame, closed state).
        others: every other hull of the object (the base and the other parts, closed).
        kind: ``revolute`` or ``prismatic``.
        axis: the joint's unit axis.
        origin: a point on the joint's axis.
        backoff: how far out the gripper's approach starts (``SuctionConfig.approach_backoff``).
    """
    revolute = kind == "revolute"
    cos_max = math.cos(math.radians(REGION_ANGLE_DEG))
    allv = np.concatenate([m.vertices for m in part])
    size = float(np.ptp(allv, axis=0).max())
    h = size / GRID
    faces: list[_Face] = []
    centres, normals = [], []
    for m in part:
        for n, d, on in _facets(m):
            c = on.mean(0)
            if revolute:
                vel = np.cross(axis, c - origin)
                if np.linalg.norm(vel) < 1e-6 * size:
                    continue
                direction = vel / np.linalg.norm(vel)
            else:
                direction = axis
            if n @ direction < cos_max:
                continue
            u = _in_plane_axis(n, axis, revolute)
            v = np.cross(n, u)
            q = np.stack([on @ u, on @ v], 1)
            poly = _ccw_polygon(q)
            lo, hi = q.min(0), q.max(0)
            ext = hi - lo
            if ext.min() < MIN_FACE * size:
                continue
            hf = min(h, float(ext.min()) / 3.0)  # a narrow face (a handle's) still gets cells
            nu, nv = int(ext[0] // hf), int(ext[1] // hf)
            lo = lo + (ext - np.array([nu, nv]) * hf) / 2.0  # the lattice centred on the face
            gu, gv = np.meshgrid(
                lo[0] + (np.arange(nu) + 0.5) * hf, lo[1] + (np.arange(nv) + 0.5) * hf, indexing="ij"
            )
            ok = np.ones(gu.shape, dtype=bool)
            for du, dv in ((-0.5, -0.5), (-0.5, 0.5), (0.5, -0.5), (0.5, 0.5), (0.0, 0.0)):
                pts = np.stack([(gu + du * hf).ravel(), (gv + dv * hf).ravel()], 1)
                ok &= _inside(poly, pts, 1e-9).reshape(gu.shape)
            if not ok.any():
                continue
            faces.append(_Face(n, d, u, v, lo, (nu, nv), sum(len(c) for c in centres), hf))
            flat = np.stack([gu.ravel(), gv.ravel()], 1)
            centre3 = np.outer(flat[:, 0], u) + np.outer(flat[:, 1], v) + d * n
            centre3[~ok.ravel()] = np.nan
            centres.append(centre3)
            normals.append(np.broadcast_to(n, centre3.shape))
    if not faces:
        return "no surface of it faces the way it opens (a pull along a surface normal cannot open it)"
    p = np.concatenate(centres)
    nrm = np.concatenate(normals)
    keep = np.isfinite(p).all(1)
    idx = np.flatnonzero(keep)
    # From outside the whole object (not only from the backoff, which may start inside a drawer's cavity).
    far = backoff + 2.0 * max(float(np.abs(m.vertices).max()) for m in [*part, *others])
    owner = np.array([1] * len(part) + [0] * len(others), dtype=np.int64)
    dist, who = first_hits([*part, *others], owner, p[idx] + far * nrm[idx], -nrm[idx])
    reached = (who == 1) & (np.abs(dist - far) <= 1e-4 * size + 1e-7)
    keep[idx] = reached
    if not keep.any():
        return "every surface of it that faces the way it opens is covered by other parts or the base"
    reach = 0.0
    if revolute:
        rel = np.where(keep[:, None], p, 0.0) - origin
        lever = np.linalg.norm(rel - np.outer(rel @ axis, axis), axis=1)
        reach = float(lever[keep].max())
        keep &= lever >= HINGE_STRIP * reach
    # The movable plane: the largest set of kept cells within the angle of one face's normal.
    fn = np.array([f.normal for f in faces])
    counts = ((nrm[keep] @ fn.T) >= cos_max).sum(0)
    best = fn[int(np.argmax(counts))]
    near = keep & (nrm @ best >= cos_max)
    normal = nrm[near].sum(0)
    normal /= np.linalg.norm(normal)
    keep &= nrm @ normal >= cos_max
    if not keep.any():
        return "no surface of it faces the way it opens (a pull along a surface normal cannot open it)"
    rects: list[Rect] = []
    for f in faces:
        cells = keep[f.first : f.first + f.shape[0] * f.shape[1]].reshape(f.shape)
        hf = f.cell
        for i0, i1, j0, j1 in _merge_cells(cells):
            uc, vc = f.lo[0] + (i0 + i1) / 2.0 * hf, f.lo[1] + (j0 + j1) / 2.0 * hf
            c = uc * f.u + vc * f.v + f.offset * f.normal
            rects.append(Rect(vec3(c), vec3(f.normal), vec3(f.u), (i1 - i0) / 2.0 * hf, (j1 - j0) / 2.0 * hf))
    return Region(tuple(rects), normal, reach)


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


__all__ = ["GRID", "HINGE_STRIP", "MIN_FACE", "REGION_ANGLE_DEG", "Region", "first_hits", "surface_region"]
