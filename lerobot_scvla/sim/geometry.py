"""Exact ray casting against a scene's primitives in NumPy (no simulator): the labels' view of the geometry.

:func:`posed_geometry` places every primitive of a :class:`~lerobot_scvla.sim.spec.SceneSpec` in the world at
a joint configuration; :func:`raycast` returns each ray's first hit, the link it belongs to and the surface
normal. A ray that starts inside a primitive hits it at distance 0 with normal ``-direction`` (as PhysX does).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.sim.objects.base import Box, Cylinder, Primitive
from lerobot_scvla.sim.objects.mesh import Mesh
from lerobot_scvla.sim.spec import SceneSpec

BASE_LINK = -1
"""Link index of the static base in hits and masks."""
NO_LINK = -2
"""Link index of "nothing hit"."""

_CHUNK = 1024


@dataclass(frozen=True)
class PosedGeometry:
    """Primitives of a scene at one joint configuration, grouped by link.

    Every primitive is axis-aligned in its link's frame, so a ray is moved into each link frame once.

    Attributes:
        link_rot: ``(L, 3, 3)`` world-from-link rotations (row 0 is the base).
        link_trans: ``(L, 3)`` world-from-link translations.
        link_ids: ``(L,)`` the link index of each row: :data:`BASE_LINK`, then part indices.
        box_row: ``(B,)`` the row in ``link_*`` of each box.
        box_center: ``(B, 3)`` centres in the link frame.
        box_half: ``(B, 3)`` half extents.
        cyl_row: ``(C,)`` the link row of each cylinder.
        cyl_center: ``(C, 3)`` centres in the link frame.
        cyl_radius: ``(C,)``.
        cyl_half: ``(C,)`` half lengths.
        cyl_axis: ``(C,)`` axis index in the link frame.
        mesh_row: ``(M,)`` the link row of each convex mesh (PartNet-Mobility objects; empty otherwise).
        mesh_planes: ``(M, P, 4)`` each mesh's half-spaces ``n·x <= d`` in its link frame, padded with
            ``(0, 0, 0, 1)`` (no constraint).
        mesh_center: ``(M, 3)`` the centre of each mesh's bounding sphere (link frame).
        mesh_radius: ``(M,)`` its radius.
    """

    link_rot: NDArray[np.float64]
    link_trans: NDArray[np.float64]
    link_ids: NDArray[np.int64]
    box_row: NDArray[np.int64]
    box_center: NDArray[np.float64]
    box_half: NDArray[np.float64]
    cyl_row: NDArray[np.int64]
    cyl_center: NDArray[np.float64]
    cyl_radius: NDArray[np.float64]
    cyl_half: NDArray[np.float64]
    cyl_axis: NDArray[np.int64]
    mesh_row: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    mesh_planes: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 1, 4)))
    mesh_center: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
    mesh_radius: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def bounding_radius(self) -> float:
        """The radius of a world sphere about the origin that contains every primitive."""
        bc = (
            np.einsum("bij,bj->bi", self.link_rot[self.box_row], self.box_center)
            + self.link_trans[self.box_row]
        )
        cc = (
            np.einsum("cij,cj->ci", self.link_rot[self.cyl_row], self.cyl_center)
            + self.link_trans[self.cyl_row]
        )
        mc = (
            np.einsum("mij,mj->mi", self.link_rot[self.mesh_row], self.mesh_center)
            + self.link_trans[self.mesh_row]
        )
        reach = np.concatenate(
            [
                np.linalg.norm(bc, axis=1) + np.linalg.norm(self.box_half, axis=1),
                np.linalg.norm(cc, axis=1) + np.hypot(self.cyl_radius, self.cyl_half),
                np.linalg.norm(mc, axis=1) + self.mesh_radius,
            ]
        )
        return float(reach.max()) if reach.size else 0.0


def posed_geometry(spec: SceneSpec, qpos: ArrayLike | None = None) -> PosedGeometry:
    """The scene's primitives in the world at ``qpos`` (default: the initial configuration)."""
    q = np.asarray(spec.qpos if qpos is None else qpos, dtype=np.float64)
    rots, trans, ids = [spec.object_rotation], [np.zeros(3)], [BASE_LINK]
    groups: list[tuple[Primitive, ...]] = [spec.obj.base]
    for i, part in enumerate(spec.obj.parts):
        rot, t = spec.part_pose_world(i, float(q[i]))
        rots.append(rot), trans.append(t), ids.append(i), groups.append(part.shapes)
    boxes = [(row, p) for row, g in enumerate(groups) for p in g if isinstance(p, Box)]
    cyls = [(row, p) for row, g in enumerate(groups) for p in g if isinstance(p, Cylinder)]
    meshes = [(row, p) for row, g in enumerate(groups) for p in g if isinstance(p, Mesh)]
    n_planes = max([m.planes.shape[0] for _, m in meshes], default=1)
    planes = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (len(meshes), n_planes, 1))
    centers, radii = np.zeros((len(meshes), 3)), np.zeros(len(meshes))
    for k, (_, m) in enumerate(meshes):
        planes[k, : m.planes.shape[0]] = m.planes
        lo, hi = m.aabb()
        centers[k] = (lo + hi) / 2.0
        radii[k] = np.linalg.norm(m.vertices - centers[k], axis=1).max()
    return PosedGeometry(
        link_rot=np.array(rots),
        link_trans=np.array(trans),
        link_ids=np.array(ids, dtype=np.int64),
        box_row=np.array([r for r, _ in boxes], dtype=np.int64),
        box_center=np.array([p.center for _, p in boxes], dtype=np.float64).reshape(-1, 3),
        box_half=np.array([p.half_size for _, p in boxes], dtype=np.float64).reshape(-1, 3),
        cyl_row=np.array([r for r, _ in cyls], dtype=np.int64),
        cyl_center=np.array([p.center for _, p in cyls], dtype=np.float64).reshape(-1, 3),
        cyl_radius=np.array([p.radius for _, p in cyls], dtype=np.float64),
        cyl_half=np.array([p.half_length for _, p in cyls], dtype=np.float64),
        cyl_axis=np.array([p.axis for _, p in cyls], dtype=np.int64),
        mesh_row=np.array([r for r, _ in meshes], dtype=np.int64),
        mesh_planes=planes,
        mesh_center=centers,
        mesh_radius=radii,
    )


@dataclass(frozen=True)
class RayHits:
    """First hits of a batch of rays.

    Attributes:
        distance: ``(N,)`` distance along the ray (``inf`` when nothing was hit).
        point: ``(N, 3)`` hit points (NaN when nothing was hit).
        normal: ``(N, 3)`` outward unit surface normals at the hit (world frame; zero when nothing was hit).
        link: ``(N,)`` :data:`BASE_LINK`, a part index, or :data:`NO_LINK`.
    """

    distance: NDArray[np.float64]
    point: NDArray[np.float64]
    normal: NDArray[np.float64]
    link: NDArray[np.int64]

    @property
    def hit(self) -> NDArray[np.bool_]:
        """Whether each ray hit anything."""
        return self.link != NO_LINK


def _ray_boxes(ol: NDArray, dl: NDArray, h: NDArray) -> tuple[NDArray, NDArray]:
    """``(t, normal_local)`` for rays already in each box's frame, ``(N, B, 3)``: ``t`` is inf on a miss."""
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / dl
        t1 = (-h - ol) * inv
        t2 = (h - ol) * inv
    parallel = np.abs(dl) < 1e-12
    inside_slab = np.abs(ol) <= h
    t_lo = np.where(parallel, np.where(inside_slab, -np.inf, np.inf), np.minimum(t1, t2))
    t_hi = np.where(parallel, np.where(inside_slab, np.inf, -np.inf), np.maximum(t1, t2))
    tmin = t_lo.max(axis=-1)
    tmax = t_hi.min(axis=-1)
    axis = t_lo.argmax(axis=-1)
    hit = (tmax >= np.maximum(tmin, 0.0)) & (tmin < np.inf)
    inside = hit & (tmin < 0.0)
    t = np.where(hit, np.maximum(tmin, 0.0), np.inf)
    dl_ax = np.take_along_axis(dl, axis[..., None], axis=-1)[..., 0]
    n_local = np.zeros_like(dl)
    np.put_along_axis(n_local, axis[..., None], -np.sign(dl_ax)[..., None], axis=-1)
    n_local = np.where(inside[..., None], -dl, n_local)
    return t, n_local


def _ray_cylinders(
    ol: NDArray, dl: NDArray, radius: NDArray, half: NDArray, axis: NDArray
) -> tuple[NDArray, NDArray]:
    """``(t, normal_local)`` for rays in each cylinder's link frame, ``(N, C, 3)``."""
    c = radius.shape[0]
    onehot = np.zeros((1, c, 3))
    onehot[0, np.arange(c), axis] = 1.0
    oa = np.sum(ol * onehot, axis=-1)
    da = np.sum(dl * onehot, axis=-1)
    orad = ol * (1.0 - onehot)
    drad = dl * (1.0 - onehot)
    r = radius[None]
    hl = half[None]
    a = np.sum(drad * drad, axis=-1)
    b = 2.0 * np.sum(orad * drad, axis=-1)
    cc = np.sum(orad * orad, axis=-1) - r * r
    disc = b * b - 4.0 * a * cc
    small = a < 1e-12
    with np.errstate(divide="ignore", invalid="ignore"):
        sq = np.sqrt(np.maximum(disc, 0.0))
        c0 = np.where(small, np.where(cc <= 0.0, -np.inf, np.inf), (-b - sq) / (2.0 * a))
        c1 = np.where(small, np.where(cc <= 0.0, np.inf, -np.inf), (-b + sq) / (2.0 * a))
        c0 = np.where(~small & (disc < 0.0), np.inf, c0)
        c1 = np.where(~small & (disc < 0.0), -np.inf, c1)
        pa = np.abs(da) < 1e-12
        s1 = (-hl - oa) / da
        s2 = (hl - oa) / da
    inside_cap = np.abs(oa) <= hl
    s0 = np.where(pa, np.where(inside_cap, -np.inf, np.inf), np.minimum(s1, s2))
    s_hi = np.where(pa, np.where(inside_cap, np.inf, -np.inf), np.maximum(s1, s2))
    tmin = np.maximum(c0, s0)
    tmax = np.minimum(c1, s_hi)
    hit = (tmax >= np.maximum(tmin, 0.0)) & (tmin < np.inf)
    inside = hit & (tmin < 0.0)
    t = np.where(hit, np.maximum(tmin, 0.0), np.inf)
    from_side = c0 >= s0
    p_local = ol + np.where(np.isfinite(t), t, 0.0)[..., None] * dl
    n_side = p_local * (1.0 - onehot)
    n_side = n_side / np.maximum(np.linalg.norm(n_side, axis=-1, keepdims=True), 1e-12)
    n_cap = onehot * (-np.sign(da))[..., None]
    n_local = np.where(from_side[..., None], n_side, n_cap)
    n_local = np.where(inside[..., None], -dl, n_local)
    return t, n_local


def _ray_convex(ol: NDArray, dl: NDArray, planes: NDArray) -> tuple[NDArray, NDArray]:
    """``(t, normal_local)`` of rays in each convex mesh's link frame ``(N, M, 3)``; planes ``(M, P, 4)``.

    A ray meets a convex polyhedron where it has entered every half-space and left none (Kay-Kajiya slabs).
    """
    n, d = planes[None, :, :, :3], planes[None, :, :, 3]
    den = np.einsum("nmpk,nmk->nmp", np.broadcast_to(n, (ol.shape[0], *n.shape[1:])), dl)
    num = d - np.einsum("nmpk,nmk->nmp", np.broadcast_to(n, (ol.shape[0], *n.shape[1:])), ol)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    entering = den < -1e-12
    exiting = den > 1e-12
    missed = (~entering & ~exiting & (num < 0.0)).any(axis=-1)  # parallel to a face and outside it
    t_in = np.where(entering, t, -np.inf)
    t_out = np.where(exiting, t, np.inf).min(axis=-1)
    tmin = t_in.max(axis=-1)
    face = t_in.argmax(axis=-1)
    hit = ~missed & (t_out >= np.maximum(tmin, 0.0)) & (tmin < np.inf)
    inside = hit & (tmin < 0.0)
    t_hit = np.where(hit, np.maximum(tmin, 0.0), np.inf)
    n_local = planes[np.arange(planes.shape[0])[None, :], face, :3]
    n_local = np.where(inside[..., None], -dl, n_local)
    return t_hit, n_local


def raycast(
    geom: PosedGeometry, origins: ArrayLike, directions: ArrayLike, max_distance: ArrayLike = np.inf
) -> RayHits:
    """First hits of rays ``origins + s * directions`` (``directions`` unit), ``0 <= s <= max_distance``.

    Args:
        geom: the posed primitives.
        origins: ``(N, 3)`` or ``(3,)``.
        directions: ``(N, 3)`` unit directions.
        max_distance: scalar or ``(N,)``.
    """
    d_all = np.atleast_2d(np.asarray(directions, dtype=np.float64))
    o_all = np.broadcast_to(np.asarray(origins, dtype=np.float64), d_all.shape)
    n = d_all.shape[0]
    max_d = np.broadcast_to(np.asarray(max_distance, dtype=np.float64), (n,))
    dist = np.full(n, np.inf)
    normal = np.zeros((n, 3))
    link = np.full(n, NO_LINK, dtype=np.int64)
    # Rays that miss the bounding sphere of all primitives are skipped.
    radius = geom.bounding_radius()
    along = np.sum(-o_all * d_all, axis=1)
    closest = np.linalg.norm(o_all + np.maximum(along, 0.0)[:, None] * d_all, axis=1)
    candidates = np.flatnonzero(closest <= radius + 1e-6)
    n_box = geom.box_row.shape[0]
    prim_row = np.concatenate([geom.box_row, geom.cyl_row, geom.mesh_row])
    chunk = _CHUNK
    if geom.mesh_row.shape[0]:  # keep the (rays x meshes x planes) arrays to a few million entries
        chunk = int(np.clip(2_000_000 // (geom.mesh_row.shape[0] * geom.mesh_planes.shape[1]), 16, _CHUNK))
    for s in range(0, candidates.size, chunk):
        sl = candidates[s : s + chunk]
        o, d = o_all[sl], d_all[sl]
        # Rays in every link frame: R^T (o - t), R^T d.
        o_link = np.einsum("lji,nlj->nli", geom.link_rot, o[:, None, :] - geom.link_trans[None])
        d_link = np.einsum("lji,nj->nli", geom.link_rot, d)
        ts, ns = [], []
        if n_box:
            t, nl = _ray_boxes(
                o_link[:, geom.box_row] - geom.box_center[None], d_link[:, geom.box_row], geom.box_half[None]
            )
            ts.append(t), ns.append(nl)
        if geom.cyl_row.shape[0]:
            t, nl = _ray_cylinders(
                o_link[:, geom.cyl_row] - geom.cyl_center[None],
                d_link[:, geom.cyl_row],
                geom.cyl_radius,
                geom.cyl_half,
                geom.cyl_axis,
            )
            ts.append(t), ns.append(nl)
        if geom.mesh_row.shape[0]:
            t, nl = _ray_convex(o_link[:, geom.mesh_row], d_link[:, geom.mesh_row], geom.mesh_planes)
            ts.append(t), ns.append(nl)
        if not ts:
            continue
        t_all = np.concatenate(ts, axis=1)
        n_all = np.concatenate(ns, axis=1)
        best = np.argmin(t_all, axis=1)
        rows = np.arange(t_all.shape[0])
        tb = t_all[rows, best]
        ok = np.isfinite(tb) & (tb <= max_d[sl])
        row = prim_row[best]
        n_world = np.einsum("nij,nj->ni", geom.link_rot[row], n_all[rows, best])
        dist[sl] = np.where(ok, tb, np.inf)
        normal[sl] = np.where(ok[:, None], n_world, 0.0)
        link[sl] = np.where(ok, geom.link_ids[row], NO_LINK)
    point = np.where(
        np.isfinite(dist)[:, None], o_all + np.where(np.isfinite(dist), dist, 0.0)[:, None] * d_all, np.nan
    )
    return RayHits(dist, point, normal, link)
