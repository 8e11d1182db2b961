"""Safe: a thick-walled box with one door on a vertical hinge, a dial or keypad lock and a handle."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    Rect,
    box_face_rect,
)
from lerobot_scvla.sim.objects.common import describe, extend_part, knob_top_rect, metal, plastic, shade
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, carcass, legs, make_door


class SafeGenerator(ObjectGenerator):
    """Safes: sizes, walls and door thickness, hinge side, handle (bar / block / knob), dial or keypad."""

    category = "Safe"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        width = float(rng.uniform(0.3, 0.7))
        depth = float(rng.uniform(0.3, 0.6))
        height = float(rng.uniform(0.25, 0.9))
        t = float(rng.uniform(0.03, 0.07))
        body = metal(rng) if rng.random() < 0.5 else plastic(rng)
        feet = rng.random() < 0.4
        foot_h = float(rng.uniform(0.02, 0.05)) if feet else 0.0
        panels, cells = carcass(width, depth, height, t, body, [1.0], [[1.0]], z0=foot_h)
        base: list[Primitive] = list(panels)
        if feet:
            base += legs(
                depth / 2, width / 2, foot_h, foot_h, float(rng.uniform(0.03, 0.05)), (0.1, 0.1, 0.1), 0.01
            )
        front_x = depth / 2.0
        ft = float(rng.uniform(0.03, 0.06))
        gap = float(rng.uniform(0.003, 0.006))
        hinge = "left" if rng.random() < 0.5 else "right"
        style = HandleStyle.sample(rng, metal(rng), kinds=("bar", "block", "knob"))
        style = replace(style, thickness=style.thickness * 1.3)
        door_colour = body if rng.random() < 0.7 else shade(body, 0.8)
        limit = float(rng.uniform(1.4, 2.0))
        door = make_door(
            "door_0",
            cells[0][0].outer,
            front_x,
            ft,
            gap,
            door_colour,
            hinge,
            style,
            limit,
            float(rng.uniform(0.15, 0.3)),
            0.05,
        )
        # The lock sits between the hinge and the handle, on the door: its front is part of the region.
        y0, y1, z0, z1 = cells[0][0].outer
        lock = "dial" if rng.random() < 0.55 else "keypad"
        fx = front_x + ft
        ly = y0 + (0.62 if hinge == "left" else 0.38) * (y1 - y0)
        lz = z0 + float(rng.uniform(0.55, 0.75)) * (z1 - z0)
        extra: list[Primitive] = []
        rects: list[Rect] = []
        if lock == "dial":
            r = float(rng.uniform(0.025, 0.045))
            hl = float(rng.uniform(0.006, 0.012))
            dial = Cylinder((fx + hl, ly, lz), r, hl, 0, shade(metal(rng), 0.9))
            extra.append(dial)
            rects.append(knob_top_rect(dial, 1.0, (0.0, 0.0, 1.0)))
        else:
            hw = float(rng.uniform(0.03, 0.05))
            pad = box_from_bounds(
                (fx, ly - hw, lz - 1.2 * hw), (fx + 0.008, ly + hw, lz + 1.2 * hw), (0.1, 0.1, 0.12)
            )
            extra.append(pad)
            rects.append(box_face_rect(pad, (1.0, 0.0, 0.0)))
        door = extend_part(door, extra, rects)
        return describe(
            self.category,
            shape_id,
            base,
            [door],
            {"hinge": hinge, "handle": style.kind, "lock": lock, "feet": int(feet)},
        )
