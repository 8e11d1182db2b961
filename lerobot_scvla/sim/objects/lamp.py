"""Lamp: a desk or floor lamp whose head tilts about a horizontal axis at the end of its arm (revolute).

A lamp's arm and head turn about their own axes in many directions; the joint a pull along the gripper's
z-axis works is the head's tilt: lifting the front of the head turns it up about its hinge on the arm.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import Cylinder, ObjectDescription, ObjectGenerator, Primitive, Rect
from lerobot_scvla.sim.objects.common import (
    bright,
    cylinder_cap_rects,
    describe,
    metal,
    shade,
    with_verb,
)
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid


class LampGenerator(ObjectGenerator):
    """Lamps: desk or floor height, round or square foot, arm reach, box or drum head, colours."""

    category = "Lamp"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        floor = rng.random() < 0.3
        scale = 1.8 if floor else 1.0
        u = rng.random()  # mostly saturated or black: a thin lamp must stand out from the background
        colour = bright(rng) if u < 0.65 else ((0.08, 0.08, 0.09) if u < 0.85 else metal(rng))
        head_colour = colour if rng.random() < 0.4 else bright(rng)
        fr = float(rng.uniform(0.08, 0.13)) * scale**0.7
        ft = float(rng.uniform(0.015, 0.03))
        foot = ("disc", "square")[int(rng.integers(2))]
        base: list[Primitive] = []
        if foot == "disc":
            base.append(Cylinder((0.0, 0.0, ft / 2), fr, ft / 2, 2, colour))
        else:
            base.append(box_from_bounds((-fr, -fr, 0.0), (fr, fr, ft), colour))
        ph = float(rng.uniform(0.2, 0.4)) * scale
        pw = float(rng.uniform(0.02, 0.035)) * scale**0.7
        px = -0.4 * fr
        base.append(
            box_from_bounds((px - pw / 2, -pw / 2, ft), (px + pw / 2, pw / 2, ft + ph), shade(colour, 0.9))
        )
        reach = float(rng.uniform(0.15, 0.3)) * scale**0.7
        at = float(rng.uniform(0.016, 0.026))
        z_arm = ft + ph
        hx0 = px + reach  # the head's back edge (the hinge)
        base.append(
            box_from_bounds(
                (px - pw / 2, -pw / 2, z_arm), (hx0 - 1.2 * at, pw / 2, z_arm + at), shade(colour, 0.9)
            )
        )
        base.append(
            Cylinder((hx0 - 0.6 * at, 0.0, z_arm + at / 2), 0.6 * at, 0.7 * pw + 0.004, 1, shade(colour, 0.7))
        )
        kind = ("box", "drum")[int(rng.integers(2))]
        top = z_arm + at / 2
        hh = float(rng.uniform(0.012, 0.024)) * scale**0.7
        tops: list[Rect] | None
        if kind == "box":
            hlen = float(rng.uniform(0.12, 0.2)) * scale**0.7
            hw = float(rng.uniform(0.08, 0.14)) * scale**0.7
            head: Primitive = box_from_bounds(
                (hx0, -hw / 2, top - hh), (hx0 + hlen, hw / 2, top), head_colour
            )
            span, tops = hlen, None
        else:
            r = float(rng.uniform(0.06, 0.09)) * scale**0.7
            head = Cylinder((hx0 + r, 0.0, top - hh / 2), r, hh / 2, 2, head_colour)
            span, tops = 2 * r, cylinder_cap_rects(head, 1.0, (0.0, 1.0, 0.0))
        bulb = box_from_bounds(
            (hx0 + 0.2 * span, -0.02, top - hh - 0.004), (hx0 + 0.8 * span, 0.02, top - hh), (1.0, 0.95, 0.75)
        )
        limit = float(rng.uniform(0.6, 1.2))
        lever = max(float(rng.uniform(0.25, 0.35)) * span, 1.2 * hh)
        part = make_top_lid(
            "head_0", head, [bulb], [], hx0, top, limit, lever, noun="lamp head", top_rects=tops
        )
        return describe(
            self.category,
            shape_id,
            base,
            [with_verb(part, "rotate")],
            {"floor": int(floor), "foot": foot, "head": kind},
        )
