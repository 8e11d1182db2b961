"""Lighter: a flip-top (windproof) lighter whose lid is hinged on its side (revolute, horizontal axis)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    revolute_part,
)
from lerobot_scvla.sim.objects.common import describe, metal, plastic, shade
from lerobot_scvla.sim.objects.parts import box_from_bounds

_UP = (0.0, 0.0, 1.0)


class LighterGenerator(ObjectGenerator):
    """Flip-top lighters: case and lid proportions, finish, band, hinge on the left or the right side."""

    category = "Lighter"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        w = float(rng.uniform(0.034, 0.042))  # along y
        d = float(rng.uniform(0.011, 0.017))  # along x
        hc = float(rng.uniform(0.032, 0.045))  # case height
        hl = float(rng.uniform(0.011, 0.016))  # lid height
        finish = metal(rng) if rng.random() < 0.7 else plastic(rng)
        lid_colour = finish if rng.random() < 0.8 else shade(finish, 0.85)
        hinge = ("left", "right")[int(rng.integers(2))]
        x0, x1, y0, y1 = -d / 2, d / 2, -w / 2, w / 2
        base: list[Primitive] = [box_from_bounds((x0, y0, 0.0), (x1, y1, hc), finish)]
        band = rng.random() < 0.4
        if band:  # a decorative band around the case
            zb = float(rng.uniform(0.3, 0.6)) * hc
            base.append(
                box_from_bounds(
                    (x0 - 0.0006, y0 - 0.0006, zb), (x1 + 0.0006, y1 + 0.0006, zb + 0.004), shade(finish, 0.6)
                )
            )
        top = hc + hl
        lid = box_from_bounds((x0, y0, hc), (x1, y1, top), lid_colour)
        limit = float(rng.uniform(1.8, 2.8))
        side = y0 if hinge == "left" else y1
        origin, free = (0.0, side, top), (0.0, 1.0 if hinge == "left" else -1.0, 0.0)
        sy = -1.0 if hinge == "left" else 1.0
        base.append(
            box_from_bounds(
                (x0 + 0.2 * d, side, hc - 0.004),
                (x1 - 0.2 * d, side + sy * 0.002, hc + 0.002),
                shade(finish, 0.8),
            )
        )
        # The hinge strip is at least the lid's height: a pull on the lid's far side face (whose lever is at
        # most the lid's height) then fails, as the labels say, and only the top face opens the lid.
        lever = max(float(rng.uniform(0.2, 0.35)) * w, 1.1 * hl)
        part = revolute_part(
            "lid_0", "lid", [lid], [box_face_rect(lid, _UP)], _UP, origin, free, limit, lever
        )
        return describe(self.category, shape_id, base, [part], {"hinge": hinge, "band": int(band)})
