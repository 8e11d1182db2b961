"""Toaster: a pop-up toaster whose crumb tray slides out at the front (prismatic, horizontal axis).

A PartNet toaster's moving parts are its lever (pushed down), knobs (turned) and buttons (pressed); none is
pulled along a face normal. Its crumb tray is a real part that a pull slides out: that is modelled here, the
lever and knob static.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    prismatic_part,
)
from lerobot_scvla.sim.objects.common import describe, metal, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds

_FRONT = (1.0, 0.0, 0.0)


class ToasterGenerator(ObjectGenerator):
    """Toasters: 2 or 4 slots, size, finish, feet, lever side, tray lip height."""

    category = "Toaster"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        slots = 4 if rng.random() < 0.35 else 2
        w = float(rng.uniform(0.22, 0.3)) * (1.5 if slots == 4 else 1.0)
        d = float(rng.uniform(0.14, 0.22))
        h = float(rng.uniform(0.17, 0.23))
        body = metal(rng) if rng.random() < 0.5 else plastic(rng)
        trim = (0.08, 0.08, 0.09) if rng.random() < 0.6 else shade(body, 0.7)
        feet = rng.random() < 0.5
        z0 = 0.012 if feet else 0.0
        x0, x1, y0, y1 = -d / 2, d / 2, -w / 2, w / 2
        base: list[Primitive] = [box_from_bounds((x0, y0, z0), (x1, y1, z0 + h), body)]
        if feet:
            for sx in (-1.0, 1.0):
                for sy in (-1.0, 1.0):
                    cx, cy = sx * (d / 2 - 0.02), sy * (w / 2 - 0.02)
                    base.append(
                        box_from_bounds((cx - 0.01, cy - 0.01, 0.0), (cx + 0.01, cy + 0.01, z0), trim)
                    )
        # Slots on top: dark strips standing a hair proud.
        sw = float(rng.uniform(0.025, 0.035))
        cols = 2 if slots == 4 else 1
        for c in range(cols):
            yc = 0.0 if cols == 1 else (c - 0.5) * w / 2
            for k in (-1.0, 1.0):
                xc = k * 0.22 * d
                base.append(
                    box_from_bounds(
                        (xc - sw / 2, yc - 0.38 * w / cols, z0 + h),
                        (xc + sw / 2, yc + 0.38 * w / cols, z0 + h + 0.002),
                        (0.05, 0.05, 0.05),
                    )
                )
        side = 1.0 if rng.random() < 0.5 else -1.0
        base.append(
            box_from_bounds(
                (-0.015, side * w / 2, z0 + 0.6 * h), (0.015, side * (w / 2 + 0.03), z0 + 0.68 * h), trim
            )
        )
        base.append(Cylinder((x1 + 0.006, side * 0.3 * w, z0 + 0.55 * h), 0.013, 0.006, 0, trim))
        # The crumb tray: a lip at the front bottom, a plate inside the body.
        lip_h = float(rng.uniform(0.014, 0.026))
        lip_w = float(rng.uniform(0.6, 0.85)) * w
        lip = box_from_bounds(
            (x1, -lip_w / 2, z0 + 0.004),
            (x1 + float(rng.uniform(0.006, 0.012)), lip_w / 2, z0 + 0.004 + lip_h),
            trim,
        )
        pw = min(lip_w / 2, w / 2 - 0.035)  # between the feet
        plate = box_from_bounds((x0 + 0.035, -pw, z0 - 0.004), (x1, pw, z0), shade(trim, 1.3))
        part = prismatic_part("tray_0", "tray", [lip, plate], [box_face_rect(lip, _FRONT)], _FRONT, 0.6 * d)
        return describe(
            self.category,
            shape_id,
            base,
            [with_verb(part, "pull")],
            {"slots": slots, "feet": int(feet), "lever": int(side)},
        )
