"""Suitcase: a telescopic handle (prismatic, vertical) and a clamshell lid (revolute), upright or lying."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Part,
    Primitive,
    box_face_rect,
    prismatic_part,
)
from lerobot_scvla.sim.objects.common import describe, metal, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, make_door, make_top_lid

_UP = (0.0, 0.0, 1.0)
LAYOUTS = ("upright_shell", "upright_soft", "lying")


class SuitcaseGenerator(ObjectGenerator):
    """Suitcases: upright hard shells (handle, front shell), upright soft cases (handle), lying ones (lid)."""

    category = "Suitcase"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        layout = LAYOUTS[int(rng.choice(3, p=[0.5, 0.25, 0.25]))]
        colour = plastic(rng)
        trim = shade(colour, 0.6) if rng.random() < 0.5 else (0.1, 0.1, 0.1)
        if layout == "lying":
            return self._lying(shape_id, rng, colour, trim)
        width = float(rng.uniform(0.35, 0.5))
        depth = float(rng.uniform(0.2, 0.3))
        height = float(rng.uniform(0.5, 0.75))
        wr = float(rng.uniform(0.02, 0.035))
        z0 = 2 * wr
        x0, x1, y0, y1 = -depth / 2, depth / 2, -width / 2, width / 2
        zt = z0 + height
        base: list[Primitive] = []
        for sx in (-1.0, 1.0):
            for sy in (-1.0, 1.0):
                base.append(
                    Cylinder(
                        (sx * (depth / 2 - wr), sy * (width / 2 - wr), wr), wr, 0.008, 1, (0.1, 0.1, 0.1)
                    )
                )
        parts: list[Part] = []
        shell = layout == "upright_shell"
        if shell:
            x_mid = x0 + float(rng.uniform(0.45, 0.6)) * depth
            base.append(box_from_bounds((x0, y0, z0), (x_mid, y1, zt), colour))
            hinge = "left" if rng.random() < 0.5 else "right"
            latch = HandleStyle("block", 0.02, 0.012, 0.12, trim)
            lid = make_door(
                "lid_0",
                (y0, y1, z0, zt),
                x_mid,
                x1 - x_mid,
                0.0,
                colour,
                hinge,
                latch,
                float(rng.uniform(1.4, 2.2)),
                float(rng.uniform(0.15, 0.3)),
                0.03,
                noun="lid",
            )
            parts.append(lid)
        else:
            base.append(box_from_bounds((x0, y0, z0), (x1, y1, zt), colour))
            base.append(
                box_from_bounds(
                    (x1, y0 + 0.05, z0 + 0.1 * height),
                    (x1 + 0.02, y1 - 0.05, z0 + 0.6 * height),
                    shade(colour, 0.9),
                )
            )
        # The side carry handle (static).
        base.append(
            box_from_bounds((-0.05, y1, zt - 0.25 * height), (0.05, y1 + 0.03, zt - 0.22 * height), trim)
        )
        # The telescopic handle: rods inside the back, a grip just above the top.
        gx = x0 + float(rng.uniform(0.025, 0.045))
        gt = float(rng.uniform(0.022, 0.035))
        gw = float(rng.uniform(0.28, 0.4)) * width
        gz = zt + float(rng.uniform(0.015, 0.04))
        rod = metal(rng)
        grip = box_from_bounds((gx - gt / 2, -gw / 2 - 0.01, gz), (gx + gt / 2, gw / 2 + 0.01, gz + gt), trim)
        rods = [
            box_from_bounds((gx - 0.006, s * gw / 2 - 0.006, zt), (gx + 0.006, s * gw / 2 + 0.006, gz), rod)
            for s in (-1.0, 1.0)
        ]
        handle = prismatic_part(
            "handle_0", "handle", [grip, *rods], [box_face_rect(grip, _UP)], _UP, 0.4 * height
        )
        parts.insert(0, with_verb(handle, "pull"))
        return describe(self.category, shape_id, base, parts, {"layout": layout})

    def _lying(self, shape_id: int, rng: np.random.Generator, colour, trim) -> ObjectDescription:
        width = float(rng.uniform(0.45, 0.7))
        depth = float(rng.uniform(0.3, 0.45))
        height = float(rng.uniform(0.14, 0.25))
        x0, x1, y0, y1 = -depth / 2, depth / 2, -width / 2, width / 2
        zm = float(rng.uniform(0.45, 0.6)) * height
        base: list[Primitive] = [box_from_bounds((x0, y0, 0.0), (x1, y1, zm), colour)]
        lid = box_from_bounds((x0, y0, zm), (x1, y1, height), colour)
        carry = [
            box_from_bounds(
                (x1, -0.07, zm + 0.2 * (height - zm)), (x1 + 0.03, 0.07, zm + 0.35 * (height - zm)), trim
            )
        ]
        latches = [
            box_from_bounds(
                (x1, s * 0.3 * width - 0.015, zm - 0.01),
                (x1 + 0.008, s * 0.3 * width + 0.015, zm + 0.02),
                metal(rng),
            )
            for s in (-1.0, 1.0)
        ]
        part = make_top_lid(
            "lid_0",
            lid,
            carry + latches,
            [],
            x0,
            height,
            float(rng.uniform(1.3, 2.0)),
            float(rng.uniform(0.15, 0.3)) * depth,
        )
        return describe(
            self.category, shape_id, base, [part], {"layout": "lying", "trim": int(trim[0] > 0.1)}
        )
