"""PartNet-Mobility objects from a local folder, as :class:`~lerobot_scvla.sim.objects.ObjectDescription` s.

A PartNet-Mobility object is a folder with ``mobility.urdf``, ``textured_objs/*.obj``, ``semantics.txt``
(``link_0 hinge door`` per line), ``mobility_v2.json`` (the joint annotations) and ``meta.json``
(``{"model_cat": "StorageFurniture", ...}``). :func:`load_partnet_object` turns one into the same description
the procedural generators return, so the world, the labels, the oracle, the env and the builders use it
unchanged (``--env.assets=<folder>`` / ``--assets=<folder>``).

What the loader does, in order:

1. **Category** from ``meta.json``'s ``model_cat`` (PartNet's CamelCase; an unknown one is an error).
2. **Kinematics** from ``mobility.urdf``: every link's frame with every joint at its closed limit, the one
   nearest the modelled pose ``q = 0`` (the lower limit unless ``|upper| < |lower|``, then the joint is
   flipped so that it still opens towards ``+q``). Each revolute / prismatic joint whose parent chain to the
   root is fixed becomes a part (its child link plus the links fixed to it), moving from ``q = 0`` (the closed
   limit) to ``upper - lower``; links on fixed joints to the root form the base. Nested movable joints are
   frozen into their part, continuous joints (knobs, wheels: not opened by a pull) into their parent; both
   are noted.
3. **Fixed joints that the semantics call movable** (``semantics.txt`` says ``hinge`` or ``slider``): rebuilt
   from ``mobility_v2.json``'s ``jointData`` (axis in the link's mesh coordinates, limits in degrees or mesh
   units) with a warning, or left fixed with a warning when there is no usable joint data.
4. **Meshes**: one convex hull per mesh file of a link's collision (else visual) elements, as SAPIEN's
   ``add_convex_collision_from_file`` builds it; the labels ray-cast the same hulls. A missing, unreadable or
   degenerate mesh is skipped with a warning; a link left without any mesh is dropped (a part) or an error
   (the base). The visual meshes are rendered as they are.
5. **Scale**: normalized like every object (closed-state bounding box centred at the origin, half-diagonal
   :data:`~lerobot_scvla.sim.objects.OBJECT_RADIUS`). A part whose range is then below
   :data:`~lerobot_scvla.sim.objects.MIN_JOINT_RANGE` is excluded as a target.
6. **Drift**: each part is stepped at rest against the base with contacts on (no gravity, no drive, joint
   free both ways) for :data:`DRIFT_STEPS`; a part that moves by more than :data:`DRIFT_TOLERANCE`, or whose
   first contacts with the base are deeper than that (it interpenetrates the base at rest), is excluded as a
   target with a warning. Hulls are read back from PhysX's cooking first (it simplifies big hulls). The
   world itself never lets parts collide, so the part still renders and moves, but its region would sit
   inside the base.
7. **Affordance region** (the rule): the pull direction ``n`` is the slide axis (prismatic) or, for a hinge,
   the mean direction in which the link's far half (vertices with at least half the largest lever) moves as
   the joint opens. Among the link's hull faces whose normal is within :data:`REGION_ANGLE_DEG` of ``n``,
   those within :data:`FACE_DEPTH` (of the object radius) of the outermost one along ``n`` are kept, and the
   largest group of parallel faces among them is the movable face: its normal is the part's ``normal``, and
   its faces, rasterized into rectangles, minus a hinge strip of :data:`HINGE_STRIP` of the face's largest
   lever (revolute), are the region. A part with no such face is excluded.
8. **Very many links**: more than :data:`MAX_TARGETS` targets keeps the ones with the largest regions (the
   others frozen into the base), with a warning.

Shapes of a folder: :func:`partnet_index` groups the objects of a folder (or the single object a folder is) by
category; shape ``i`` of a category is its ``i``-th object by model id, and the seeded hash of
:func:`lerobot_scvla.scenes.shape_in_split` on the model id splits them into train and test.
"""

from __future__ import annotations

import json
import logging
import math
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.scenes import shape_in_split
from lerobot_scvla.sim.objects.base import (
    MIN_JOINT_RANGE,
    OBJECT_RADIUS,
    Joint,
    ObjectDescription,
    Part,
    Rect,
    _stable_int,
)
from lerobot_scvla.sim.objects.mesh import Mesh

logger = logging.getLogger(__name__)

DRIFT_STEPS = 125
"""Physics steps (at the world's 250 Hz: 0.5 s) a part is left at rest to see whether it drifts."""
DRIFT_TOLERANCE = 0.02
"""A part that moves by more than this at rest (m or rad), or starts deeper than this inside the base (m),
normalized object, is excluded as a target."""
REGION_ANGLE_DEG = 20.0
"""Hull faces within this angle of the pull direction can be the movable face."""
FACE_DEPTH = 0.02
"""Faces within this (times the object radius) of the outermost one along the pull direction are kept."""
HINGE_STRIP = 0.2
"""A hinged part's region leaves out points closer to the hinge than this fraction of the face's reach."""
MAX_TARGETS = 16
"""At most this many parts are targets; more are frozen into the base (largest regions kept)."""
GRID = 32
"""Cells along the longer side of the movable face when it is rasterized into rectangles."""
OPEN_NOUNS = ("door", "drawer", "lid", "cover", "cap", "flap", "window", "hatch", "screen", "seat", "board")


class PartNetError(ValueError):
    """A PartNet-Mobility object that cannot be used (the message says why and which file)."""


class PartNetWarning(UserWarning):
    """Something in a PartNet-Mobility object was skipped or repaired (the message says what)."""


@dataclass(frozen=True, eq=False)
class PartNetObject:
    """A loaded PartNet-Mobility object.

    Attributes:
        folder: its folder.
        model_id: the folder's name (PartNet's annotation id).
        category: ``meta.json``'s ``model_cat``.
        description: the normalized object; its parts are the pull-actuatable targets.
        warnings: every warning raised while loading.
        excluded: movable links that are not targets, with the reason.
    """

    folder: Path
    model_id: str
    category: str
    description: ObjectDescription
    warnings: tuple[str, ...] = ()
    excluded: dict[str, str] = field(default_factory=dict)


# ------------------------------------------------------------------------------------------------ parsing
def _floats(text: str | None, n: int, default: float = 0.0) -> NDArray[np.float64]:
    if not text:
        return np.full(n, default)
    vals = [float(x) for x in text.split()]
    if len(vals) != n:
        raise ValueError(f"expected {n} numbers, got {text!r}")
    return np.asarray(vals)


def _rpy_matrix(rpy: NDArray[np.float64]) -> NDArray[np.float64]:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _origin(elem: ET.Element | None) -> NDArray[np.float64]:
    t = np.eye(4)
    if elem is not None:
        t[:3, :3] = _rpy_matrix(_floats(elem.get("rpy"), 3))
        t[:3, 3] = _floats(elem.get("xyz"), 3)
    return t


def _axis_angle(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    a = axis / np.linalg.norm(axis)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


@dataclass
class _Geom:
    kind: str  # mesh | box | cylinder | sphere
    transform: NDArray[np.float64]  # geometry frame -> link frame
    filename: str = ""
    scale: NDArray[np.float64] = field(default_factory=lambda: np.ones(3))
    size: NDArray[np.float64] = field(default_factory=lambda: np.ones(3))


@dataclass
class _Link:
    name: str
    visuals: list[_Geom] = field(default_factory=list)
    collisions: list[_Geom] = field(default_factory=list)


@dataclass
class _Joint:
    name: str
    kind: str  # revolute | prismatic | continuous | fixed | ...
    parent: str
    child: str
    origin: NDArray[np.float64]
    axis: NDArray[np.float64]
    lower: float = 0.0
    upper: float = 0.0
    note: str = ""


def _geoms(link: ET.Element, tag: str) -> list[_Geom]:
    out = []
    for el in link.findall(tag):
        g = el.find("geometry")
        if g is None:
            continue
        t = _origin(el.find("origin"))
        mesh, box, cyl, sph = g.find("mesh"), g.find("box"), g.find("cylinder"), g.find("sphere")
        if mesh is not None:
            out.append(_Geom("mesh", t, mesh.get("filename", ""), _floats(mesh.get("scale"), 3, 1.0)))
        elif box is not None:
            out.append(_Geom("box", t, size=_floats(box.get("size"), 3, 1.0)))
        elif cyl is not None:
            r, ln = float(cyl.get("radius", 1.0)), float(cyl.get("length", 1.0))
            out.append(_Geom("cylinder", t, size=np.array([r, ln, 0.0])))
        elif sph is not None:
            out.append(_Geom("sphere", t, size=np.array([float(sph.get("radius", 1.0)), 0.0, 0.0])))
    return out


def _parse_urdf(path: Path) -> tuple[dict[str, _Link], list[_Joint]]:
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise PartNetError(f"{path}: not a readable URDF ({exc}).") from exc
    links = {}
    for el in root.findall("link"):
        name = el.get("name", "")
        links[name] = _Link(name, _geoms(el, "visual"), _geoms(el, "collision"))
    joints = []
    for el in root.findall("joint"):
        parent, child = el.find("parent"), el.find("child")
        if parent is None or child is None:
            raise PartNetError(f"{path}: joint {el.get('name')!r} has no parent or child.")
        axis_el, limit = el.find("axis"), el.find("limit")
        axis = _floats(axis_el.get("xyz") if axis_el is not None else None, 3, 0.0)
        if not np.any(axis):
            axis = np.array([1.0, 0.0, 0.0])
        lo = float(limit.get("lower", 0.0)) if limit is not None else 0.0
        hi = float(limit.get("upper", 0.0)) if limit is not None else 0.0
        joints.append(
            _Joint(
                el.get("name", ""),
                el.get("type", "fixed"),
                parent.get("link", ""),
                child.get("link", ""),
                _origin(el.find("origin")),
                axis / np.linalg.norm(axis),
                lo,
                hi,
            )
        )
    if not links:
        raise PartNetError(f"{path}: the URDF has no links.")
    return links, joints


def _semantics(folder: Path) -> dict[str, tuple[str, str]]:
    """``link name -> (joint type, label)`` from ``semantics.txt`` (empty if absent)."""
    path = folder / "semantics.txt"
    out: dict[str, tuple[str, str]] = {}
    if path.is_file():
        for line in path.read_text(errors="replace").splitlines():
            words = line.split()
            if len(words) >= 3:
                out[words[0]] = (words[1], words[2])
    return out


def _mobility(folder: Path) -> dict[str, dict]:
    """``link name -> mobility_v2.json entry`` (``link_{id}``; empty if absent or unreadable)."""
    path = folder / "mobility_v2.json"
    if not path.is_file():
        return {}
    try:
        entries = json.loads(path.read_text())
    except (json.JSONDecodeError, OSError, UnicodeDecodeError):
        return {}
    return {f"link_{e['id']}": e for e in entries if isinstance(e, dict) and "id" in e}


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


def _primitive_points(g: _Geom) -> NDArray[np.float64]:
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


# ------------------------------------------------------------------------------------------------ loading
@dataclass
class _Piece:
    points: NDArray[np.float64]  # object frame, closed state
    visual_file: str | None
    visual_transform: NDArray[np.float64]
    source: str


@dataclass
class _Group:
    """A base or a part: its links, meshes and (for a part) its joint."""

    name: str
    links: list[str]
    joint: _Joint | None = None
    pieces: list[_Piece] = field(default_factory=list)
    axis: NDArray[np.float64] | None = None  # object frame
    origin: NDArray[np.float64] | None = None
    label: str = ""


class _Loader:
    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.warnings: list[str] = []
        self.excluded: dict[str, str] = {}
        self._moved_frames: dict[str, NDArray[np.float64]] = {}

    def warn(self, msg: str) -> None:
        text = f"{self.folder.name}: {msg}"
        self.warnings.append(text)
        warnings.warn(text, PartNetWarning, stacklevel=4)

    def exclude(self, link: str, reason: str, warn: bool = True) -> None:
        self.excluded[link] = reason
        if warn:
            self.warn(f"{link} is not a target: {reason}.")

    # -- steps
    def category(self) -> tuple[str, str]:
        meta = self.folder / "meta.json"
        try:
            data = json.loads(meta.read_text())
        except FileNotFoundError:
            raise PartNetError(f"{meta}: missing (it names the category, model_cat).") from None
        except (json.JSONDecodeError, OSError, UnicodeDecodeError) as exc:
            raise PartNetError(f"{meta}: not readable JSON ({exc}).") from exc
        cat = data.get("model_cat") if isinstance(data, dict) else None
        if not cat:
            raise PartNetError(f"{meta}: no model_cat (the PartNet category).")
        if cat not in ALL_CATEGORIES:
            fixed = {c.lower(): c for c in ALL_CATEGORIES}.get(
                str(cat).replace(" ", "").replace("_", "").lower()
            )
            if fixed is None:
                raise PartNetError(
                    f"{meta}: model_cat={cat!r} is not one of the benchmark's categories "
                    f"({', '.join(ALL_CATEGORIES)})."
                )
            cat = fixed
        return cat, str(data.get("anno_id", self.folder.name))

    def joints(self, links: dict[str, _Link], joints: list[_Joint]) -> list[_Joint]:
        sem, mob = _semantics(self.folder), _mobility(self.folder)
        out = []
        for j in joints:
            if j.child not in links or j.parent not in links:
                raise PartNetError(
                    f"{self.folder / 'mobility.urdf'}: joint {j.name!r} names an unknown link."
                )
            s_kind, s_label = sem.get(j.child, ("", ""))
            j.note = s_label
            if j.kind == "fixed" and s_kind in ("hinge", "slider"):
                rebuilt = self._from_mobility(j, mob.get(j.child), s_kind, links[j.child])
                if rebuilt is None:
                    self.warn(
                        f"{j.child} is fixed in mobility.urdf but semantics.txt calls it a {s_kind} "
                        f"({s_label}); "
                        "mobility_v2.json has no usable joint data, so it stays fixed"
                    )
                else:
                    self.warn(
                        f"{j.child} is fixed in mobility.urdf but semantics.txt calls it a {s_kind} "
                        f"({s_label}); "
                        "its joint was rebuilt from mobility_v2.json"
                    )
                    j = rebuilt
            if j.kind in ("revolute", "prismatic") and abs(j.upper) < abs(j.lower):
                # The closed state is the limit nearest the modelled pose (q = 0): open the other way.
                j = replace(j, axis=-j.axis, lower=-j.upper, upper=-j.lower)
            out.append(j)
        for j in out:  # children of a link whose frame was moved keep their place
            if j.parent in self._moved_frames:
                j.origin = self._moved_frames[j.parent] @ j.origin
        return out

    def _from_mobility(self, j: _Joint, entry: dict | None, kind: str, link: _Link) -> _Joint | None:
        """A revolute / prismatic joint from ``mobility_v2.json``'s axis (in the link's mesh coordinates)."""
        try:
            data = entry["jointData"]  # type: ignore[index]
            o = np.asarray(data["axis"]["origin"], dtype=np.float64).reshape(3)
            d = np.asarray(data["axis"]["direction"], dtype=np.float64).reshape(3)
            lim = data.get("limit", {})
            a, b = float(lim.get("a", 0.0)), float(lim.get("b", 0.0))
            no_limit = bool(lim.get("noLimit", False))
        except (KeyError, TypeError, ValueError):
            return None
        if not np.isfinite(o).all() or not np.isfinite(d).all() or np.linalg.norm(d) < 1e-9:
            return None
        geoms = link.visuals or link.collisions
        mesh_to_link = geoms[0].transform if geoms else np.eye(4)
        # The joint frame sits at the axis origin, x along the axis; the link frame is unchanged.
        t = j.origin @ mesh_to_link
        origin_parent = t[:3, :3] @ o + t[:3, 3]
        axis_parent = t[:3, :3] @ (d / np.linalg.norm(d))
        if kind == "hinge":
            if no_limit:
                return replace(j, kind="continuous")
            lo, hi = sorted((math.radians(a), math.radians(b)))
            new_kind = "revolute"
        else:
            if no_limit:
                return None
            lo, hi = sorted((a, b))
            new_kind = "prismatic"
        # Express as a URDF joint: frame origin at the axis point, axis in that (parent-aligned) frame, and
        # the link's own frame expressed relative to it.
        jo = np.eye(4)
        jo[:3, :3] = j.origin[:3, :3]
        jo[:3, 3] = origin_parent
        j2 = replace(j, kind=new_kind, axis=np.linalg.inv(jo[:3, :3]) @ axis_parent, lower=lo, upper=hi)
        j2.origin = jo
        # The link must stay where it was: compensate in its geometry frames.
        comp = np.linalg.inv(jo) @ j.origin
        for g in link.visuals + link.collisions:
            g.transform = comp @ g.transform
        self._moved_frames[j.child] = comp  # joints hanging off this link move with its frame
        return j2

    def pieces(self, link: _Link, frame: NDArray[np.float64]) -> list[_Piece]:
        """One convex piece per usable mesh of ``link`` (collision elements, else visual ones)."""
        out = []
        geoms = link.collisions or link.visuals
        vis_ok: dict[str, tuple[NDArray[np.float64], int]] = {}
        for g in geoms:
            t = frame @ g.transform
            if g.kind == "mesh":
                path = (self.folder / g.filename).resolve()
                try:
                    pts, faces = read_obj_vertices(path)
                except ValueError as exc:
                    self.warn(f"{link.name}: skipped mesh {g.filename} ({exc})")
                    continue
                pts = pts * g.scale
                vis_ok[g.filename] = (pts, faces)
            else:
                pts = _primitive_points(g)
            world = pts @ t[:3, :3].T + t[:3, 3]
            try:
                Mesh.from_points(world)
            except ValueError as exc:
                self.warn(f"{link.name}: skipped mesh {g.filename or g.kind} ({exc})")
                continue
            visual, vt = None, np.eye(4)
            if g.kind == "mesh" and vis_ok[g.filename][1] > 0:
                visual = str((self.folder / g.filename).resolve())
                vt = t.copy()
                vt[:3, :3] = vt[:3, :3] * g.scale[None, :]
                if not np.allclose(g.scale, g.scale[0]):
                    visual = None  # a non-uniform scale cannot be a similarity: render the hull instead
            out.append(_Piece(world, visual, vt, g.filename or g.kind))
        return out

    def load(self) -> PartNetObject:
        category, model_id = self.category()
        urdf = self.folder / "mobility.urdf"
        if not urdf.is_file():
            raise PartNetError(f"{urdf}: missing.")
        links, raw_joints = _parse_urdf(urdf)
        joints = self.joints(links, raw_joints)
        by_child = {j.child: j for j in joints}
        roots = [name for name in links if name not in by_child]
        if len(roots) != 1:
            raise PartNetError(f"{urdf}: expected one root link, found {roots}.")
        if len(links) > 64:
            self.warn(f"{len(links)} links: loading and labelling will be slow")
        # Forward kinematics at the closed state (every joint at its lower limit; continuous at 0).
        frames: dict[str, NDArray[np.float64]] = {roots[0]: np.eye(4)}

        def frame(name: str) -> NDArray[np.float64]:
            if name not in frames:
                j = by_child[name]
                motion = np.eye(4)
                if j.kind == "revolute":
                    motion[:3, :3] = _axis_angle(j.axis, j.lower)
                elif j.kind == "prismatic":
                    motion[:3, 3] = j.axis * j.lower
                frames[name] = frame(j.parent) @ j.origin @ motion
            return frames[name]

        # Group links: a movable joint whose chain to the root is fixed starts a part.
        def mover(name: str) -> _Joint | None:
            top = None
            while name in by_child:
                j = by_child[name]
                if j.kind in ("revolute", "prismatic"):
                    top = j
                name = j.parent
            return top

        groups: dict[str, _Group] = {"base": _Group("base", [])}
        for name in links:
            j = mover(name)
            own = by_child.get(name)
            if own is not None and own.kind == "continuous":
                self.exclude(
                    name, "a continuous joint (a knob or wheel turns about its own axis)", warn=False
                )
            if j is None:
                groups["base"].links.append(name)
                continue
            if own is not None and own.kind in ("revolute", "prismatic") and own is not j:
                self.exclude(name, f"its joint is nested under {j.child}'s; frozen into that part")
            g = groups.setdefault(j.child, _Group(j.child, [], j, label=j.note))
            g.links.append(name)
        for g in groups.values():
            for name in g.links:
                g.pieces += self.pieces(links[name], frame(name))
            if g.joint is not None:
                jf = frame(g.joint.parent) @ g.joint.origin
                g.origin = jf[:3, 3].copy()
                g.axis = jf[:3, :3] @ g.joint.axis
        parts = [g for k, g in groups.items() if k != "base"]
        base = groups["base"]
        for g in list(parts):
            if not g.pieces:
                self.exclude(g.name, "no usable mesh")
                parts.remove(g)
        if not base.pieces:
            raise PartNetError(f"{self.folder}: the base has no usable mesh (see the warnings above).")
        # Normalize.
        allpts = np.concatenate([p.points for g in [base, *parts] for p in g.pieces])
        lo, hi = allpts.min(0), allpts.max(0)
        offset = -(lo + hi) / 2.0
        s = OBJECT_RADIUS / (np.linalg.norm(hi - lo) / 2.0)
        for g in [base, *parts]:
            for p in g.pieces:
                p.points = (p.points + offset) * s
                sim = np.eye(4)
                sim[:3, :3] *= s
                sim[:3, 3] = offset * s
                p.visual_transform = sim @ p.visual_transform
            if g.origin is not None:
                g.origin = (g.origin + offset) * s
        targets: list[tuple[_Group, float]] = []
        for g in parts:
            j = g.joint
            rng = (j.upper - j.lower) * (s if j.kind == "prismatic" else 1.0)
            if rng < MIN_JOINT_RANGE:
                self.exclude(g.name, f"it opens by only {rng:.3f} (< {MIN_JOINT_RANGE}) once normalized")
                continue
            targets.append((g, rng))
        meshes = {id(g): _as_cooked([self._mesh(p) for p in g.pieces]) for g in [base, *parts]}
        # Drift at rest, against the base.
        drift = _drift(meshes[id(base)], [(meshes[id(g)], g, rng) for g, rng in targets])
        kept = []
        for (g, rng), d in zip(targets, drift, strict=True):
            if d > DRIFT_TOLERANCE:
                self.exclude(g.name, f"it drifts by {d:.3f} at rest (it interpenetrates the base)")
                continue
            kept.append((g, rng))
        # Regions.
        described: list[tuple[Part, float]] = []
        for g, rng in kept:
            part = self._part(g, meshes[id(g)], rng)
            if part is None:
                continue
            described.append((part, sum(r.area for r in part.region)))
        frozen: list[Mesh] = []
        frozen_parts: list[Part] = []
        if len(described) > MAX_TARGETS:
            described.sort(key=lambda pa: -pa[1])
            for part, _ in described[MAX_TARGETS:]:
                self.exclude(part.name, f"more than {MAX_TARGETS} targets (the largest regions are kept)")
                frozen += list(part.shapes)
                frozen_parts.append(part)
            described = described[:MAX_TARGETS]
        if not described:
            reasons = "; ".join(f"{k}: {v}" for k, v in self.excluded.items()) or "no movable joint"
            raise PartNetError(f"{self.folder}: no pull-actuatable part is left ({reasons}).")
        names = {p.name for p, _ in described} | {p.name for p in frozen_parts}
        base_meshes = list(meshes[id(base)]) + frozen
        for g in parts:  # movable links that are not targets stay, fixed, with the base
            if g.name not in names:
                base_meshes += meshes[id(g)]
        desc = ObjectDescription(
            category,
            0,
            tuple(base_meshes),
            tuple(p for p, _ in described),
            {"model_id": model_id, "source": "partnet"},
        )
        return PartNetObject(self.folder, model_id, category, desc, tuple(self.warnings), dict(self.excluded))

    @staticmethod
    def _mesh(p: _Piece) -> Mesh:
        return Mesh.from_points(p.points, (0.6, 0.6, 0.6), p.visual_file, p.visual_transform, p.source)

    def _part(self, g: _Group, meshes: list[Mesh], rng: float) -> Part | None:
        j = g.joint
        assert j is not None and g.axis is not None and g.origin is not None
        axis = g.axis / np.linalg.norm(g.axis)
        origin = g.origin
        verts = np.concatenate([m.vertices for m in meshes])
        if j.kind == "prismatic":
            n_est = axis
        else:
            rel = verts - origin
            vel = np.cross(axis, rel)
            lever = np.linalg.norm(vel, axis=1)
            far = lever >= 0.5 * lever.max()
            n_est = vel[far].sum(0)
            if np.linalg.norm(n_est) < 1e-6 * far.sum():
                n_est = vel[np.argmax(lever)]
            n_est = n_est / np.linalg.norm(n_est)
        region, normal, reach = _movable_face(meshes, n_est, axis, origin, j.kind == "revolute")
        if not region:
            self.exclude(g.name, "no hull face looks along its pull direction")
            return None
        noun = _noun(g.label) or ("door" if j.kind == "revolute" else "drawer")
        if noun in OPEN_NOUNS:
            verb = "open"
        elif j.kind == "prismatic":
            verb = "lift" if abs(axis[2]) > 0.9 else "pull"
        else:
            verb = "rotate"
        joint = Joint(j.kind, _v(axis), _v(origin), float(rng))  # type: ignore[arg-type]
        min_lever = HINGE_STRIP * reach if j.kind == "revolute" else 0.0
        return Part(g.name, noun, joint, tuple(meshes), tuple(region), _v(normal), float(min_lever), verb)


def _v(x: Sequence[float]) -> tuple[float, float, float]:
    return (float(x[0]), float(x[1]), float(x[2]))


def _noun(label: str) -> str:
    for prefix in ("rotation_", "slider_", "translation_", "hinge_"):
        if label.startswith(prefix):
            label = label[len(prefix) :]
    return label.replace("_", " ").strip()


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


def _movable_face(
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
                Rect(_v(c), _v(nf), _v(uf / np.linalg.norm(uf)), (i1 - i0) / 2.0 * h, (j1 - j0) / 2.0 * h)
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


# -------------------------------------------------------------------------------------------------- drift
_CHECK_SCENE = None


def _check_scene():
    import sapien

    global _CHECK_SCENE
    from lerobot_scvla.sim.spec import DEFAULT_SUCTION

    if _CHECK_SCENE is None:
        _CHECK_SCENE = sapien.Scene([sapien.physx.PhysxCpuSystem()])
        _CHECK_SCENE.set_timestep(DEFAULT_SUCTION.timestep)
    return _CHECK_SCENE


def _as_cooked(meshes: list[Mesh]) -> list[Mesh]:
    """The meshes as PhysX cooks them, so the labels ray-cast exactly what PhysX collides with.

    PhysX simplifies a hull of over 255 vertices (or with near-coplanar faces); such a hull is replaced by the
    simplified one.
    """
    import sapien

    if not meshes:
        return meshes
    scene = _check_scene()
    ab = scene.create_actor_builder()
    for m in meshes:
        ab.add_convex_collision_from_file(m.collision_file(), sapien.Pose())
    actor = ab.build_static(name="cook")
    shapes = actor.find_component_by_type(sapien.physx.PhysxRigidStaticComponent).get_collision_shapes()
    out = []
    for m, shape in zip(meshes, shapes, strict=True):
        v = np.asarray(shape.get_vertices(), dtype=np.float64) * np.asarray(shape.get_scale())
        same = v.shape[0] == m.vertices.shape[0]
        same = same and np.allclose(np.sort(v, 0), np.sort(m.vertices, 0), atol=1e-5)
        out.append(m if same else Mesh.from_points(v, m.colour, m.visual_file, m.visual_transform, m.source))
    scene.remove_entity(actor)
    return out


def _drift(base: list[Mesh], parts: list[tuple[list[Mesh], _Group, float]]) -> list[float]:
    """Each part's largest joint motion when left at rest against the base with contacts (no gravity)."""
    if not parts:
        return []
    import sapien

    from lerobot_scvla.sim.world import _frame_with_x, _quat_from_matrix

    scene = _check_scene()

    ab = scene.create_actor_builder()
    ab.collision_groups = [1, 2, 0, 0]  # the base touches parts (group 2), parts do not touch each other
    for m in base:
        ab.add_convex_collision_from_file(m.collision_file(), sapien.Pose(), density=200.0)
    static = ab.build_static(name="drift_base")
    arts = []
    for meshes, g, rng in parts:
        art_b = scene.create_articulation_builder()
        root = art_b.create_link_builder()
        root.set_mass_and_inertia(1.0, sapien.Pose(), [1e-3, 1e-3, 1e-3])
        link = art_b.create_link_builder(root)
        link.collision_groups = [2, 1, 0, 0]
        for m in meshes:
            link.add_convex_collision_from_file(m.collision_file(), sapien.Pose(), density=200.0)
        fr = sapien.Pose(g.origin, _quat_from_matrix(_frame_with_x(g.axis)))
        link.set_joint_properties(g.joint.kind, [[-rng, rng]], fr, fr, friction=0.0, damping=1.0)
        art = art_b.build(fix_root_link=True)
        for lk in art.get_links():
            lk.disable_gravity = True
        art.set_qpos(np.zeros(1, dtype=np.float32))
        arts.append(art)
    out = [0.0] * len(arts)
    # A penetrating part is pushed out (drift); how deep it starts inside the base counts too, so that a part
    # the solver frees slowly is still caught.
    link_of = {art.get_links()[1].entity.per_scene_id: k for k, art in enumerate(arts)}
    base_id = static.per_scene_id
    for step in range(DRIFT_STEPS):
        scene.step()
        if step == 0:
            for contact in scene.get_contacts():
                ids = [b.entity.per_scene_id for b in contact.bodies]
                if base_id in ids:
                    k = link_of.get(ids[0] if ids[1] == base_id else ids[1])
                    if k is not None and contact.points:
                        depth = -min(float(pt.separation) for pt in contact.points)
                        out[k] = max(out[k], depth)
        for k, art in enumerate(arts):
            out[k] = max(out[k], float(abs(art.get_qpos()[0])))
    for art in arts:
        scene.remove_articulation(art)
    scene.remove_entity(static)
    return out


# --------------------------------------------------------------------------------------------- public API
_OBJECTS: dict[tuple[str, int], PartNetObject] = {}


def _stamp(folder: Path) -> int:
    newest = 0
    for name in ("mobility.urdf", "meta.json", "semantics.txt", "mobility_v2.json"):
        p = folder / name
        if p.exists():
            newest = max(newest, p.stat().st_mtime_ns)
    tex = folder / "textured_objs"
    if tex.is_dir():
        newest = max([newest, tex.stat().st_mtime_ns, *(f.stat().st_mtime_ns for f in tex.iterdir())])
    return newest


def load_partnet_object(folder: str | Path) -> PartNetObject:
    """Loads (and caches, by folder and file times) one PartNet-Mobility object; see the module's rules.

    Warnings (:class:`PartNetWarning`) are raised once, when the object is first loaded.

    Raises:
        PartNetError: when the object cannot be used (no category, no base mesh, no pull-actuatable part).
    """
    path = Path(folder).expanduser().resolve()
    if not path.is_dir():
        raise PartNetError(f"{path}: not a folder.")
    key = (str(path), _stamp(path))
    if key not in _OBJECTS:
        if len(_OBJECTS) >= 128:
            _OBJECTS.pop(next(iter(_OBJECTS)))
        _OBJECTS[key] = _Loader(path).load()
    return _OBJECTS[key]


def is_partnet_object(folder: Path) -> bool:
    """Whether ``folder`` looks like one PartNet-Mobility object (it has a ``mobility.urdf``)."""
    return (folder / "mobility.urdf").is_file()


_INDEX: dict[tuple[str, int], dict[str, list[Path]]] = {}


def partnet_index(root: str | Path) -> dict[str, list[Path]]:
    """``category -> object folders`` (sorted by model id) of a folder of objects, or of one object's folder.

    Objects whose ``meta.json`` is missing or names an unknown category are skipped with a warning.

    Raises:
        PartNetError: if the folder holds no usable object.
    """
    path = Path(root).expanduser().resolve()
    if not path.is_dir():
        raise PartNetError(f"{path}: not a folder of PartNet-Mobility objects.")
    key = (str(path), path.stat().st_mtime_ns)
    if key in _INDEX:
        return _INDEX[key]
    folders = [path] if is_partnet_object(path) else sorted(p for p in path.iterdir() if is_partnet_object(p))
    index: dict[str, list[Path]] = {}
    for f in folders:
        try:
            cat, _ = _Loader(f).category()
        except PartNetError as exc:
            warnings.warn(f"skipped {f.name}: {exc}", PartNetWarning, stacklevel=2)
            continue
        index.setdefault(cat, []).append(f)
    if not index:
        raise PartNetError(f"{path}: no PartNet-Mobility object (a folder with mobility.urdf and meta.json).")
    for cat in index:
        index[cat].sort(key=lambda p: (0, int(p.name), "") if p.name.isdigit() else (1, 0, p.name))
    _INDEX[key] = index
    return index


def model_key(folder: Path) -> int:
    """The integer the train/test hash splits on: the model id, or a stable hash of a non-numeric name."""
    return int(folder.name) if folder.name.isdigit() else _stable_int("partnet", folder.name) % 10**9


def partnet_shape_ids(root: str | Path, category: str, split: str) -> list[int]:
    """Shape ids (indices into :func:`partnet_index`'s list) of ``category`` in ``split``.

    Raises:
        PartNetError: if the folder has no object of ``category``, or none in ``split``.
    """
    index = partnet_index(root)
    if category not in index:
        raise PartNetError(
            f"{root}: no PartNet-Mobility object of category {category!r} "
            f"(it has: {', '.join(sorted(index))})."
        )
    ids = [i for i, f in enumerate(index[category]) if shape_in_split(category, model_key(f), split)]
    if not ids:
        names = ", ".join(f.name for f in index[category])
        raise PartNetError(
            f"{root}: none of the {len(index[category])} {category} objects ({names}) is in the "
            f"{split!r} split "
            "(a seeded hash of the model id puts 30% in test, 70% in train)."
        )
    return ids


def make_partnet_object(root: str | Path, category: str, shape_id: int) -> ObjectDescription:
    """Shape ``shape_id`` of ``category`` in the folder ``root``, normalized, its shape id set."""
    folders = partnet_index(root).get(category, [])
    if not 0 <= shape_id < len(folders):
        raise PartNetError(f"{root}: {category} has shape ids 0..{len(folders) - 1}, got {shape_id}.")
    desc = load_partnet_object(folders[shape_id]).description
    return replace(desc, shape_id=shape_id)


def partnet_categories(root: str | Path) -> list[str]:
    """The benchmark categories the folder has objects of, in the benchmark's order."""
    index = partnet_index(root)
    return [c for c in ALL_CATEGORIES if c in index]


def categories_with_assets(assets: str) -> list[str]:
    """The categories scenes can be built for: all procedural ones, or those a PartNet-Mobility folder has.

    ``assets`` is a scene flag's value (``procedural`` or a folder); the env and the builders both use this.
    """
    from lerobot_scvla.scenes import PROCEDURAL

    if assets == PROCEDURAL:
        from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES

        return list(PROCEDURAL_CATEGORIES)
    return partnet_categories(assets)


__all__ = [
    "DRIFT_STEPS",
    "DRIFT_TOLERANCE",
    "PartNetError",
    "PartNetObject",
    "PartNetWarning",
    "categories_with_assets",
    "load_partnet_object",
    "make_partnet_object",
    "model_key",
    "partnet_categories",
    "partnet_index",
    "partnet_shape_ids",
    "read_obj_vertices",
]
