"""Procedural articulated objects: the description every generator returns, and the generator interface.

An :class:`ObjectDescription` is pure geometry (no SAPIEN): a static base and movable :class:`Part` s made
of axis-aligned :class:`Box` and :class:`Cylinder` primitives, all given in the *object frame at the closed
state* (every joint at ``q = 0``). Each part's local frame is the object frame at ``q = 0``; at joint value
``q`` the part moves by :meth:`Part.transform`. Every joint opens towards positive ``q`` and its lower limit
``0`` is the closed state (the limit nearest rest), so "opening direction" is simply ``+q``.

Each part carries its task words, its affordance region (rectangles on its pullable faces where a suction pull
along the face normal succeeds) and the movable face's outward normal. The world, the labels and the oracle
all read these, so geometry and ground truth cannot disagree.
"""

from __future__ import annotations

import hashlib
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar, Literal

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.scenes import shape_in_split
from lerobot_scvla.sim.rotations import axis_angle_matrix

Vec3 = tuple[float, float, float]
Colour = tuple[float, float, float]

OBJECT_RADIUS = 1.0
"""Objects are normalized so that half the diagonal of their closed-state bounding box is this many units."""

MIN_JOINT_RANGE = 0.25
"""Every movable part opens by at least this much (m or rad), so the 0.1 success threshold can be met."""


def vec3(v: Sequence[float]) -> Vec3:
    """The first three entries of ``v`` as a tuple of Python floats."""
    return (float(v[0]), float(v[1]), float(v[2]))


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in its part's frame.

    Attributes:
        center: the box centre.
        half_size: half extents along x, y, z.
        colour: RGB in [0, 1].
    """

    center: Vec3
    half_size: Vec3
    colour: Colour = (0.6, 0.6, 0.6)

    def scaled(self, s: float, offset: NDArray[np.float64]) -> Box:
        """This box with coordinates ``(x + offset) * s``."""
        return replace(
            self,
            center=vec3((np.asarray(self.center) + offset) * s),
            half_size=vec3(np.asarray(self.half_size) * s),
        )

    def aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(low, high)`` corners."""
        c, h = np.asarray(self.center), np.asarray(self.half_size)
        return c - h, c + h


@dataclass(frozen=True)
class Cylinder:
    """A solid cylinder whose axis is one of the part frame's axes.

    Attributes:
        center: the centre of the cylinder.
        radius: its radius.
        half_length: half its length along ``axis``.
        axis: 0, 1 or 2 (x, y or z).
        colour: RGB in [0, 1].
    """

    center: Vec3
    radius: float
    half_length: float
    axis: int = 2
    colour: Colour = (0.6, 0.6, 0.6)

    def scaled(self, s: float, offset: NDArray[np.float64]) -> Cylinder:
        """This cylinder with coordinates ``(x + offset) * s``."""
        return replace(
            self,
            center=vec3((np.asarray(self.center) + offset) * s),
            radius=self.radius * s,
            half_length=self.half_length * s,
        )

    def aabb(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """``(low, high)`` corners."""
        h = np.full(3, self.radius)
        h[self.axis] = self.half_length
        c = np.asarray(self.center)
        return c - h, c + h


Primitive = Box | Cylinder


@dataclass(frozen=True)
class Rect:
    """A rectangle on a part's surface (part frame, closed state): a piece of an affordance region.

    Attributes:
        center: the rectangle's centre, on the surface.
        normal: the surface's outward unit normal.
        axis_u: a unit in-plane direction; the other in-plane direction is ``v = normal x axis_u``.
        half_u: half extent along ``axis_u``.
        half_v: half extent along ``v``.
    """

    center: Vec3
    normal: Vec3
    axis_u: Vec3
    half_u: float
    half_v: float

    @property
    def axis_v(self) -> NDArray[np.float64]:
        """The second in-plane direction ``normal x axis_u``."""
        return np.cross(self.normal, self.axis_u)

    @property
    def area(self) -> float:
        """The rectangle's area."""
        return 4.0 * self.half_u * self.half_v

    def scaled(self, s: float, offset: NDArray[np.float64]) -> Rect:
        """This rectangle with coordinates ``(x + offset) * s``."""
        return replace(
            self,
            center=vec3((np.asarray(self.center) + offset) * s),
            half_u=self.half_u * s,
            half_v=self.half_v * s,
        )


@dataclass(frozen=True)
class Joint:
    """A part's joint to the base, in the object frame; ``q = 0`` is closed, ``+q`` opens.

    Attributes:
        kind: ``prismatic`` (slides along ``axis``) or ``revolute`` (turns about the line through ``origin``
            along ``axis``, right-handed).
        axis: unit direction.
        origin: a point on the axis (only used by revolute joints).
        limit: the upper limit (the lower is 0), in scene units or radians; at least :data:`MIN_JOINT_RANGE`.
    """

    kind: Literal["prismatic", "revolute"]
    axis: Vec3
    origin: Vec3
    limit: float


@dataclass(frozen=True)
class Part:
    """A movable link: geometry, joint and the ground truth of pulling it open.

    Attributes:
        name: unique within the object, e.g. ``drawer_1``.
        noun: the part's noun in task words, e.g. ``drawer``.
        joint: its joint to the base.
        shapes: its primitives (handles included), part frame.
        region: the affordance region: rectangles on its pullable faces, hinge strip already cut away.
        normal: the movable face's outward normal at ``q = 0`` (part frame).
        min_lever: for revolute parts, the width of the strip along the hinge axis where a pull fails (the
            region leaves it out; the world sets the joint damping from it); 0 for prismatic parts.
        verb: the task's verb (``open``, ``lift``, ``pull``, ``rotate``, ``turn``, ...), the real action on
            this part; ``open`` for drawers, doors and lids.
    """

    name: str
    noun: str
    joint: Joint
    shapes: tuple[Primitive, ...]
    region: tuple[Rect, ...]
    normal: Vec3
    min_lever: float = 0.0
    verb: str = "open"

    @property
    def task(self) -> str:
        """The plain task, e.g. ``open the drawer`` or ``lift the lid``."""
        return f"{self.verb} the {self.noun}"

    def transform(self, q: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The part's rigid motion at joint value ``q`` in the object frame: ``x -> R @ x + t``."""
        axis = np.asarray(self.joint.axis, dtype=np.float64)
        if self.joint.kind == "prismatic":
            return np.eye(3), axis * q
        rot = axis_angle_matrix(axis, q)
        origin = np.asarray(self.joint.origin, dtype=np.float64)
        return rot, origin - rot @ origin


@dataclass(frozen=True)
class ObjectDescription:
    """One procedural object: a static base and movable parts.

    Attributes:
        category: its PartNet category, e.g. ``StorageFurniture``.
        shape_id: its shape id within the category.
        base: the static body's primitives (object frame).
        parts: the movable parts; every one is a possible target.
        attributes: free-form descriptors of the shape (for logs and tests), e.g. ``{"handle": "bar"}``.
    """

    category: str
    shape_id: int
    base: tuple[Primitive, ...]
    parts: tuple[Part, ...]
    attributes: dict[str, str | int | float] = field(default_factory=dict, compare=False)

    def bounds(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The closed-state axis-aligned bounding box ``(low, high)`` of all primitives."""
        boxes = [s.aabb() for s in self.base] + [s.aabb() for p in self.parts for s in p.shapes]
        return np.min([b[0] for b in boxes], axis=0), np.max([b[1] for b in boxes], axis=0)

    def normalized(self, radius: float = OBJECT_RADIUS) -> ObjectDescription:
        """Centres the closed-state bounding box at the origin and scales it to half-diagonal ``radius``.

        Prismatic limits and revolute ``min_lever`` s scale with the geometry; revolute limits do not.

        Raises:
            ValueError: if a joint range is below :data:`MIN_JOINT_RANGE` after scaling.
        """
        lo, hi = self.bounds()
        offset = -(lo + hi) / 2.0
        s = radius / (np.linalg.norm(hi - lo) / 2.0)
        parts = []
        for p in self.parts:
            j = p.joint
            limit = j.limit * s if j.kind == "prismatic" else j.limit
            if limit < MIN_JOINT_RANGE:
                raise ValueError(
                    f"{self.category} shape {self.shape_id}: {p.name} opens by {limit:.3f} "
                    f"< {MIN_JOINT_RANGE}."
                )
            parts.append(
                replace(
                    p,
                    joint=replace(j, origin=vec3((np.asarray(j.origin) + offset) * s), limit=float(limit)),
                    shapes=tuple(x.scaled(s, offset) for x in p.shapes),
                    region=tuple(r.scaled(s, offset) for r in p.region),
                    min_lever=p.min_lever * s,
                )
            )
        return replace(self, base=tuple(x.scaled(s, offset) for x in self.base), parts=tuple(parts))


# ------------------------------------------------------------------------------------------ building helpers
def box_face_rect(box: Box, normal: Sequence[float]) -> Rect:
    """The face of an axis-aligned ``box`` whose outward normal is the axis direction ``normal`` (e.g. +x)."""
    n = np.asarray(normal, dtype=np.float64)
    k = int(np.argmax(np.abs(n)))
    c = np.asarray(box.center, dtype=np.float64).copy()
    h = np.asarray(box.half_size, dtype=np.float64)
    c[k] += np.sign(n[k]) * h[k]
    iu, iv = [i for i in range(3) if i != k]
    axis_u = np.zeros(3)
    axis_u[iu] = 1.0
    return Rect(center=vec3(c), normal=vec3(n), axis_u=vec3(axis_u), half_u=float(h[iu]), half_v=float(h[iv]))


def cut_hinge_strip(rect: Rect, joint: Joint, min_lever: float) -> Rect | None:
    """``rect`` without the points closer than ``min_lever`` to a revolute joint's axis (``None`` if all are).

    The rectangle must have one in-plane axis parallel to the hinge (true for the axis-aligned generators).
    """
    a = np.asarray(joint.axis, dtype=np.float64)
    o = np.asarray(joint.origin, dtype=np.float64)
    c = np.asarray(rect.center, dtype=np.float64)
    u = np.asarray(rect.axis_u, dtype=np.float64)
    v = rect.axis_v
    if abs(abs(u @ a) - 1.0) < 1e-6:  # hinge along u: cut along v
        across, half_across = v, rect.half_v
    elif abs(abs(v @ a) - 1.0) < 1e-6:
        across, half_across = u, rect.half_u
    else:
        raise ValueError("cut_hinge_strip needs a rectangle with an in-plane axis parallel to the hinge.")
    # Distance from the axis of points c + s * across (s in [-h, h]); the hinge usually lies beside the rect.
    rel = c - o
    rel_perp = rel - (rel @ a) * a
    n_off = rel_perp - (rel_perp @ across) * across  # the out-of-line offset (face offset from the axis)
    s0 = -(rel_perp @ across)  # s at the foot of the axis
    lo, hi = -half_across, half_across
    # Keep s with (s - s0)^2 + |n_off|^2 >= min_lever^2.
    d2 = min_lever**2 - float(n_off @ n_off)
    if d2 > 0:
        gap = np.sqrt(d2)
        if s0 <= lo:
            lo = max(lo, s0 + gap)
        elif s0 >= hi:
            hi = min(hi, s0 - gap)
        else:  # hinge inside the rectangle's span: keep the larger side
            if hi - (s0 + gap) >= (s0 - gap) - lo:
                lo = max(lo, s0 + gap)
            else:
                hi = min(hi, s0 - gap)
    if hi - lo <= 1e-6:
        return None
    mid = (lo + hi) / 2.0
    new_c = c + mid * across
    half = (hi - lo) / 2.0
    if across is v:
        return replace(rect, center=vec3(new_c), half_v=float(half))
    return replace(rect, center=vec3(new_c), half_u=float(half))


def opening_axis(free_edge_dir: Sequence[float], normal: Sequence[float]) -> Vec3:
    """The revolute axis direction whose positive rotation swings the free edge out along ``normal``."""
    return vec3(np.cross(np.asarray(free_edge_dir, float), np.asarray(normal, float)))


def revolute_part(
    name: str,
    noun: str,
    shapes: Sequence[Primitive],
    pull_faces: Sequence[Rect],
    normal: Sequence[float],
    hinge_origin: Sequence[float],
    free_edge_dir: Sequence[float],
    limit: float,
    min_lever: float,
) -> Part:
    """A revolute part whose free edge lies along ``free_edge_dir`` from the hinge through ``hinge_origin``.

    The hinge axis is chosen so that ``+q`` opens (the free edge moves along ``normal``); the hinge strip of
    width ``min_lever`` is cut from every pull face.
    """
    joint = Joint("revolute", opening_axis(free_edge_dir, normal), vec3(hinge_origin), float(limit))
    region = tuple(r for r in (cut_hinge_strip(f, joint, min_lever) for f in pull_faces) if r is not None)
    return Part(name, noun, joint, tuple(shapes), region, vec3(normal), float(min_lever))


def prismatic_part(
    name: str,
    noun: str,
    shapes: Sequence[Primitive],
    pull_faces: Sequence[Rect],
    normal: Sequence[float],
    limit: float,
) -> Part:
    """A part sliding out along ``normal`` by up to ``limit``."""
    joint = Joint("prismatic", vec3(normal), (0.0, 0.0, 0.0), float(limit))
    return Part(name, noun, joint, tuple(shapes), tuple(pull_faces), vec3(normal), 0.0)


def random_colour(rng: np.random.Generator, lo: float = 0.15, hi: float = 0.9) -> Colour:
    """A random RGB colour with components in ``[lo, hi]``."""
    return vec3(rng.uniform(lo, hi, size=3))


def wood_or_paint(rng: np.random.Generator) -> Colour:
    """A furniture-like colour: a wood tone, a white/grey or a saturated paint."""
    kind = rng.integers(3)
    if kind == 0:
        base = np.array([0.55, 0.38, 0.22]) * rng.uniform(0.7, 1.3)
        return vec3(np.clip(base + rng.normal(0, 0.04, 3), 0.05, 0.95))
    if kind == 1:
        g = rng.uniform(0.55, 0.92)
        return vec3(np.clip(g + rng.normal(0, 0.02, 3), 0.05, 0.95))
    return random_colour(rng)


def handle_colour(rng: np.random.Generator) -> Colour:
    """A handle colour: metal grey, black or brass."""
    options = [(0.75, 0.75, 0.78), (0.1, 0.1, 0.1), (0.7, 0.55, 0.25), (0.45, 0.45, 0.48)]
    c = np.asarray(options[rng.integers(len(options))]) + rng.normal(0, 0.03, 3)
    return vec3(np.clip(c, 0.02, 0.98))


# ------------------------------------------------------------------------------------------------ generators
def stable_int(*parts: object) -> int:
    """A 64-bit hash of the parts' ``str`` s joined by ``|`` (SHA-256: the same in every process)."""
    return int.from_bytes(hashlib.sha256("|".join(map(str, parts)).encode()).digest()[:8], "little")


class ObjectGenerator(ABC):
    """A parametric generator of one category's objects.

    A shape is a pure function of its id: :meth:`make` seeds the rng from ``(category, shape_id)``. Shape ids
    ``0 .. num_shapes - 1`` are split into train and test shapes by
    :func:`lerobot_scvla.scenes.shape_in_split`.
    """

    category: ClassVar[str]
    num_shapes: ClassVar[int] = 1000

    @abstractmethod
    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """Draws shape ``shape_id``'s raw (un-normalized) description from ``rng``."""

    def shape_rng(self, shape_id: int) -> np.random.Generator:
        """The rng that defines shape ``shape_id`` (independent of split, seed and scene)."""
        return np.random.default_rng(stable_int("shape", self.category, shape_id))

    def make(self, shape_id: int) -> ObjectDescription:
        """Shape ``shape_id``, normalized to :data:`OBJECT_RADIUS` at the origin."""
        if not 0 <= shape_id < self.num_shapes:
            raise ValueError(f"{self.category} has shape ids 0..{self.num_shapes - 1}, got {shape_id}.")
        return self.generate(shape_id, self.shape_rng(shape_id)).normalized()

    def shape_ids(self, split: str) -> list[int]:
        """The shape ids of ``split`` (``test_b`` shares ``test``'s)."""
        return [i for i in range(self.num_shapes) if shape_in_split(self.category, i, split)]
