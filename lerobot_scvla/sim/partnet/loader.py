"""One PartNet-Mobility object folder -> a :class:`PartNetObject` (the steps of the package's rules).

:func:`load_partnet_object` reads the category and the URDF, repairs the joints (:mod:`.joints`), groups the
links into a base and parts, reads their meshes (:mod:`.meshes`), normalizes, checks each part at rest
(:mod:`.drift`), finds its affordance region (:mod:`.regions`) and keeps at most :data:`MAX_TARGETS` targets.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.base import (
    MIN_JOINT_RANGE,
    OBJECT_RADIUS,
    Joint,
    ObjectDescription,
    Part,
    vec3,
)
from lerobot_scvla.sim.objects.mesh import Mesh
from lerobot_scvla.sim.partnet.drift import DRIFT_TOLERANCE, RestingPart, as_cooked, drift
from lerobot_scvla.sim.partnet.errors import PartNetError, PartNetWarning
from lerobot_scvla.sim.partnet.joints import repair_joints
from lerobot_scvla.sim.partnet.meshes import Piece, link_pieces, piece_mesh
from lerobot_scvla.sim.partnet.regions import HINGE_STRIP, movable_face, pull_direction
from lerobot_scvla.sim.partnet.urdf import UrdfJoint, parse_urdf, read_category
from lerobot_scvla.sim.rotations import axis_angle_matrix

MAX_TARGETS = 16
"""At most this many parts are targets; more are frozen into the base (largest regions kept)."""
OPEN_NOUNS = ("door", "drawer", "lid", "cover", "cap", "flap", "window", "hatch", "screen", "seat", "board")
"""Part nouns whose task verb is ``open``."""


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


@dataclass
class _Group:
    """A base or a part: its links, meshes and (for a part) its joint."""

    name: str
    links: list[str]
    joint: UrdfJoint | None = None
    pieces: list[Piece] = field(default_factory=list)
    axis: NDArray[np.float64] | None = None  # object frame
    origin: NDArray[np.float64] | None = None
    label: str = ""


class _Loader:
    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self.warnings: list[str] = []
        self.excluded: dict[str, str] = {}

    def warn(self, msg: str) -> None:
        text = f"{self.folder.name}: {msg}"
        self.warnings.append(text)
        warnings.warn(text, PartNetWarning, stacklevel=4)

    def exclude(self, link: str, reason: str, warn: bool = True) -> None:
        self.excluded[link] = reason
        if warn:
            self.warn(f"{link} is not a target: {reason}.")

    def load(self) -> PartNetObject:
        category, model_id = read_category(self.folder)
        urdf = self.folder / "mobility.urdf"
        if not urdf.is_file():
            raise PartNetError(f"{urdf}: missing.")
        links, raw_joints = parse_urdf(urdf)
        joints = repair_joints(self.folder, links, raw_joints, self.warn)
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
                    motion[:3, :3] = axis_angle_matrix(j.axis, j.lower)
                elif j.kind == "prismatic":
                    motion[:3, 3] = j.axis * j.lower
                frames[name] = frame(j.parent) @ j.origin @ motion
            return frames[name]

        # Group links: a movable joint whose chain to the root is fixed starts a part.
        def mover(name: str) -> UrdfJoint | None:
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
                g.pieces += link_pieces(self.folder, links[name], frame(name), self.warn)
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
        meshes = {id(g): as_cooked([piece_mesh(p) for p in g.pieces]) for g in [base, *parts]}
        # Drift at rest, against the base.
        resting = [RestingPart(meshes[id(g)], g.joint.kind, g.axis, g.origin, rng) for g, rng in targets]
        moved = drift(meshes[id(base)], resting)
        kept = []
        for (g, rng), d in zip(targets, moved, strict=True):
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

    def _part(self, g: _Group, meshes: list[Mesh], rng: float) -> Part | None:
        j = g.joint
        assert j is not None and g.axis is not None and g.origin is not None
        axis = g.axis / np.linalg.norm(g.axis)
        origin = g.origin
        n_est = pull_direction(meshes, j.kind != "prismatic", axis, origin)
        region, normal, reach = movable_face(meshes, n_est, axis, origin, j.kind == "revolute")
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
        joint = Joint(j.kind, vec3(axis), vec3(origin), float(rng))  # type: ignore[arg-type]
        min_lever = HINGE_STRIP * reach if j.kind == "revolute" else 0.0
        return Part(g.name, noun, joint, tuple(meshes), tuple(region), vec3(normal), float(min_lever), verb)


def _noun(label: str) -> str:
    for prefix in ("rotation_", "slider_", "translation_", "hinge_"):
        if label.startswith(prefix):
            label = label[len(prefix) :]
    return label.replace("_", " ").strip()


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
    """Loads (and caches, by folder and file times) one PartNet-Mobility object; see the package's rules.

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


__all__ = ["MAX_TARGETS", "OPEN_NOUNS", "PartNetObject", "load_partnet_object"]
