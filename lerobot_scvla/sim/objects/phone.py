"""Phone: a flip phone's upper half, hinged at its end (revolute), or a desk phone's handset (prismatic).

A phone's push buttons cannot be pulled; its pull-actuatable parts are the flip phone's folding half and the
desk telephone's handset, lifted straight off its cradle.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    prismatic_part,
)
from lerobot_scvla.sim.objects.common import describe, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid

_UP = (0.0, 0.0, 1.0)


class PhoneGenerator(ObjectGenerator):
    """Phones: flip phones (length, width, halves' thickness, outer screen) and desk phones (handset)."""

    category = "Phone"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        if rng.random() < 0.6:
            return self._flip(shape_id, rng)
        return self._desk(shape_id, rng)

    def _flip(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        length = float(rng.uniform(0.085, 0.11))  # along x, the hinge at the back (-x)
        width = float(rng.uniform(0.045, 0.055))
        tb = float(rng.uniform(0.008, 0.012))
        tt = float(rng.uniform(0.006, 0.01))
        colour = plastic(rng)
        x0, x1 = -length / 2, length / 2
        base: list[Primitive] = [box_from_bounds((x0, -width / 2, 0.0), (x1, width / 2, tb), colour)]
        knuckle = box_from_bounds(
            (x0 - 0.004, -0.4 * width, tb - 0.003), (x0, 0.4 * width, tb + 0.003), shade(colour, 0.7)
        )
        base.append(knuckle)
        top = tb + tt
        half = box_from_bounds((x0, -width / 2, tb), (x1, width / 2, top), colour)
        extra: list[Primitive] = []
        rects = []
        screen = rng.random() < 0.5
        if screen:
            pane = box_from_bounds(
                (x0 + 0.2 * length, -0.3 * width, top),
                (x0 + 0.55 * length, 0.3 * width, top + 0.0008),
                (0.05, 0.05, 0.08),
            )
            extra, rects = [pane], [box_face_rect(pane, _UP)]
        limit = float(rng.uniform(1.5, 2.8))
        lever = float(rng.uniform(0.15, 0.3)) * length
        part = make_top_lid("flip_0", half, extra, rects, x0, top, limit, lever, noun="phone")
        return describe(self.category, shape_id, base, [part], {"kind": "flip", "screen": int(screen)})

    def _desk(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        d = float(rng.uniform(0.16, 0.22))
        w = float(rng.uniform(0.16, 0.22))
        h = float(rng.uniform(0.04, 0.07))
        colour = plastic(rng)
        x0, x1, y0, y1 = -d / 2, d / 2, -w / 2, w / 2
        base: list[Primitive] = [
            box_from_bounds((x0, y0, 0.0), (x1, y1, 0.6 * h), colour),
            box_from_bounds((x0, y0, 0.6 * h), (0.0, y1, h), colour),  # the raised back
        ]
        keys = (0.85, 0.85, 0.85) if colour[0] < 0.5 else (0.15, 0.15, 0.15)
        for i in range(4):
            for j in range(3):
                cx, cy = 0.012 + (i + 0.5) * (x1 - 0.02) / 4, -0.04 + j * 0.04
                base.append(
                    box_from_bounds(
                        (cx - 0.006, cy - 0.008, 0.6 * h), (cx + 0.006, cy + 0.008, 0.6 * h + 0.003), keys
                    )
                )
        # The handset lies across the back, along y, on two cradle posts.
        hw = float(rng.uniform(0.035, 0.05))
        hx = x0 + 0.012 + hw / 2
        ht = float(rng.uniform(0.02, 0.03))
        cradle = 0.006
        z0 = h + cradle
        hl = w * float(rng.uniform(0.85, 1.0))
        for s in (-1.0, 1.0):
            base.append(
                box_from_bounds(
                    (hx - 0.01, s * 0.3 * hl - 0.01, h),
                    (hx + 0.01, s * 0.3 * hl + 0.01, z0),
                    shade(colour, 0.7),
                )
            )
        bar = box_from_bounds(
            (hx - 0.35 * hw, -hl / 2 + 0.04, z0), (hx + 0.35 * hw, hl / 2 - 0.04, z0 + 0.7 * ht), colour
        )
        ends = [
            box_from_bounds(
                (hx - hw / 2, s * hl / 2 - 0.04 if s > 0 else -hl / 2, z0),
                (hx + hw / 2, hl / 2 if s > 0 else -hl / 2 + 0.04, z0 + ht),
                colour,
            )
            for s in (-1.0, 1.0)
        ]
        part = prismatic_part(
            "handset_0", "handset", [bar, *ends], [box_face_rect(b, _UP) for b in (bar, *ends)], _UP, 0.1
        )
        coiled = rng.random() < 0.5
        if coiled:
            base.append(
                box_from_bounds((hx - 0.004, y1, 0.1 * h), (hx + 0.004, y1 + 0.01, 0.5 * h), (0.1, 0.1, 0.1))
            )
        return describe(
            self.category, shape_id, base, [with_verb(part, "lift")], {"kind": "desk", "cord": int(coiled)}
        )
