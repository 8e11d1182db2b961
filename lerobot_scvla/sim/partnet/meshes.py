"""A link's meshes: one convex piece per mesh file (or primitive) of its collision, else visual, elements.

Each piece is the convex hull SAPIEN's ``add_convex_collision_from_file`` builds from the file; the labels
ray-cast the same hulls. A missing, unreadable or degenerate mesh is skipped with a warning. The visual
meshes are rendered as they are (a non-uniformly scaled one as its hull).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.mesh import Mesh
from lerobot_scvla.sim.partnet.urdf import UrdfGeom, UrdfLink


@dataclass
class Piece:
    """One convex piece of a link, before it is a :class:`~lerobot_scvla.sim.objects.mesh.Mesh`.

    Attributes:
        points: ``(K, 3)`` its points in the object frame, closed state (its hull is the piece).
        visual_file: the mesh file rendered for it (``None``: render the hull).
        visual_transform: ``(4, 4)`` similarity from ``visual_file``'s coordinates to the object frame.
        source: the mesh file's name (or the primitive's kind), for messages.
    """

    points: NDArray[np.float64]
    visual_file: str | None
    visual_transform: NDArray[np.float64]
    source: str


def read_obj_vertices(path: Path) -> tuple[NDArray[np.float64], int]:
    """The vertices of a Wavefront OBJ and its number of faces.

    Raises:
        ValueError: if the file is missing, unreadable, or has no finite vertices.
    """
    if not path.is_file():
        raise ValueError("missing file")
    verts, faces = [], 0
    try:
        with open(path, errors="strict") as f:
            for line in f:
                if line.startswith("v "):
                    parts = line.split()
                    verts.append((float(parts[1]), float(parts[2]), float(parts[3])))
                elif line.startswith("f "):
                    faces += 1
    except (UnicodeDecodeError, ValueError, IndexError, OSError) as exc:
        raise ValueError(f"unreadable ({type(exc).__name__}: {exc})") from None
    v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    if v.shape[0] == 0:
        raise ValueError("no vertices")
    if not np.isfinite(v).all():
        raise ValueError("non-finite vertices")
    return v, faces


def primitive_points(g: UrdfGeom) -> NDArray[np.float64]:
    """Points whose hull is a URDF ``box``, ``cylinder`` (a 32-gon prism) or ``sphere`` (an icosahedron)."""
    if g.kind == "box":
        h = g.size / 2.0
        return np.array(
            [[sx * h[0], sy * h[1], sz * h[2]] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
        )
    if g.kind == "cylinder":
        r, ln = g.size[0], g.size[1]
        a = np.linspace(0.0, 2 * np.pi, 33)[:-1]
        ring = np.stack([r * np.cos(a), r * np.sin(a)], 1)
        return np.concatenate([np.column_stack([ring, np.full(32, z)]) for z in (-ln / 2, ln / 2)])
    r = g.size[0]  # sphere: an icosahedron's vertices and edge midpoints
    p = (1 + 5**0.5) / 2
    ico = np.array(
        [
            [-1, p, 0],
            [1, p, 0],
            [-1, -p, 0],
            [1, -p, 0],
            [0, -1, p],
            [0, 1, p],
            [0, -1, -p],
            [0, 1, -p],
            [p, 0, -1],
            [p, 0, 1],
            [-p, 0, -1],
            [-p, 0, 1],
        ],
        dtype=np.float64,
    )
    return r * ico / np.linalg.norm(ico, axis=1, keepdims=True)


def link_pieces(
    folder: Path, link: UrdfLink, frame: NDArray[np.float64], warn: Callable[[str], None]
) -> list[Piece]:
    """One convex piece per usable mesh of ``link`` (collision elements, else visual ones).

    Args:
        folder: the object's folder (mesh file names are relative to it).
        link: the link.
        frame: ``(4, 4)`` the link's frame in the object frame.
        warn: reports each skipped mesh.
    """
    out = []
    geoms = link.collisions or link.visuals
    vis_ok: dict[str, tuple[NDArray[np.float64], int]] = {}
    for g in geoms:
        t = frame @ g.transform
        if g.kind == "mesh":
            path = (folder / g.filename).resolve()
            try:
                pts, faces = read_obj_vertices(path)
            except ValueError as exc:
                warn(f"{link.name}: skipped mesh {g.filename} ({exc})")
                continue
            pts = pts * g.scale
            vis_ok[g.filename] = (pts, faces)
        else:
            pts = primitive_points(g)
        world = pts @ t[:3, :3].T + t[:3, 3]
        try:
            Mesh.from_points(world)
        except ValueError as exc:
            warn(f"{link.name}: skipped mesh {g.filename or g.kind} ({exc})")
            continue
        visual, vt = None, np.eye(4)
        if g.kind == "mesh" and vis_ok[g.filename][1] > 0:
            visual = str((folder / g.filename).resolve())
            vt = t.copy()
            vt[:3, :3] = vt[:3, :3] * g.scale[None, :]
            if not np.allclose(g.scale, g.scale[0]):
                visual = None  # a non-uniform scale cannot be a similarity: render the hull instead
        out.append(Piece(world, visual, vt, g.filename or g.kind))
    return out


def piece_mesh(p: Piece) -> Mesh:
    """The piece's hull, grey, with its visual."""
    return Mesh.from_points(p.points, (0.6, 0.6, 0.6), p.visual_file, p.visual_transform, p.source)


__all__ = ["Piece", "link_pieces", "piece_mesh", "primitive_points", "read_obj_vertices"]
