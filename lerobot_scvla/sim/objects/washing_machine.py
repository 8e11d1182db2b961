"""WashingMachine: a front loader's door and detergent drawer, or a top loader's lid.

The porthole door turns about a vertical hinge, the drawer slides out (prismatic), the top loader's lid turns
about a horizontal hinge at the back.
"""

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
    revolute_part,
)
from lerobot_scvla.sim.objects.common import cylinder_cap_rects, describe, metal, plastic, shade
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid

_FRONT = (1.0, 0.0, 0.0)


class WashingMachineGenerator(ObjectGenerator):
    """Washing machines: front loaders (door hinged left or right, drawer) and top loaders (lid), colours."""

    category = "WashingMachine"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        w = float(rng.uniform(0.55, 0.65))
        d = float(rng.uniform(0.5, 0.65))
        h = float(rng.uniform(0.8, 0.9))
        g = float(rng.uniform(0.8, 0.97))
        body = (g, g, g) if rng.random() < 0.75 else plastic(rng)
        trim = shade(body, 0.8) if rng.random() < 0.5 else metal(rng)
        x0, x1, y0, y1 = -d / 2, d / 2, -w / 2, w / 2
        base: list[Primitive] = [
            box_from_bounds((x0 + 0.03, y0 + 0.03, 0.0), (x1 - 0.03, y1 - 0.03, 0.02), (0.1, 0.1, 0.1))
        ]
        front = rng.random() < 0.7
        parts: list[Part] = []
        if front:
            pz = h - float(rng.uniform(0.1, 0.14))
            dw = float(rng.uniform(0.25, 0.32)) * w
            # The body, with a pocket for the detergent drawer at the top left.
            ya, yb, za, zb, xp = y0 + 0.03, y0 + 0.03 + dw, pz + 0.015, h - 0.02, x1 - 0.2
            base += [
                box_from_bounds((x0, y0, 0.02), (x1, y1, za), body),
                box_from_bounds((x0, y0, zb), (x1, y1, h), body),
                box_from_bounds((x0, y0, za), (x1, ya, zb), body),
                box_from_bounds((x0, yb, za), (x1, y1, zb), body),
                box_from_bounds((x0, ya, za), (xp, yb, zb), body),
            ]
            base.append(box_from_bounds((x1, yb + 0.02, pz + 0.02), (x1 + 0.005, y1 - 0.03, h - 0.02), trim))
            base.append(Cylinder((x1 + 0.01, y1 - 0.1, (pz + h) / 2), 0.025, 0.01, 0, shade(trim, 0.7)))
            # Detergent drawer, top left.
            df = box_from_bounds((x1, y0 + 0.03, pz + 0.015), (x1 + 0.02, y0 + 0.03 + dw, h - 0.02), body)
            tray = box_from_bounds(
                (xp + 0.005, ya + 0.004, za + 0.004), (x1, yb - 0.004, zb - 0.006), shade(body, 0.9)
            )
            parts.append(
                prismatic_part("drawer_0", "drawer", [df, tray], [box_face_rect(df, _FRONT)], _FRONT, 0.15)
            )
            # The porthole door.
            rd = float(rng.uniform(0.17, 0.23))
            td = float(rng.uniform(0.03, 0.06))
            zc = min(pz - rd - 0.04, float(rng.uniform(0.45, 0.5)) * h)
            yc = float(rng.uniform(-0.02, 0.02))
            hinge = "left" if rng.random() < 0.6 else "right"
            door = Cylinder((x1 + td / 2, yc, zc), rd, td / 2, 0, trim)
            glass = Cylinder((x1 + td + 0.001, yc, zc), 0.7 * rd, 0.001, 0, (0.25, 0.3, 0.35))
            hs = -1.0 if hinge == "left" else 1.0  # the hinge's side (y sign)
            grip = box_from_bounds(
                (x1 + td, yc - hs * 0.8 * rd - 0.02, zc - 0.05),
                (x1 + td + 0.02, yc - hs * 0.8 * rd + 0.02, zc + 0.05),
                shade(trim, 0.6),
            )
            faces = cylinder_cap_rects(door, 1.0, (0.0, 0.0, 1.0)) + cylinder_cap_rects(
                glass, 1.0, (0.0, 0.0, 1.0)
            )
            faces.append(box_face_rect(grip, _FRONT))
            parts.append(
                revolute_part(
                    "door_1",
                    "door",
                    [door, glass, grip],
                    faces,
                    _FRONT,
                    (x1 + td, yc + hs * rd, zc),
                    (0.0, -hs, 0.0),
                    float(rng.uniform(1.4, 2.0)),
                    float(rng.uniform(0.2, 0.3)) * 2 * rd,
                )
            )
            attrs = {"kind": "front", "hinge": hinge}
        else:
            base.append(box_from_bounds((x0, y0, 0.02), (x1, y1, h), body))
            pd = float(rng.uniform(0.1, 0.14))
            base.append(box_from_bounds((x0, y0, h), (x0 + pd, y1, h + float(rng.uniform(0.08, 0.14))), trim))
            tl = float(rng.uniform(0.02, 0.035))
            lid = box_from_bounds((x0 + pd + 0.005, y0 + 0.02, h), (x1 - 0.02, y1 - 0.02, h + tl), body)
            glass = rng.random() < 0.5
            extra, rects = [], []
            if glass:
                pane = box_from_bounds(
                    (x0 + pd + 0.1, y0 + 0.1, h + tl), (x1 - 0.1, y1 - 0.1, h + tl + 0.002), (0.25, 0.3, 0.35)
                )
                extra, rects = [pane], [box_face_rect(pane, (0.0, 0.0, 1.0))]
            limit = float(rng.uniform(1.3, 1.8))
            lever = float(rng.uniform(0.15, 0.3)) * (x1 - x0 - pd)
            parts.append(make_top_lid("lid_0", lid, extra, rects, x0 + pd + 0.005, h + tl, limit, lever))
            attrs = {"kind": "top", "hinge": "back" if not glass else "back_glass"}
        return describe(self.category, shape_id, base, parts, attrs)
