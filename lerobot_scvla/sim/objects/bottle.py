"""Bottle: a bottle with a flip-top cap whose lid is hinged at its back edge (revolute, horizontal axis).

A screw cap turns about the bottle's own axis, which a pull along the gripper's z-axis cannot do; PartNet's
bottles with a hinged flip-top (shampoo, sauce, sports bottles) open by lifting the lid's front edge: that is
the joint modelled here.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    Rect,
    box_face_rect,
)
from lerobot_scvla.sim.objects.common import cylinder_cap_rects, describe, plastic, shade
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid

_UP = (0.0, 0.0, 1.0)


class BottleGenerator(ObjectGenerator):
    """Bottles: round or flat (oval-like box) bodies, shoulder and neck, round or square flip caps, labels."""

    category = "Bottle"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        body_kind = ("round", "flat")[int(rng.random() < 0.35)]
        r = float(rng.uniform(0.025, 0.05))
        h = float(rng.uniform(2.2, 5.0)) * r
        colour = plastic(rng)
        cap_colour = plastic(rng) if rng.random() < 0.7 else colour
        base: list[Primitive]
        if body_kind == "round":
            base = [Cylinder((0.0, 0.0, h / 2), r, h / 2, 2, colour)]
            if rng.random() < 0.5:
                base.append(Cylinder((0.0, 0.0, 0.45 * h), r + 0.0008, 0.18 * h, 2, shade(plastic(rng), 1.0)))
        else:
            dx = float(rng.uniform(0.45, 0.7)) * r
            base = [box_from_bounds((-dx, -r, 0.0), (dx, r, h), colour)]
        rn = float(rng.uniform(0.35, 0.6)) * r
        sh = float(rng.uniform(0.0, 0.5)) * r
        z = h
        if sh > 0.005:
            base.append(
                Cylinder(
                    (0.0, 0.0, z + sh / 2),
                    0.5 * (rn + r) if body_kind == "round" else rn * 1.3,
                    sh / 2,
                    2,
                    colour,
                )
            )
            z += sh
        cap_kind = ("round", "square")[int(rng.random() < 0.3)]
        rc = rn + float(rng.uniform(0.002, 0.006))
        ring = float(rng.uniform(0.008, 0.016))
        tl = float(rng.uniform(0.007, 0.014))
        lid: Primitive
        tops: list[Rect]
        if cap_kind == "round":
            base.append(Cylinder((0.0, 0.0, z + ring / 2), rc, ring / 2, 2, cap_colour))
            lid = Cylinder((0.0, 0.0, z + ring + tl / 2), rc, tl / 2, 2, cap_colour)
            tops = cylinder_cap_rects(lid, 1.0, (0.0, 1.0, 0.0))
        else:
            base.append(box_from_bounds((-rc, -rc, z), (rc, rc, z + ring), cap_colour))
            lid = box_from_bounds((-rc, -rc, z + ring), (rc, rc, z + ring + tl), cap_colour)
            tops = [box_face_rect(lid, _UP)]
        top = z + ring + tl
        tab = box_from_bounds(
            (rc - 0.001, -0.3 * rc, z + ring), (rc + 0.004, 0.3 * rc, top - 0.002), shade(cap_colour, 0.9)
        )
        limit = float(rng.uniform(1.5, 2.6))
        lever = float(rng.uniform(0.15, 0.3)) * 2 * rc
        part = make_top_lid("cap_0", lid, [tab], [], -rc, top, limit, lever, noun="cap", top_rects=tops)
        return describe(self.category, shape_id, base, [part], {"body": body_kind, "cap": cap_kind})
