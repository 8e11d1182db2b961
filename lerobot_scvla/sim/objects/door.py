"""Door: a door leaf (or a pair) in a frame, on vertical hinges, opening towards the viewer."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Part,
    Primitive,
    Rect,
    box_face_rect,
    handle_colour,
    wood_or_paint,
)
from lerobot_scvla.sim.objects.common import describe, extend_part, shade
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, make_door


class DoorGenerator(ObjectGenerator):
    """Doors: single or double leaves, hinge side, raised panels or glazing, handle (bar / block / knob)."""

    category = "Door"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        double = rng.random() < 0.25
        width = float(rng.uniform(1.2, 1.7)) if double else float(rng.uniform(0.7, 1.05))
        height = float(rng.uniform(1.9, 2.3))
        fw = float(rng.uniform(0.05, 0.1))  # frame member width
        fd = float(rng.uniform(0.08, 0.16))  # frame depth (x)
        frame_colour = wood_or_paint(rng)
        leaf_colour = frame_colour if rng.random() < 0.4 else wood_or_paint(rng)
        x0, x1 = -fd / 2.0, fd / 2.0
        yo, zo = width / 2.0 + fw, height + fw
        base: list[Primitive] = [
            box_from_bounds((x0, -yo, 0.0), (x1, -width / 2, zo), frame_colour),  # jambs
            box_from_bounds((x0, width / 2, 0.0), (x1, yo, zo), frame_colour),
            box_from_bounds((x0, -width / 2, height), (x1, width / 2, zo), frame_colour),  # head
            box_from_bounds((x0, -width / 2, 0.0), (x1, width / 2, 0.015), shade(frame_colour, 0.8)),  # sill
        ]
        ft = float(rng.uniform(0.035, 0.055))
        front_x = x1 - ft  # the leaf sits in the frame, flush with its front
        gap = float(rng.uniform(0.003, 0.008))
        style = HandleStyle.sample(rng, handle_colour(rng), kinds=("bar", "block", "knob"))
        handle_z = 0.015 + float(rng.uniform(0.45, 0.52)) * height
        limit = float(rng.uniform(1.3, 1.9))
        lever = float(rng.uniform(0.15, 0.3))
        decor = ("plain", "panels", "glass")[int(rng.integers(3))]
        if double:
            leaves = [((-width / 2, 0.0, 0.015, height), "left"), ((0.0, width / 2, 0.015, height), "right")]
            hinge = "double"
        else:
            hinge = "left" if rng.random() < 0.5 else "right"
            leaves = [((-width / 2, width / 2, 0.015, height), hinge)]
        parts: list[Part] = []
        for bounds, side in leaves:
            door = make_door(
                f"door_{len(parts)}",
                bounds,
                front_x,
                ft,
                gap,
                leaf_colour,
                side,
                style,
                limit,
                lever,
                0.07,
                handle_height=handle_z,
            )
            parts.append(extend_part(door, *_decor(decor, bounds, front_x + ft, handle_z, leaf_colour, rng)))
        return describe(
            self.category,
            shape_id,
            base,
            parts,
            {"hinge": hinge, "handle": style.kind, "decor": decor},
        )


def _decor(
    decor: str,
    bounds: tuple[float, float, float, float],
    fx: float,
    handle_z: float,
    colour: tuple[float, float, float],
    rng: np.random.Generator,
) -> tuple[list[Primitive], list[Rect]]:
    """Raised panels (their fronts pull too) or a glass pane flush with the leaf."""
    y0, y1, z0, z1 = bounds
    w, h = y1 - y0, z1 - z0
    m = 0.18 * w
    if decor == "plain":
        return [], []
    if decor == "glass":
        pane = box_from_bounds(
            (fx - 0.004, y0 + m, handle_z + 0.12), (fx + 0.001, y1 - m, z1 - 0.12 * h), (0.55, 0.7, 0.8)
        )
        return [pane], [box_face_rect(pane, (1.0, 0.0, 0.0))]
    rows = int(rng.integers(2, 4))
    shapes: list[Primitive] = []
    span = (z1 - z0 - 2 * m) / rows
    for k in range(rows):
        za = z0 + m + k * span + 0.03
        zb = za + span - 0.06
        if za < handle_z < zb:  # keep the handle's band clear
            zb = min(zb, handle_z - 0.08)
            if zb - za < 0.1:
                continue
        shapes.append(box_from_bounds((fx, y0 + m, za), (fx + 0.008, y1 - m, zb), shade(colour, 0.92)))
    return shapes, [box_face_rect(s, (1.0, 0.0, 0.0)) for s in shapes]
