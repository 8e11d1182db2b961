"""Stapler: a base and a top arm hinged at the back (revolute, horizontal axis), opened from its front."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import ObjectDescription, ObjectGenerator, Primitive
from lerobot_scvla.sim.objects.common import describe, metal, plastic, shade
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid


class StaplerGenerator(ObjectGenerator):
    """Staplers: length, width, arm height and overhang, finish of the arm and the base."""

    category = "Stapler"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        length = float(rng.uniform(0.12, 0.2))
        width = float(rng.uniform(0.035, 0.055))
        tb = float(rng.uniform(0.008, 0.015))
        ha = float(rng.uniform(0.022, 0.045))
        gap = float(rng.uniform(0.006, 0.015))
        arm_colour = plastic(rng) if rng.random() < 0.7 else metal(rng)
        base_colour = (0.1, 0.1, 0.1) if rng.random() < 0.5 else arm_colour
        x0, x1 = -length / 2, length / 2
        base: list[Primitive] = [box_from_bounds((x0, -width / 2, 0.0), (x1, width / 2, tb), base_colour)]
        anvil = metal(rng)
        base.append(box_from_bounds((x1 - 0.035, -0.008, tb), (x1 - 0.01, 0.008, tb + 0.0015), anvil))
        post = float(rng.uniform(0.02, 0.035))
        base.append(
            box_from_bounds(
                (x0, -0.4 * width, tb), (x0 + post, 0.4 * width, tb + gap), shade(base_colour, 0.8)
            )
        )
        overhang = rng.random() < 0.5
        xa1 = x1 + (float(rng.uniform(0.0, 0.015)) if overhang else -float(rng.uniform(0.0, 0.01)))
        aw = width * float(rng.uniform(0.75, 0.95))
        top = tb + gap + ha
        # The arm is a channel (a top plate and two walls, open below), as a real stapler's is.
        tp = float(rng.uniform(0.004, 0.006))
        tw = 0.0025
        zb = tb + gap
        arm = box_from_bounds((x0, -aw / 2, top - tp), (xa1, aw / 2, top), arm_colour)
        walls = [
            box_from_bounds((x0, -aw / 2, zb), (xa1, -aw / 2 + tw, top - tp), arm_colour),
            box_from_bounds((x0, aw / 2 - tw, zb), (xa1, aw / 2, top - tp), arm_colour),
            box_from_bounds(
                (x0 + 0.01, -0.006, zb), (xa1 - 0.004, 0.006, zb + 0.006), metal(rng)
            ),  # the magazine
        ]
        nose = box_from_bounds((xa1 - 0.004, -aw / 2 + tw, zb), (xa1, aw / 2 - tw, top - tp), metal(rng))
        limit = float(rng.uniform(0.8, 1.6))
        lever = float(rng.uniform(0.15, 0.3)) * (xa1 - x0)
        part = make_top_lid("arm_0", arm, [*walls, nose], [], x0, top, limit, lever, noun="stapler")
        feet = rng.random() < 0.5
        if feet:
            base.append(
                box_from_bounds(
                    (x0 + 0.01, -width / 2 + 0.003, -0.003),
                    (x0 + 0.03, width / 2 - 0.003, 0.0),
                    (0.1, 0.1, 0.1),
                )
            )
            base.append(
                box_from_bounds(
                    (x1 - 0.03, -width / 2 + 0.003, -0.003),
                    (x1 - 0.01, width / 2 - 0.003, 0.0),
                    (0.1, 0.1, 0.1),
                )
            )
        return describe(self.category, shape_id, base, [part], {"overhang": int(overhang), "feet": int(feet)})
