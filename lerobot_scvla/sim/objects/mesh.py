"""Convex mesh primitives and the mesh files the world hands to SAPIEN.

* :class:`Mesh`: a convex polyhedron (a collision hull) in its part's frame, with the half-spaces the NumPy
  ray caster of the labels intersects (so labels and PhysX see the same solid), and optionally the visual mesh
  file it was made from (rendered with its own materials).
* :func:`unit_cylinder_obj`: a finely tessellated unit cylinder. SAPIEN's own cylinder collision is a 32-gon
  prism (0.48 % of the radius inside the true surface); the world builds cylinders from this file instead, so
  PhysX's scene queries agree with the labels' exact cylinders to 0.06 % of the radius.

Files are written once into a cache folder (``$LEROBOT_SCVLA_CACHE`` or ``~/.cache/lerobot_scvla``), named by
their content's hash, atomically, so concurrent processes share them.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.base import Colour

SHARED_VISUAL = ""
"""A :class:`Mesh`'s ``visual_file`` when another mesh renders the file it came from (one piece of a convex
decomposition): the world renders nothing for it."""
CYLINDER_SEGMENTS = 90
"""Segments of the collision cylinder: PhysX keeps all 180 vertices (120 segments are cooked down to ~68)."""


def cache_dir() -> Path:
    """The folder generated mesh files go to (created on demand; the system's temp folder if unwritable)."""
    root = os.environ.get("LEROBOT_SCVLA_CACHE") or os.path.join(
        os.environ.get("XDG_CACHE_HOME") or os.path.expanduser("~/.cache"), "lerobot_scvla"
    )
    path = Path(root) / "meshes"
    try:
        path.mkdir(parents=True, exist_ok=True)
        if os.access(path, os.W_OK):
            return path
    except OSError:
        pass
    path = Path(tempfile.gettempdir()) / "lerobot_scvla_meshes"
    path.mkdir(parents=True, exist_ok=True)
    return path


def obj_text(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> str:
    """A Wavefront OBJ of a triangle mesh (0-based ``faces``)."""
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in np.asarray(vertices, dtype=np.float64)]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in np.asarray(faces, dtype=np.int64)]
    return "\n".join(lines) + "\n"


def cached_file(text: str, suffix: str = ".obj") -> str:
    """Writes ``text`` once into :func:`cache_dir` under its hash and returns the path."""
    digest = hashlib.sha256(text.encode()).hexdigest()[:24]
    path = cache_dir() / f"{digest}{suffix}"
    if not path.is_file():
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    return str(path)


_UNIT_CYLINDER: dict[int, str] = {}


def unit_cylinder_obj(segments: int = CYLINDER_SEGMENTS) -> str:
    """An OBJ of the cylinder of radius 1 and half-length 1 along ``x`` (SAPIEN's cylinder frame)."""
    if segments not in _UNIT_CYLINDER:
        a = 2.0 * np.pi * np.arange(segments) / segments
        ring = np.stack([np.cos(a), np.sin(a)], axis=1)
        v = np.concatenate(
            [np.column_stack([np.full(segments, x), ring[:, 0], ring[:, 1]]) for x in (-1.0, 1.0)]
        )
        k = np.arange(segments)
        nxt = (k + 1) % segments
        sides = np.concatenate(
            [np.stack([k, nxt, nxt + segments], 1), np.stack([k, nxt + segments, k + segments], 1)]
        )
        fan = np.arange(1, segments - 1)
        caps = np.concatenate(
            [
                np.stack([np.zeros_like(fan), fan + 1, fan], 1),
                np.stack([fan * 0 + segments, fan + segments, fan + 1 + segments], 1),
            ]
        )
        _UNIT_CYLINDER[segments] = cached_file(obj_text(v, np.concatenate([sides, caps])))
    return _UNIT_CYLINDER[segments]


def hull_planes(vertices: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The convex hull of ``vertices``: ``(planes (P, 4) as n·x <= d with unit outward n, triangles (F, 3))``.

    Coplanar facets are merged into one plane.

    Raises:
        ValueError: for fewer than 4 points or a flat (degenerate) point set.
    """
    from scipy.spatial import ConvexHull, QhullError

    v = np.asarray(vertices, dtype=np.float64)
    if v.shape[0] < 4:
        raise ValueError(f"A convex hull needs at least 4 points, got {v.shape[0]}.")
    try:
        hull = ConvexHull(v)
    except QhullError as exc:
        raise ValueError(f"Degenerate (flat or collinear) point set: {str(exc).splitlines()[0]}") from exc
    eq = hull.equations  # n·x + c <= 0 inside
    planes = np.concatenate([eq[:, :3], -eq[:, 3:]], axis=1)
    # Coplanar facets (qhull triangulates a flat face) share one plane: keep the first of each (vectorized;
    # a pairwise comparison is quadratic and takes minutes on a hull of thousands of facets).
    scale = max(float(np.abs(v).max()), 1e-12)
    keys = np.round(planes / np.array([1.0, 1.0, 1.0, scale]), 7)
    _, first = np.unique(keys, axis=0, return_index=True)
    keep = planes[np.sort(first)]
    tris = hull.simplices.copy()
    # Orient triangles outwards.
    n = np.cross(v[tris[:, 1]] - v[tris[:, 0]], v[tris[:, 2]] - v[tris[:, 0]])
    flip = np.einsum("ij,ij->i", n, eq[:, :3]) < 0
    tris[flip] = tris[flip][:, [0, 2, 1]]
    return keep, tris


@dataclass(frozen=True, eq=False)
class Mesh:
    """A convex polyhedron in its part's frame: a collision hull and, optionally, the visual it came from.

    Attributes:
        vertices: ``(V, 3)`` hull vertices.
        triangles: ``(F, 3)`` hull triangles (outward).
        planes: ``(P, 4)`` half-spaces ``n·x <= d`` (unit outward ``n``) whose intersection is the hull.
        colour: RGB used when there is no visual file.
        visual_file: a mesh file rendered for this hull (``None``: render the hull itself;
            :data:`SHARED_VISUAL`: another mesh renders it).
        visual_transform: ``(4, 4)`` similarity from ``visual_file``'s coordinates to the part frame.
        source: where it came from (a file name), for messages.
    """

    vertices: NDArray[np.float64]
    triangles: NDArray[np.int64]
    planes: NDArray[np.float64]
    colour: Colour = (0.6, 0.6, 0.6)
    visual_file: str | None = None
    visual_transform: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    source: str = ""

    @staticmethod
    def from_points(
        points: NDArray[np.float64],
        colour: Colour = (0.6, 0.6, 0.6),
        visual_file: str | None = None,
        visual_transform: NDArray[np.float64] | None = None,
        source: str = "",
    ) -> Mesh:
        """The convex hull of ``points`` (see :func:`hull_planes`)."""
        planes, tris = hull_planes(points)
        pts = np.asarray(points, dtype=np.float64)
        used = np.unique(tris)
        remap = np.full(pts.shape[0], -1)
        remap[used] = np.arange(used.size)
        return Mesh(
            pts[used],
            remap[tris],
            planes,
            colour,
            visual_file,
            np.eye(4) if visual_transform is None else np.asarray(visual_transform, dtype=np.float64),
            source,
        )

    def transformed(self, rot: NDArray[np.float64], trans: NDArray[np.float64]) -> Mesh:
        """This mesh moved by ``x -> rot @ x + trans``."""
        t = np.eye(4)
        t[:3, :3], t[:3, 3] = rot, trans
        n = self.planes[:, :3] @ rot.T
        d = self.planes[:, 3] + n @ trans
        return replace(
            self,
            vertices=self.vertices @ rot.T + trans,
            planes=np.concatenate([n, d[:, None]], axis=1),
            visual_transform=t @ self.visual_transform,
        )

    def scaled(self, s: float, offset: NDArray[np.float64]) -> Mesh:
        """This mesh with coordinates ``(x + offset) * s``."""
        t = np.eye(4)
        t[:3, :3] *= s
        t[:3, 3] = np.asarray(offset) * s
        return replace(
            self,
            vertices=(self.vertices + offset) * s,
            planes=np.concatenate(
                [self.planes[:, :3], ((self.planes[:, 3] + self.planes[:, :3] @ offset) * s)[:, None]], axis=1
            ),
            visual_transform=t @ self.visual_transform,
        )

    def aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(low, high)`` corners."""
        return self.vertices.min(axis=0), self.vertices.max(axis=0)

    def collision_file(self) -> str:
        """An OBJ of the hull (cached by content), for SAPIEN's convex collision."""
        return cached_file(obj_text(self.vertices, self.triangles))
