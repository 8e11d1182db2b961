"""Kettle: an electric kettle's flip lid (revolute) or a stovetop kettle's lift-off lid (prismatic)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    prismatic_part,
)
from lerobot_scvla.sim.objects.common import (
    cylinder_cap_rects,
    describe,
    knob_top_rect,
    metal,
    plastic,
    shade,
    with_verb,
)
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid

_UP = (0.0, 0.0, 1.0)


class KettleGenerator(ObjectGenerator):
    """Kettles: electric (flip lid hinged by the handle, power base) or stovetop (lid with a knob, lifted)."""

    category = "Kettle"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        electric = rng.random() < 0.6
        r = float(rng.uniform(0.07, 0.1)) * (1.0 if electric else 1.15)
        h = float(rng.uniform(0.15, 0.25)) * (1.0 if electric else 0.75)
        body = metal(rng) if rng.random() < 0.5 else plastic(rng)
        trim = (0.08, 0.08, 0.08) if rng.random() < 0.6 else shade(body, 0.7)
        z0 = 0.02 if electric else 0.0
        base: list[Primitive] = []
        if electric:
            base.append(Cylinder((0.0, 0.0, 0.01), r * 1.05, 0.01, 2, trim))
        base.append(Cylinder((0.0, 0.0, z0 + h / 2), r, h / 2, 2, body))
        zt = z0 + h
        # Handle at the back, spout at the front.
        hx = -r - float(rng.uniform(0.03, 0.05))
        base += [
            box_from_bounds((hx - 0.015, -0.012, z0 + 0.25 * h), (hx, 0.012, z0 + 0.95 * h), trim),
            box_from_bounds((hx, -0.01, z0 + 0.85 * h), (-0.8 * r, 0.01, z0 + 0.95 * h), trim),
            box_from_bounds((hx, -0.01, z0 + 0.25 * h), (-0.8 * r, 0.01, z0 + 0.35 * h), trim),
        ]
        spout = rng.random() < (0.3 if electric else 0.9)
        if spout:
            base.append(
                box_from_bounds((0.8 * r, -0.012, z0 + 0.5 * h), (r + 0.05, 0.012, z0 + 0.62 * h), body)
            )
        rl = float(rng.uniform(0.5, 0.75)) * r
        tl = float(rng.uniform(0.008, 0.015))
        lid = Cylinder((0.0, 0.0, zt + tl / 2), rl, tl / 2, 2, body if rng.random() < 0.5 else trim)
        tops = cylinder_cap_rects(lid, 1.0, (0.0, 1.0, 0.0))
        if electric:
            limit = float(rng.uniform(1.2, 1.9))
            lever = float(rng.uniform(0.15, 0.3)) * 2 * rl
            part = make_top_lid("lid_0", lid, [], [], -rl, zt + tl, limit, lever, top_rects=tops)
        else:
            kr = float(rng.uniform(0.012, 0.022))
            kh = float(rng.uniform(0.012, 0.025))
            knob = Cylinder((0.0, 0.0, zt + tl + kh / 2), kr, kh / 2, 2, trim)
            rects = [*tops, knob_top_rect(knob, 1.0, (0.0, 1.0, 0.0))]
            part = with_verb(prismatic_part("lid_0", "lid", [lid, knob], rects, _UP, 0.3 * r), "lift")
        return describe(
            self.category, shape_id, base, [part], {"electric": int(electric), "spout": int(spout)}
        )
