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

from lerobot_scvla.sim.objects.mesh import SHARED_VISUAL, Mesh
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


def read_obj(path: Path) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The vertices and triangles (0-based, polygons fanned) of a Wavefront OBJ.

    Raises:
        ValueError: if the file is missing, unreadable, or has no finite vertices.
    """
    if not path.is_file():
        raise ValueError("missing file")
    verts: list[list[str]] = []
    tris: list[tuple[int, int, int]] = []
    try:
        with open(path, errors="strict") as f:
            for line in f:
                if line.startswith("v "):
                    verts.append(line.split()[1:4])
                elif line.startswith("f "):
                    idx = [int(w.split("/")[0]) for w in line.split()[1:]]
                    tris += [(idx[0], idx[k], idx[k + 1]) for k in range(1, len(idx) - 1)]
        v = np.asarray(verts, dtype=np.float64).reshape(-1, 3)
    except (UnicodeDecodeError, ValueError, IndexError, OSError) as exc:
        raise ValueError(f"unreadable ({type(exc).__name__}: {exc})") from None
    if v.shape[0] == 0:
        raise ValueError("no vertices")
    if not np.isfinite(v).all():
        raise ValueError("non-finite vertices")
    f = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    f = np.where(f < 0, f + v.shape[0], f - 1)  # OBJ indices are 1-based; negative ones count from the end
    if f.size and (f.min() < 0 or f.max() >= v.shape[0]):
        raise ValueError("a face names a vertex the file does not have")
    return v, f


def read_obj_vertices(path: Path) -> tuple[NDArray[np.float64], int]:
    """The vertices of a Wavefront OBJ and its number of triangles (see :func:`read_obj`).

    Raises:
        ValueError: if the file is missing, unreadable, or has no finite vertices.
    """
    v, f = read_obj(path)
    return v, int(f.shape[0])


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
    folder: Path,
    link: UrdfLink,
    frame: NDArray[np.float64],
    warn: Callable[[str], None],
    decompose: Callable[[Path, NDArray[np.float64], NDArray[np.int64]], list[NDArray[np.float64]]]
    | None = None,
) -> list[Piece]:
    """One convex piece per usable mesh of ``link`` (collision elements, else visual ones).

    Args:
        folder: the object's folder (mesh file names are relative to it).
        link: the link.
        frame: ``(4, 4)`` the link's frame in the object frame.
        warn: reports each skipped mesh.
        decompose: ``(file, vertices, triangles) -> convex parts' vertices`` (file coordinates, scaled): a
            convex decomposition replacing the file's one hull (:mod:`.decompose`); ``None``: one hull.
    """
    out = []
    geoms = link.collisions or link.visuals
    for g in geoms:
        t = frame @ g.transform
        faces = 0
        if g.kind == "mesh":
            path = (folder / g.filename).resolve()
            try:
                pts, tris = read_obj(path)
            except ValueError as exc:
                warn(f"{link.name}: skipped mesh {g.filename} ({exc})")
                continue
            pts = pts * g.scale
            faces = int(tris.shape[0])
            clouds = decompose(path, pts, tris) if decompose is not None and faces else [pts]
        else:
            clouds = [primitive_points(g)]
        visual, vt = None, np.eye(4)
        if g.kind == "mesh" and faces > 0:
            visual = str((folder / g.filename).resolve())
            vt = t.copy()
            vt[:3, :3] = vt[:3, :3] * g.scale[None, :]
            if not np.allclose(g.scale, g.scale[0]):
                visual = None  # a non-uniform scale cannot be a similarity: render the hull instead
        for k, cloud in enumerate(clouds):
            world = cloud @ t[:3, :3].T + t[:3, 3]
            try:
                Mesh.from_points(world)
            except ValueError as exc:
                warn(f"{link.name}: skipped mesh {g.filename or g.kind} ({exc})")
                continue
            # Each file is rendered once, with its first piece.
            shown = visual if k == 0 or visual is None else SHARED_VISUAL
            out.append(Piece(world, shown, vt, g.filename or g.kind))
    return out


def piece_mesh(p: Piece) -> Mesh:
    """The piece's hull, grey, with its visual."""
    return Mesh.from_points(p.points, (0.6, 0.6, 0.6), p.visual_file, p.visual_transform, p.source)


__all__ = ["Piece", "link_pieces", "piece_mesh", "primitive_points", "read_obj", "read_obj_vertices"]
