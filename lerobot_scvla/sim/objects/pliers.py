"""Pliers: two handles crossing at a pivot; one half turns about the vertical pivot axis (revolute).

The pliers lie flat, handles along ``y`` with the jaws at ``+y``; one half is the static base and the other
(the ``+x`` handle with its jaw) opens by swinging its handle end towards ``+x``: a suction pull on the outer
(``+x``) face of that handle's grip opens the pliers.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    revolute_part,
)
from lerobot_scvla.sim.objects.common import bright, describe, metal, plastic
from lerobot_scvla.sim.objects.parts import box_from_bounds

_FRONT = (1.0, 0.0, 0.0)
JAWS = ("combination", "needle", "slip_joint")


class PliersGenerator(ObjectGenerator):
    """Pliers: jaw type (combination / needle-nose / slip-joint), handle length and section, grip colour."""

    category = "Pliers"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        jaw = JAWS[int(rng.integers(len(JAWS)))]
        hl = float(rng.uniform(0.09, 0.15))  # handle length
        jl = float(rng.uniform(0.05, 0.08)) if jaw == "needle" else float(rng.uniform(0.025, 0.045))
        jw = float(rng.uniform(0.004, 0.007)) if jaw == "needle" else float(rng.uniform(0.008, 0.014))
        wx = float(rng.uniform(0.016, 0.024))
        tz = float(rng.uniform(0.014, 0.022))
        g = float(rng.uniform(0.004, 0.012))
        steel = metal(rng)
        grip_colour = bright(rng) if rng.random() < 0.8 else plastic(rng)
        sleeves = rng.random() < 0.8
        gc = grip_colour if sleeves else steel
        neck = float(rng.uniform(0.015, 0.03))
        yp = 0.0
        y_end = yp - neck - hl
        ya = yp - neck
        xa0, xa1 = -g / 2 - wx, -g / 2
        xb0, xb1 = g / 2, g / 2 + wx
        base: list[Primitive] = [
            box_from_bounds((xa0, y_end, 0.0), (xa1, ya, tz), gc),
            box_from_bounds((xa0 + 0.3 * wx, ya, 0.0), (0.006, yp, tz / 2), steel),
            box_from_bounds((-jw, yp, 0.0), (jw, yp + jl, tz / 2), steel),
        ]
        grip = box_from_bounds((xb0, y_end, 0.0), (xb1, ya, tz), gc)
        shapes: list[Primitive] = [
            grip,
            box_from_bounds((-0.006, ya, tz / 2), (xb1 - 0.3 * wx, yp, tz), steel),
            box_from_bounds((-jw, yp, tz / 2), (jw, yp + jl, tz), steel),
            Cylinder((0.0, yp, tz + 0.0006), 0.006, 0.0006, 2, steel),  # the rivet's head
        ]
        if jaw == "slip_joint":
            shapes.append(
                box_from_bounds((-jw - 0.002, yp + 0.3 * jl, tz / 2), (jw + 0.002, yp + 0.5 * jl, tz), steel)
            )
        limit = float(rng.uniform(0.35, 0.7))
        lever = float(rng.uniform(0.15, 0.3)) * hl
        part = revolute_part(
            "handle_0",
            "pliers",
            shapes,
            [box_face_rect(grip, _FRONT)],
            _FRONT,
            (xb1, yp, tz / 2),
            (0.0, -1.0, 0.0),
            limit,
            lever,
        )
        return describe(self.category, shape_id, base, [part], {"jaw": jaw, "sleeves": int(sleeves)})
