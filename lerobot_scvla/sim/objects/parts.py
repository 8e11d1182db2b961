"""Building blocks shared by the furniture-like generators: carcasses, drawers, doors, lids and handles.

Conventions (object frame, closed state): the object's front faces ``+x``, ``z`` is up. Fronts of drawers and
doors overlay the carcass: their back face lies on the carcass front plane ``x = front_x``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Box,
    Colour,
    Cylinder,
    Part,
    Primitive,
    Rect,
    box_face_rect,
    prismatic_part,
    revolute_part,
)

HandleKind = Literal["bar", "block", "knob", "none"]
HANDLE_KINDS: tuple[HandleKind, ...] = ("bar", "block", "knob", "none")
Hinge = Literal["left", "right", "bottom", "top"]

_FRONT = (1.0, 0.0, 0.0)
_UP = (0.0, 0.0, 1.0)


def box_from_bounds(lo: tuple[float, float, float], hi: tuple[float, float, float], colour: Colour) -> Box:
    """An axis-aligned box spanning ``lo .. hi``."""
    lo_a, hi_a = np.asarray(lo, float), np.asarray(hi, float)
    c, h = (lo_a + hi_a) / 2.0, np.abs(hi_a - lo_a) / 2.0
    return Box((float(c[0]), float(c[1]), float(c[2])), (float(h[0]), float(h[1]), float(h[2])), colour)


@dataclass(frozen=True)
class HandleStyle:
    """How handles look on one object.

    Attributes:
        kind: ``bar`` (a bar on two posts), ``block`` (a solid pull), ``knob`` (a short cylinder) or ``none``.
        thickness: bar / block cross-section, or knob radius.
        standoff: how far the handle stands off the face.
        length_frac: bar / block length as a fraction of the face's extent along it.
        colour: the handle's colour.
    """

    kind: HandleKind
    thickness: float
    standoff: float
    length_frac: float
    colour: Colour

    @staticmethod
    def sample(
        rng: np.random.Generator, colour: Colour, kinds: tuple[HandleKind, ...] = HANDLE_KINDS
    ) -> HandleStyle:
        """A random handle style of one of ``kinds``."""
        return HandleStyle(
            kind=kinds[int(rng.integers(len(kinds)))],
            thickness=float(rng.uniform(0.012, 0.024)),
            standoff=float(rng.uniform(0.015, 0.035)),
            length_frac=float(rng.uniform(0.2, 0.55)),
            colour=colour,
        )


def make_handle(
    style: HandleStyle,
    face_x: float,
    center_y: float,
    center_z: float,
    along: Literal["y", "z"],
    face_extent: float,
    normal_axis: int = 0,
) -> tuple[list[Primitive], list[Rect]]:
    """A handle on a face whose outward normal is ``+x`` (``normal_axis=0``) or ``+z`` (``normal_axis=2``).

    Args:
        style: the handle style.
        face_x: the face's coordinate along the normal axis.
        center_y: the handle centre's first in-plane coordinate (``y``).
        center_z: the second in-plane coordinate (``z`` for a front face, ``x`` for a top face).
        along: the in-plane direction of a bar's length (``y`` or the second coordinate, named ``z``).
        face_extent: the face's extent along ``along`` (sets the bar length).
        normal_axis: 0 for a front face, 2 for a top face.

    Returns:
        ``(shapes, pull_rects)``: the handle's primitives and its pullable front faces.
    """
    if style.kind == "none":
        return [], []
    t, so = style.thickness, style.standoff

    def pt(n: float, a: float, b: float) -> tuple[float, float, float]:
        # (normal coordinate, y, second coordinate) -> xyz
        return (n, a, b) if normal_axis == 0 else (b, a, n)

    def half(n: float, a: float, b: float) -> tuple[float, float, float]:
        return (n, a, b) if normal_axis == 0 else (b, a, n)

    normal = _FRONT if normal_axis == 0 else _UP
    if style.kind == "knob":
        hl = so / 2.0
        knob = Cylinder(pt(face_x + hl, center_y, center_z), t, hl, normal_axis, style.colour)
        side = t / np.sqrt(2.0)
        rect = Rect(pt(face_x + so, center_y, center_z), normal, (0.0, 1.0, 0.0), side, side)
        return [knob], [rect]
    length = max(style.length_frac * face_extent, 3.0 * t)
    la, lb = (length / 2.0, t / 2.0) if along == "y" else (t / 2.0, length / 2.0)
    if style.kind == "block":
        blk = Box(pt(face_x + so / 2.0, center_y, center_z), half(so / 2.0, la, lb), style.colour)
        return [blk], [box_face_rect(blk, normal)]
    bar = Box(pt(face_x + so + t / 2.0, center_y, center_z), half(t / 2.0, la, lb), style.colour)
    shapes: list[Primitive] = [bar]
    for sgn in (-1.0, 1.0):
        if along == "y":
            py, pz = center_y + sgn * (length / 2.0 - t / 2.0), center_z
        else:
            py, pz = center_y, center_z + sgn * (length / 2.0 - t / 2.0)
        shapes.append(Box(pt(face_x + so / 2.0, py, pz), half(so / 2.0, t / 2.0, t / 2.0), style.colour))
    return shapes, [box_face_rect(bar, normal)]


@dataclass(frozen=True)
class Cell:
    """One opening of a carcass.

    Attributes:
        outer: ``(y0, y1, z0, z1)``: the extent a front covers (to divider centre lines / carcass edges).
        inner: ``(y0, y1, z0, z1)``: the clear opening between panels (where a drawer tray goes).
    """

    outer: tuple[float, float, float, float]
    inner: tuple[float, float, float, float]


def carcass(
    width: float,
    depth: float,
    height: float,
    thickness: float,
    colour: Colour,
    columns: list[float],
    rows: list[list[float]],
    z0: float = 0.0,
) -> tuple[list[Box], list[list[Cell]]]:
    """A box-shaped carcass open at the front (``x = depth / 2``), divided into columns and rows.

    Args:
        width: outer extent along y.
        depth: outer extent along x.
        height: outer extent along z.
        thickness: panel thickness.
        colour: panel colour.
        columns: relative column widths (left to right, along +y).
        rows: per column, relative row heights (bottom to top).
        z0: the carcass bottom.

    Returns:
        ``(panels, cells)``: the static panels, and per column its cells bottom to top.
    """
    t = thickness
    x0, x1 = -depth / 2.0, depth / 2.0
    y0, y1 = -width / 2.0, width / 2.0
    z1 = z0 + height
    panels = [
        box_from_bounds((x0, y0, z0), (x0 + t, y1, z1), colour),  # back
        box_from_bounds((x0, y0, z0), (x1, y0 + t, z1), colour),  # sides
        box_from_bounds((x0, y1 - t, z0), (x1, y1, z1), colour),
        box_from_bounds((x0, y0 + t, z0), (x1, y1 - t, z0 + t), colour),  # bottom, top
        box_from_bounds((x0, y0 + t, z1 - t), (x1, y1 - t, z1), colour),
    ]
    # Column boundaries: centre lines of dividers, inner faces at +-t/2.
    inner_w = width - 2 * t
    cw = np.asarray(columns, float) / np.sum(columns) * inner_w
    ybounds = [y0 + t + float(np.sum(cw[:k])) for k in range(len(cw) + 1)]
    cells: list[list[Cell]] = []
    inner_h = height - 2 * t
    for ci in range(len(cw)):
        ya, yb = ybounds[ci], ybounds[ci + 1]
        first, last = ci == 0, ci == len(cw) - 1
        if not last:
            panels.append(box_from_bounds((x0 + t, yb - t / 2.0, z0 + t), (x1, yb + t / 2.0, z1 - t), colour))
        rh = np.asarray(rows[ci], float) / np.sum(rows[ci]) * inner_h
        zb = [z0 + t + float(np.sum(rh[:k])) for k in range(len(rh) + 1)]
        col: list[Cell] = []
        for ri in range(len(rh)):
            za, zc = zb[ri], zb[ri + 1]
            bottom, top = ri == 0, ri == len(rh) - 1
            if not top:
                yin0 = ya + (0.0 if first else t / 2.0)
                yin1 = yb - (0.0 if last else t / 2.0)
                panels.append(box_from_bounds((x0 + t, yin0, zc - t / 2.0), (x1, yin1, zc + t / 2.0), colour))
            outer = (
                ya - (t if first else 0.0),
                yb + (t if last else 0.0),
                za - (t if bottom else 0.0),
                zc + (t if top else 0.0),
            )
            inner = (
                ya + (0.0 if first else t / 2.0),
                yb - (0.0 if last else t / 2.0),
                za + (0.0 if bottom else t / 2.0),
                zc - (0.0 if top else t / 2.0),
            )
            col.append(Cell(outer, inner))
        cells.append(col)
    return panels, cells


def make_drawer(
    name: str,
    cell: Cell,
    front_x: float,
    inner_depth: float,
    front_thickness: float,
    gap: float,
    colour: Colour,
    handle: HandleStyle,
    travel_frac: float,
    tray_colour: Colour | None = None,
) -> Part:
    """A drawer: an overlay front over ``cell`` and a tray inside it, sliding out along +x."""
    y0, y1, z0, z1 = cell.outer
    front = box_from_bounds(
        (front_x, y0 + gap, z0 + gap), (front_x + front_thickness, y1 - gap, z1 - gap), colour
    )
    shapes: list[Primitive] = [front]
    iy0, iy1, iz0, iz1 = cell.inner
    c = max(gap, 0.004)  # clearance inside the opening
    ts = min(0.012, (iy1 - iy0) / 10.0)
    tray_h = (iz1 - iz0) - 2 * c
    xb = front_x - inner_depth
    tc = tray_colour or colour
    if tray_h > 3 * ts:
        ya, yb, za = iy0 + c, iy1 - c, iz0 + c
        shapes += [
            box_from_bounds((xb, ya, za), (front_x, yb, za + ts), tc),  # bottom
            box_from_bounds((xb, ya, za), (front_x, ya + ts, za + 0.7 * tray_h), tc),  # sides
            box_from_bounds((xb, yb - ts, za), (front_x, yb, za + 0.7 * tray_h), tc),
            box_from_bounds((xb, ya, za), (xb + ts, yb, za + 0.7 * tray_h), tc),  # back
        ]
    fx = front_x + front_thickness
    hs, hr = make_handle(handle, fx, (y0 + y1) / 2.0, (z0 + z1) / 2.0, "y", y1 - y0 - 2 * gap)
    return prismatic_part(
        name, "drawer", shapes + hs, [box_face_rect(front, _FRONT), *hr], _FRONT, travel_frac * inner_depth
    )


def make_door(
    name: str,
    bounds: tuple[float, float, float, float],
    front_x: float,
    front_thickness: float,
    gap: float,
    colour: Colour,
    hinge: Hinge,
    handle: HandleStyle,
    limit: float,
    min_lever_frac: float,
    handle_margin: float = 0.06,
    handle_height: float | None = None,
    noun: str = "door",
) -> Part:
    """A door covering ``bounds = (y0, y1, z0, z1)`` of the front, hinged on one edge, opening outwards.

    The hinge line runs along the door's *front* edge, so the opening door never sweeps into its neighbours.

    Args:
        name: the part name.
        bounds: the front extent it covers (before the gap).
        front_x: the carcass front plane (the door's back face).
        front_thickness: the door's thickness.
        gap: the clearance left at every edge.
        colour: the door's colour.
        hinge: which edge carries the hinge (``left`` = low y, ``bottom`` = low z).
        handle: the handle style (placed near the free edge).
        limit: the opening range in radians.
        min_lever_frac: the hinge strip left out of the region, as a fraction of the door's width.
        handle_margin: the handle's distance from the free edge.
        handle_height: for side hinges, the handle's z (default: the door's middle).
        noun: the task noun.
    """
    y0, y1, z0, z1 = bounds[0] + gap, bounds[1] - gap, bounds[2] + gap, bounds[3] - gap
    panel = box_from_bounds((front_x, y0, z0), (front_x + front_thickness, y1, z1), colour)
    fx = front_x + front_thickness
    if hinge in ("left", "right"):
        width = y1 - y0
        m = min(handle_margin, 0.2 * width)
        hy = y1 - m if hinge == "left" else y0 + m
        hz = (z0 + z1) / 2.0 if handle_height is None else handle_height
        hs, hr = make_handle(handle, fx, hy, hz, "z", z1 - z0)
        origin = (fx, y0 if hinge == "left" else y1, (z0 + z1) / 2.0)
        free = (0.0, 1.0, 0.0) if hinge == "left" else (0.0, -1.0, 0.0)
    else:
        width = z1 - z0
        m = min(handle_margin, 0.2 * width)
        hz = z1 - m if hinge == "bottom" else z0 + m
        hs, hr = make_handle(handle, fx, (y0 + y1) / 2.0, hz, "y", y1 - y0)
        origin = (fx, (y0 + y1) / 2.0, z0 if hinge == "bottom" else z1)
        free = (0.0, 0.0, 1.0) if hinge == "bottom" else (0.0, 0.0, -1.0)
    return revolute_part(
        name,
        noun,
        [panel, *hs],
        [box_face_rect(panel, _FRONT), *hr],
        _FRONT,
        origin,
        free,
        limit,
        min_lever_frac * width,
    )


def make_top_lid(
    name: str,
    lid: Primitive,
    extra_shapes: list[Primitive],
    extra_rects: list[Rect],
    hinge_x: float,
    hinge_z: float,
    limit: float,
    min_lever: float,
    noun: str = "lid",
    top_rects: list[Rect] | None = None,
) -> Part:
    """A lid on top, hinged along y at its back edge ``x = hinge_x, z = hinge_z``, opening upwards.

    ``lid`` is the slab: a box (its top face is the region), or a z-axis cylinder whose top face region is
    given as ``top_rects`` (rectangles inscribed in the disk; they may overlap).
    """
    if top_rects is None:
        if not isinstance(lid, Box):
            raise ValueError("A cylindrical lid needs its top_rects.")
        top_rects = [box_face_rect(lid, _UP)]
    return revolute_part(
        name,
        noun,
        [lid, *extra_shapes],
        [*top_rects, *extra_rects],
        _UP,
        (hinge_x, 0.0, hinge_z),
        (1.0, 0.0, 0.0),
        limit,
        min_lever,
    )


def legs(
    x_half: float, y_half: float, z_top: float, height: float, size: float, colour: Colour, inset: float
) -> list[Box]:
    """Four square legs under a body whose footprint is ``|x| <= x_half, |y| <= y_half``."""
    out = []
    for sx in (-1.0, 1.0):
        for sy in (-1.0, 1.0):
            cx, cy = sx * (x_half - inset - size / 2.0), sy * (y_half - inset - size / 2.0)
            out.append(
                box_from_bounds(
                    (cx - size / 2, cy - size / 2, z_top - height),
                    (cx + size / 2, cy + size / 2, z_top),
                    colour,
                )
            )
    return out
