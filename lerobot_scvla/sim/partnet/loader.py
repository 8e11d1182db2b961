"""One PartNet-Mobility object folder -> a :class:`PartNetObject` (the steps of the package's rules).

:func:`load_partnet_object` reads the category and the URDF, repairs the joints (:mod:`.joints`), groups the
links into a base and parts, reads their meshes (:mod:`.meshes`), picks the targets (:mod:`.targets`),
normalizes, checks the parts at rest (:mod:`.drift`), samples their affordance regions (:mod:`.regions`) and
keeps at most :data:`MAX_TARGETS` targets. Results (and failures) are cached in memory and in the user cache
folder (:mod:`.cache`), keyed by the folder, its files' times and the options.
"""

from __future__ import annotations

import os
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.objects.base import OBJECT_RADIUS, Joint, ObjectDescription, Part, vec3
from lerobot_scvla.sim.objects.mesh import Mesh
from lerobot_scvla.sim.partnet.cache import digest, partnet_cache_dir, read_cached, write_cached
from lerobot_scvla.sim.partnet.decompose import COLLISIONS, coacd_parts
from lerobot_scvla.sim.partnet.drift import DRIFT_TOLERANCE, RestingPart, as_cooked, drift
from lerobot_scvla.sim.partnet.errors import PartNetError, PartNetWarning
from lerobot_scvla.sim.partnet.joints import repair_joints
from lerobot_scvla.sim.partnet.meshes import Piece, link_pieces, piece_mesh
from lerobot_scvla.sim.partnet.regions import HINGE_STRIP, surface_region
from lerobot_scvla.sim.partnet.targets import LIFT_NOUNS, OPEN_NOUNS, Target, classify
from lerobot_scvla.sim.partnet.urdf import UrdfJoint, parse_urdf, read_category
from lerobot_scvla.sim.rotations import axis_angle_matrix
from lerobot_scvla.sim.suction import DEFAULT_SUCTION

LOADER_VERSION = 2
"""Bumped whenever the loader's output changes (it keys the disk cache)."""
MAX_TARGETS = 16
"""At most this many parts are targets; more are frozen into the base (largest regions kept)."""
MIN_TARGET_RANGE = 2.1 * DEFAULT_SUCTION.success_threshold
"""A target's range once normalized (m or rad): a scene starts it at most half-open, so a range of twice the
success threshold (plus 5 %) leaves a successful pull room."""
LIFT_OFF_RANGE = 0.5
"""A lid, cap or cover on a slider lifts off its rim: its range is extended to at least this (normalized)."""
LOAD_BUDGET_S = 120.0
"""An object whose loading takes longer than this (s) is skipped (``LEROBOT_SCVLA_PARTNET_BUDGET``)."""
BUDGET_ENV = "LEROBOT_SCVLA_PARTNET_BUDGET"
COLLISION_ENV = "LEROBOT_SCVLA_PARTNET_COLLISION"
"""``hull`` (default: one convex hull per mesh file, as SAPIEN) or ``coacd`` (:mod:`.decompose`)."""


@dataclass(frozen=True, eq=False)
class PartNetObject:
    """A loaded PartNet-Mobility object.

    Attributes:
        folder: its folder.
        model_id: ``meta.json``'s ``anno_id`` (else the folder's name).
        category: its benchmark category (``meta.json``'s ``model_cat``, possibly mapped).
        description: the normalized object; its parts are the pull-actuatable targets.
        warnings: every warning raised while loading.
        excluded: movable links that are not targets, with the reason.
        notes: adjustments made without a warning (a lid's extended range, ...).
        movable: how many links are on a revolute, prismatic or continuous joint.
        seconds: how long loading took (the first time, before any cache).
    """

    folder: Path
    model_id: str
    category: str
    description: ObjectDescription
    warnings: tuple[str, ...] = ()
    excluded: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()
    movable: int = 0
    seconds: float = 0.0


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
    target: Target | None = None
    range: float = 0.0
    meshes: list[Mesh] = field(default_factory=list)


def load_budget() -> float:
    """The time budget (s) of one object's loading: :data:`BUDGET_ENV`, else :data:`LOAD_BUDGET_S`."""
    try:
        return float(os.environ.get(BUDGET_ENV) or LOAD_BUDGET_S)
    except ValueError:
        return LOAD_BUDGET_S


class _Loader:
    def __init__(self, folder: Path, collision: str, category_map: dict[str, str] | None, budget: float):
        self.folder = folder
        self.collision = collision
        self.category_map = category_map
        self.budget = budget
        self.t0 = time.perf_counter()
        self.warnings: list[str] = []
        self.notes: list[str] = []
        self.excluded: dict[str, str] = {}

    def warn(self, msg: str) -> None:
        text = f"{self.folder.name}: {msg}"
        self.warnings.append(text)
        warnings.warn(text, PartNetWarning, stacklevel=4)

    def exclude(self, link: str, reason: str, warn: bool = True) -> None:
        self.excluded[link] = reason
        if warn:
            self.warn(f"{link} is not a target: {reason}.")

    def check_time(self, stage: str) -> None:
        spent = time.perf_counter() - self.t0
        if spent > self.budget:
            raise PartNetError(
                f"{self.folder}: loading took over its {self.budget:.0f} s budget ({spent:.0f} s, "
                f"at {stage}); "
                f"{BUDGET_ENV}=<seconds> raises it."
            )

    def load(self) -> PartNetObject:
        category, model_id = read_category(self.folder, self.category_map)
        urdf = self.folder / "mobility.urdf"
        if not urdf.is_file():
            raise PartNetError(f"{urdf}: missing.")
        links, raw_joints = parse_urdf(urdf)
        joints = repair_joints(self.folder, links, raw_joints, self.warn)
        by_child = {j.child: j for j in joints}
        roots = [name for name in links if name not in by_child]
        if len(roots) != 1:
            raise PartNetError(f"{urdf}: expected one root link, found {roots}.")
        labels = {j.child: j.note for j in joints}
        frames: dict[str, NDArray[np.float64]] = {roots[0]: np.eye(4)}

        def frame(name: str) -> NDArray[np.float64]:  # the closed state: every joint at its lower limit
            if name not in frames:
                j = by_child[name]
                motion = np.eye(4)
                if j.kind == "revolute":
                    motion[:3, :3] = axis_angle_matrix(j.axis, j.lower)
                elif j.kind == "prismatic":
                    motion[:3, 3] = j.axis * j.lower
                frames[name] = frame(j.parent) @ j.origin @ motion
            return frames[name]

        def mover(name: str) -> UrdfJoint | None:  # the top movable joint of a link's chain to the root
            top = None
            while name in by_child:
                j = by_child[name]
                if j.kind in ("revolute", "prismatic"):
                    top = j
                name = j.parent
            return top

        groups: dict[str, _Group] = {"base": _Group("base", [])}
        for name in links:
            j, own = mover(name), by_child.get(name)
            if own is not None and own.kind == "continuous":
                self.exclude(
                    name, "a continuous joint (a knob or wheel turns about its own axis)", warn=False
                )
            if j is None:
                groups["base"].links.append(name)
                continue
            if own is not None and own.kind in ("revolute", "prismatic") and own is not j:
                self.exclude(name, f"its joint is nested under {j.child}'s; frozen into that part")
            groups.setdefault(j.child, _Group(j.child, [], j)).links.append(name)
        decompose = coacd_parts if self.collision == "coacd" else None
        for g in groups.values():
            for name in g.links:
                g.pieces += link_pieces(self.folder, links[name], frame(name), self.warn, decompose)
                self.check_time(f"reading {name}'s meshes")
            if g.joint is not None:
                jf = frame(g.joint.parent) @ g.joint.origin
                g.origin, g.axis = jf[:3, 3].copy(), jf[:3, :3] @ g.joint.axis
                g.axis = g.axis / np.linalg.norm(g.axis)
                g.label = next((labels[n] for n in [g.joint.child, *g.links] if labels.get(n)), "")
        movable = sum(j.kind in ("revolute", "prismatic", "continuous") for j in joints)
        parts = [g for k, g in groups.items() if k != "base"]
        base = groups["base"]
        for g in list(parts):
            if not g.pieces:
                self.exclude(g.name, "no usable mesh")
                parts.remove(g)
        if not base.pieces:
            raise PartNetError(f"{self.folder}: the base has no usable mesh (see the warnings above).")
        s = self._normalize([base, *parts])
        for g in parts:
            g.meshes = as_cooked([piece_mesh(p) for p in g.pieces])
        base.meshes = as_cooked([piece_mesh(p) for p in base.pieces])
        self.check_time("cooking the hulls")
        base_centre = np.concatenate([p.points for p in base.pieces]).mean(0)
        targets = [g for g in parts if self._is_target(category, g, s, base_centre)]
        resting = [RestingPart(g.meshes, g.joint.kind, g.axis, g.origin, g.range) for g in targets]  # type: ignore[union-attr]
        for g, d in zip(list(targets), drift(base.meshes, resting), strict=True):
            if d > DRIFT_TOLERANCE:
                self.exclude(g.name, f"it drifts by {d:.3f} at rest (it interpenetrates another part)")
                targets.remove(g)
        self.check_time("the at-rest check")
        described: list[tuple[Part, float]] = []
        for g in targets:
            others = [m for o in [base, *parts] if o is not g for m in o.meshes]
            part = self._part(g, others)
            if part is not None:
                described.append((part, sum(r.area for r in part.region)))
            self.check_time(f"{g.name}'s region")
        if len(described) > MAX_TARGETS:
            described.sort(key=lambda pa: -pa[1])
            for part, _ in described[MAX_TARGETS:]:
                self.exclude(part.name, f"more than {MAX_TARGETS} targets (the largest regions are kept)")
            described = described[:MAX_TARGETS]
        if not described:
            reasons = _summary(self.excluded) or "no movable joint"
            raise PartNetError(f"{self.folder}: no pull-actuatable part is left ({reasons}).")
        names = {p.name for p, _ in described}
        base_meshes = list(base.meshes)
        for g in parts:  # movable links that are not targets stay, fixed, with the base
            if g.name not in names:
                base_meshes += g.meshes
        desc = ObjectDescription(
            category,
            0,
            tuple(base_meshes),
            tuple(p for p, _ in described),
            {"model_id": model_id, "source": "partnet", "collision": self.collision},
        )
        return PartNetObject(
            self.folder,
            model_id,
            category,
            desc,
            tuple(self.warnings),
            dict(self.excluded),
            tuple(self.notes),
            movable,
            time.perf_counter() - self.t0,
        )

    def _normalize(self, groups: list[_Group]) -> float:
        """Centres and scales every piece and joint origin (closed-state box, half-diagonal OBJECT_RADIUS)."""
        allpts = np.concatenate([p.points for g in groups for p in g.pieces])
        lo, hi = allpts.min(0), allpts.max(0)
        offset = -(lo + hi) / 2.0
        s = OBJECT_RADIUS / (np.linalg.norm(hi - lo) / 2.0)
        sim = np.eye(4)
        sim[:3, :3] *= s
        sim[:3, 3] = offset * s
        for g in groups:
            for p in g.pieces:
                p.points = (p.points + offset) * s
                p.visual_transform = sim @ p.visual_transform
            if g.origin is not None:
                g.origin = (g.origin + offset) * s
        return float(s)

    def _is_target(self, category: str, g: _Group, s: float, base_centre: NDArray[np.float64]) -> bool:
        j = g.joint
        assert j is not None and g.axis is not None
        found = classify(category, g.label, j.kind, abs(g.axis[2]) > 0.9)
        if isinstance(found, str):
            self.exclude(g.name, found, warn=False)
            return False
        g.target = found
        rng = (j.upper - j.lower) * (s if j.kind == "prismatic" else 1.0)
        if j.kind == "prismatic" and found.noun in LIFT_NOUNS:
            away = np.concatenate([p.points for p in g.pieces]).mean(0) - base_centre
            if (
                g.axis @ away < 0
            ):  # the annotated range pushes the lid into the body: it lifts off the other way
                g.axis = -g.axis
                self.notes.append(f"{g.name}: its slider moved it into the body; it lifts off the other way")
            if rng < LIFT_OFF_RANGE:
                self.notes.append(
                    f"{g.name}: its slider's range {rng:.3f} is extended to {LIFT_OFF_RANGE} "
                    "(a lid lifts off)"
                )
                rng = LIFT_OFF_RANGE
        if rng < MIN_TARGET_RANGE:
            self.exclude(g.name, f"it opens by only {rng:.3f} (< {MIN_TARGET_RANGE:.2f}) once normalized")
            return False
        g.range = float(rng)
        return True

    def _part(self, g: _Group, others: list[Mesh]) -> Part | None:
        j, t = g.joint, g.target
        assert j is not None and t is not None and g.axis is not None and g.origin is not None
        backoff = DEFAULT_SUCTION.approach_backoff
        region = surface_region(g.meshes, others, j.kind, g.axis, g.origin, backoff)
        if isinstance(region, str):
            self.exclude(g.name, region)
            return None
        joint = Joint(j.kind, vec3(g.axis), vec3(g.origin), float(g.range))  # type: ignore[arg-type]
        min_lever = HINGE_STRIP * region.reach if j.kind == "revolute" else 0.0
        return Part(
            g.name,
            t.noun,
            joint,
            tuple(g.meshes),
            region.rects,
            vec3(region.normal),
            float(min_lever),
            t.verb,
        )


def _summary(excluded: dict[str, str]) -> str:
    """``link: reason`` per reason (links sharing one are listed together, shortened past three)."""
    by_reason: dict[str, list[str]] = {}
    for link, reason in excluded.items():
        by_reason.setdefault(reason, []).append(link)
    parts = []
    for reason, names in by_reason.items():
        who = ", ".join(names) if len(names) <= 3 else f"{names[0]} ... {names[-1]} ({len(names)} links)"
        parts.append(f"{who}: {reason}")
    return "; ".join(parts)


_OBJECTS: dict[tuple, PartNetObject | PartNetError] = {}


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


def load_partnet_object(
    folder: str | Path,
    collision: str | None = None,
    category_map: dict[str, str] | None = None,
    budget_s: float | None = None,
    use_disk_cache: bool = True,
) -> PartNetObject:
    """Loads (and caches) one PartNet-Mobility object; see the package's rules.

    Warnings (:class:`PartNetWarning`) are raised once, when the object is first loaded on this machine (a
    load from the disk cache keeps them in :attr:`PartNetObject.warnings`). A failure is cached too.

    Args:
        folder: the object's folder.
        collision: ``hull`` or ``coacd`` (default: ``$LEROBOT_SCVLA_PARTNET_COLLISION``, else ``hull``).
        category_map: PartNet categories mapped onto benchmark ones (default:
            ``$LEROBOT_SCVLA_PARTNET_CATEGORY_MAP``).
        budget_s: the time budget (default :func:`load_budget`).
        use_disk_cache: read and write the user cache folder.

    Raises:
        PartNetError: when the object cannot be used (no category, no base mesh, no pull-actuatable part, over
            its time budget).
    """
    path = Path(folder).expanduser().resolve()
    if not path.is_dir():
        raise PartNetError(f"{path}: not a folder.")
    collision = collision or os.environ.get(COLLISION_ENV) or "hull"
    if collision not in COLLISIONS:
        raise PartNetError(f"collision={collision!r}: use one of {', '.join(COLLISIONS)}.")
    budget = load_budget() if budget_s is None else float(budget_s)
    cmap = None if category_map is None else dict(sorted(category_map.items()))
    opts = (collision, tuple((cmap or {}).items()) if cmap is not None else None, budget)
    key = (str(path), _stamp(path), opts)
    if key not in _OBJECTS:
        if len(_OBJECTS) >= 256:
            _OBJECTS.pop(next(iter(_OBJECTS)))
        disk = partnet_cache_dir("objects") / f"{digest(LOADER_VERSION, *key)}.pkl"
        found = read_cached(disk) if use_disk_cache else None
        if not isinstance(found, (PartNetObject, PartNetError)):
            try:
                found = _Loader(path, collision, cmap, budget).load()
            except PartNetError as exc:
                found = exc
            except (
                ValueError,
                RuntimeError,
                OSError,
                IndexError,
                KeyError,
            ) as exc:  # never one object's crash
                found = PartNetError(f"{path}: loading failed ({type(exc).__name__}: {exc}).")
            if use_disk_cache:
                write_cached(disk, found)
        _OBJECTS[key] = found
    found = _OBJECTS[key]
    if isinstance(found, PartNetError):
        raise PartNetError(str(found))
    return found


__all__ = [
    "LIFT_OFF_RANGE",
    "LOADER_VERSION",
    "LOAD_BUDGET_S",
    "MAX_TARGETS",
    "MIN_TARGET_RANGE",
    "OPEN_NOUNS",
    "PartNetObject",
    "load_budget",
    "load_partnet_object",
]
