"""Mouse: a computer mouse whose top (battery) cover is hinged at its rear edge (revolute, horizontal axis).

A PartNet mouse's own moving parts are its buttons (pressed) and wheel (spun); neither is pulled. Wireless
mice open a hinged top cover to reach the battery: that is the part a suction pull lifts here. Buttons and
wheel are modelled, static.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import Cylinder, ObjectDescription, ObjectGenerator, Primitive
from lerobot_scvla.sim.objects.common import describe, plastic, shade
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid


class MouseGenerator(ObjectGenerator):
    """Mice: length, width, height, cover length, wheel or not, side buttons or not, colours."""

    category = "Mouse"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        length = float(rng.uniform(0.095, 0.125))  # along x, front (buttons) at +x
        width = float(rng.uniform(0.055, 0.072))
        height = float(rng.uniform(0.025, 0.04))
        body = plastic(rng)
        cover_colour = body if rng.random() < 0.6 else plastic(rng)
        x0, x1, y0, y1 = -length / 2, length / 2, -width / 2, width / 2
        tc = float(rng.uniform(0.005, 0.009))
        hb = height - tc
        split = x0 + float(rng.uniform(0.5, 0.62)) * length  # the cover ends where the buttons begin
        base: list[Primitive] = [
            box_from_bounds((x0, y0, 0.0), (x1, y1, hb), body),
            box_from_bounds((x0 + 0.004, y0 + 0.004, -0.002), (x1 - 0.004, y1 - 0.004, 0.0), (0.1, 0.1, 0.1)),
        ]
        bc = shade(body, 0.85)
        gap = 0.0015
        base.append(box_from_bounds((split + gap, y0, hb), (x1, -gap, hb + 0.75 * tc), bc))  # buttons
        base.append(box_from_bounds((split + gap, gap, hb), (x1, y1, hb + 0.75 * tc), bc))
        wheel = rng.random() < 0.75
        if wheel:
            r = float(rng.uniform(0.008, 0.011))
            base.append(
                Cylinder((split + 0.3 * (x1 - split), 0.0, hb + 0.5 * tc), r, 0.003, 1, (0.15, 0.15, 0.15))
            )
        side = rng.random() < 0.4
        if side:
            for k in range(2):
                xa = x0 + (0.45 + 0.13 * k) * length
                base.append(
                    box_from_bounds((xa, y1, 0.4 * hb), (xa + 0.1 * length, y1 + 0.002, 0.7 * hb), bc)
                )
        cover = box_from_bounds((x0, y0, hb), (split, y1, height), cover_colour)
        limit = float(rng.uniform(1.2, 2.0))
        lever = float(rng.uniform(0.15, 0.3)) * (split - x0)
        part = make_top_lid("cover_0", cover, [], [], x0, height, limit, lever, noun="cover")
        return describe(
            self.category, shape_id, base, [part], {"wheel": int(wheel), "side_buttons": int(side)}
        )
