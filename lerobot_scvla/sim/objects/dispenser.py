"""Dispenser: a wall dispenser's front cover (revolute, horizontal hinge) or a countertop one's refill lid.

A pump dispenser's pump is pushed down, which a suction pull cannot do; both kinds modelled here refill
through a hinged cover that a pull opens: the wall box's front cover (hinged at its top or bottom edge) and
the countertop unit's top lid (hinged at its back edge).
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
)
from lerobot_scvla.sim.objects.common import cylinder_cap_rects, describe, extend_part, metal, plastic, shade
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, make_door, make_top_lid

_FRONT = (1.0, 0.0, 0.0)


class DispenserGenerator(ObjectGenerator):
    """Dispensers: wall boxes (cover hinged at the top or bottom, window or not) and countertop units."""

    category = "Dispenser"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        if rng.random() < 0.6:
            return self._wall(shape_id, rng)
        return self._countertop(shape_id, rng)

    def _wall(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        w = float(rng.uniform(0.1, 0.3))
        d = float(rng.uniform(0.08, 0.14))
        h = float(rng.uniform(0.15, 0.35))
        body = plastic(rng)
        cover_colour = body if rng.random() < 0.6 else plastic(rng)
        tp = 0.008
        x0 = -d / 2
        xf = d / 2 - float(rng.uniform(0.015, 0.03))  # the body's front; the cover lies in front of it
        base: list[Primitive] = [
            box_from_bounds((x0, -w / 2 - 0.01, -0.01), (x0 + tp, w / 2 + 0.01, h + 0.01), shade(body, 0.85)),
            box_from_bounds((x0 + tp, -w / 2, 0.0), (xf, w / 2, h), body),
        ]
        hinge = "top" if rng.random() < 0.7 else "bottom"
        pad_z = 0.0
        if hinge == "top":  # a push pad under the cover
            pad_z = float(rng.uniform(0.03, 0.05))
            base.append(
                box_from_bounds((xf - 0.03, -0.3 * w, 0.0), (d / 2, 0.3 * w, pad_z), shade(body, 0.5))
            )
        style = HandleStyle("none", 0.01, 0.01, 0.3, body)
        cover = make_door(
            "cover_0",
            (-w / 2, w / 2, pad_z, h),
            xf,
            d / 2 - xf,
            0.003,
            cover_colour,
            hinge,
            style,
            float(rng.uniform(1.0, 1.6)),
            float(rng.uniform(0.15, 0.3)),
            noun="cover",
        )
        window = rng.random() < 0.5
        if window:
            fx = d / 2
            pane = box_from_bounds(
                (fx, -0.25 * w, pad_z + 0.35 * (h - pad_z)),
                (fx + 0.002, 0.25 * w, pad_z + 0.65 * (h - pad_z)),
                (0.3, 0.45, 0.55),
            )
            cover = extend_part(cover, [pane], [box_face_rect(pane, _FRONT)])
        return describe(
            self.category, shape_id, base, [cover], {"kind": "wall", "hinge": hinge, "window": int(window)}
        )

    def _countertop(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        round_body = rng.random() < 0.5
        r = float(rng.uniform(0.04, 0.07))
        h = float(rng.uniform(0.14, 0.24))
        body = plastic(rng) if rng.random() < 0.6 else metal(rng)
        lid_colour = body if rng.random() < 0.5 else plastic(rng)
        tl = float(rng.uniform(0.01, 0.02))
        base: list[Primitive]
        if round_body:
            base = [Cylinder((0.0, 0.0, h / 2), r, h / 2, 2, body)]
            lid: Primitive = Cylinder((0.0, 0.0, h + tl / 2), r, tl / 2, 2, lid_colour)
            tops = cylinder_cap_rects(lid, 1.0, (0.0, 1.0, 0.0))
        else:
            base = [box_from_bounds((-r, -r, 0.0), (r, r, h), body)]
            lid = box_from_bounds((-r, -r, h), (r, r, h + tl), lid_colour)
            tops = None
        # The nozzle at the front, a sensor window below it.
        nz = h - float(rng.uniform(0.03, 0.06))
        base.append(box_from_bounds((r - 0.005, -0.008, nz - 0.01), (r + 0.03, 0.008, nz), shade(body, 0.6)))
        base.append(
            box_from_bounds(
                (r - 0.001 if not round_body else r - 0.002, -0.015, 0.3 * h),
                (r + 0.002, 0.015, 0.4 * h),
                (0.1, 0.1, 0.12),
            )
        )
        limit = float(rng.uniform(1.4, 2.2))
        lever = float(rng.uniform(0.15, 0.3)) * 2 * r
        part = make_top_lid("lid_0", lid, [], [], -r, h + tl, limit, lever, top_rects=tops)
        return describe(
            self.category, shape_id, base, [part], {"kind": "countertop", "round": int(round_body)}
        )
