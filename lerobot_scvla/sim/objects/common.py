"""Helpers shared by the generators of the 24 categories added after the first six.

Kept apart from :mod:`lerobot_scvla.sim.objects.parts`, so the first six categories' shapes stay
byte-identical.

Conventions as everywhere (object frame, closed state): the front faces ``+x``, ``z`` is up. Revolute hinges
are put on the plane of their pull face (as :func:`~lerobot_scvla.sim.objects.parts.make_door` does), so the
hinge strip :func:`~lerobot_scvla.sim.objects.base.cut_hinge_strip` removes is exactly where a pull along the
face normal has too short a lever.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from lerobot_scvla.sim.objects.base import (
    MIN_JOINT_RANGE,
    Box,
    Colour,
    Cylinder,
    ObjectDescription,
    Part,
    Primitive,
    Rect,
    box_face_rect,
    vec3,
)

MIN_TRAVEL = 0.32
"""Prismatic parts of the new generators open at least this much once normalized (the floor is 0.25)."""


def axis_vec(axis: int, sign: float = 1.0) -> tuple[float, float, float]:
    """The unit vector along axis ``axis`` (0, 1, 2) with ``sign``."""
    v = [0.0, 0.0, 0.0]
    v[axis] = float(np.sign(sign))
    return (v[0], v[1], v[2])


def sub_rect(rect: Rect, u_range: tuple[float, float], v_range: tuple[float, float]) -> Rect:
    """The part of ``rect`` with in-plane coordinates (relative to its centre) in ``u_range`` × ``v_range``.

    Ranges are clipped to the rectangle; coordinates are along ``rect.axis_u`` and ``rect.axis_v``.

    Raises:
        ValueError: if the clipped range is empty.
    """
    u0, u1 = max(u_range[0], -rect.half_u), min(u_range[1], rect.half_u)
    v0, v1 = max(v_range[0], -rect.half_v), min(v_range[1], rect.half_v)
    if u1 - u0 <= 1e-9 or v1 - v0 <= 1e-9:
        raise ValueError("sub_rect: empty range.")
    c = np.asarray(rect.center) + (u0 + u1) / 2.0 * np.asarray(rect.axis_u) + (v0 + v1) / 2.0 * rect.axis_v
    return replace(rect, center=vec3(c), half_u=(u1 - u0) / 2.0, half_v=(v1 - v0) / 2.0)


def face_part(box: Box, normal: Sequence[float], axis: int, lo: float, hi: float) -> Rect:
    """The face of ``box`` with outward ``normal``, cut to object coordinates ``lo..hi`` along ``axis``."""
    rect = box_face_rect(box, normal)
    c = np.asarray(rect.center)
    u, v = np.asarray(rect.axis_u), rect.axis_v
    big = 1e9
    if abs(u[axis]) > 0.5:
        s = float(np.sign(u[axis]))
        a, b = sorted(((lo - c[axis]) * s, (hi - c[axis]) * s))
        return sub_rect(rect, (a, b), (-big, big))
    if abs(v[axis]) > 0.5:
        s = float(np.sign(v[axis]))
        a, b = sorted(((lo - c[axis]) * s, (hi - c[axis]) * s))
        return sub_rect(rect, (-big, big), (a, b))
    raise ValueError("face_part: axis is the face's normal axis.")


def disk_rects(
    center: Sequence[float], radius: float, normal: Sequence[float], axis_u: Sequence[float]
) -> list[Rect]:
    """Overlapping rectangles inscribed in a disk (covering ~93 % of it), as the round trash-can lids use.

    ``axis_u`` should be parallel to a hinge if there is one, so the hinge strip can be cut from each.
    """
    return [
        Rect(vec3(center), vec3(normal), vec3(axis_u), radius * np.cos(a), radius * np.sin(a))
        for a in np.radians([15.0, 32.0, 45.0, 58.0, 75.0])
    ]


def cylinder_cap_rects(cyl: Cylinder, sign: float, axis_u: Sequence[float]) -> list[Rect]:
    """:func:`disk_rects` on the ``+`` (``sign > 0``) or ``-`` cap of ``cyl``."""
    c = np.asarray(cyl.center, dtype=np.float64).copy()
    c[cyl.axis] += np.sign(sign) * cyl.half_length
    return disk_rects(c, cyl.radius, axis_vec(cyl.axis, sign), axis_u)


def knob_top_rect(cyl: Cylinder, sign: float, axis_u: Sequence[float]) -> Rect:
    """The square inscribed in a cylinder's cap (a knob's pullable top)."""
    c = np.asarray(cyl.center, dtype=np.float64).copy()
    c[cyl.axis] += np.sign(sign) * cyl.half_length
    side = cyl.radius / np.sqrt(2.0)
    return Rect(vec3(c), axis_vec(cyl.axis, sign), vec3(axis_u), side, side)


def box_between(lo: Sequence[float], hi: Sequence[float], colour: Colour) -> Box:
    """An axis-aligned box spanning ``lo .. hi`` (corners in any order)."""
    a, b = np.minimum(lo, hi), np.maximum(lo, hi)
    return Box(vec3((a + b) / 2.0), vec3((b - a) / 2.0), colour)


def metal(rng: np.random.Generator) -> Colour:
    """A metal tone: chrome, steel, brass, black or gunmetal."""
    options = [(0.8, 0.8, 0.82), (0.6, 0.62, 0.65), (0.72, 0.58, 0.3), (0.12, 0.12, 0.13), (0.35, 0.36, 0.4)]
    c = np.asarray(options[int(rng.integers(len(options)))]) + rng.normal(0, 0.025, 3)
    return vec3(np.clip(c, 0.02, 0.98))


def plastic(rng: np.random.Generator) -> Colour:
    """A plastic tone: white, black, grey or a saturated colour."""
    kind = int(rng.integers(4))
    if kind == 0:
        g = float(rng.uniform(0.82, 0.95))
        return vec3(np.clip(g + rng.normal(0, 0.015, 3), 0.0, 1.0))
    if kind == 1:
        g = float(rng.uniform(0.06, 0.2))
        return vec3(np.clip(g + rng.normal(0, 0.01, 3), 0.0, 1.0))
    if kind == 2:
        g = float(rng.uniform(0.35, 0.65))
        return vec3(np.clip(g + rng.normal(0, 0.02, 3), 0.0, 1.0))
    hue = rng.uniform(0.1, 0.9, size=3)
    hue[int(rng.integers(3))] = rng.uniform(0.05, 0.25)
    return vec3(hue)


def bright(rng: np.random.Generator) -> Colour:
    """A saturated colour (red, blue, yellow, green, orange...): grips and small parts that must stand out."""
    hue = rng.uniform(0.0, 1.0)
    k = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0])
    rgb = np.clip(np.abs((hue + k) % 1.0 * 6.0 - 3.0) - 1.0, 0.0, 1.0)  # HSV hue -> RGB, full saturation
    return vec3(0.12 + 0.8 * rgb * rng.uniform(0.8, 1.0))


def shade(colour: Colour, factor: float) -> Colour:
    """``colour`` darkened (``factor < 1``) or lightened."""
    return vec3(np.clip(np.asarray(colour) * factor, 0.0, 1.0))


def with_verb(part: Part, verb: str, noun: str | None = None) -> Part:
    """``part`` with another task verb (and noun)."""
    return replace(part, verb=verb, noun=part.noun if noun is None else noun)


def describe(
    category: str,
    shape_id: int,
    base: Sequence[Primitive],
    parts: Sequence[Part],
    attributes: dict[str, str | int | float],
    min_travel: float = MIN_TRAVEL,
) -> ObjectDescription:
    """An :class:`ObjectDescription` whose prismatic parts open by at least ``min_travel`` once normalized.

    Normalization scales prismatic limits by ``1 / half_diagonal`` of the closed-state bounding box; the
    closed state does not depend on the limits, so raising a short limit here is exact.
    """
    desc = ObjectDescription(category, shape_id, tuple(base), tuple(parts), dict(attributes))
    lo, hi = desc.bounds()
    half_diag = float(np.linalg.norm(hi - lo) / 2.0)
    need = max(min_travel, MIN_JOINT_RANGE) * half_diag
    fixed = []
    for p in desc.parts:
        if p.joint.kind == "prismatic" and p.joint.limit < need:
            p = replace(p, joint=replace(p.joint, limit=float(need * 1.02)))
        fixed.append(p)
    return replace(desc, parts=tuple(fixed))


def extend_part(part: Part, shapes: Sequence[Primitive] = (), rects: Sequence[Rect] = ()) -> Part:
    """``part`` with more primitives and region rectangles (a revolute part's hinge strip cut from them)."""
    from lerobot_scvla.sim.objects.base import cut_hinge_strip

    new_rects = list(rects)
    if part.joint.kind == "revolute":
        new_rects = [
            r for r in (cut_hinge_strip(x, part.joint, part.min_lever) for x in rects) if r is not None
        ]
    return replace(part, shapes=part.shapes + tuple(shapes), region=part.region + tuple(new_rects))
