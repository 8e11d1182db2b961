"""FoldingChair: a chair whose seat folds up about a horizontal axis at its back edge (revolute)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    wood_or_paint,
)
from lerobot_scvla.sim.objects.common import describe, metal, plastic, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid

_UP = (0.0, 0.0, 1.0)


class FoldingChairGenerator(ObjectGenerator):
    """Folding chairs: seat size and height, back height and panel, cushion or not, frame and seat finish."""

    category = "FoldingChair"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        w = float(rng.uniform(0.38, 0.48))
        d = float(rng.uniform(0.36, 0.46))
        zs = float(rng.uniform(0.42, 0.48))
        ts = float(rng.uniform(0.015, 0.03))
        back_h = float(rng.uniform(0.3, 0.5))
        frame = metal(rng)
        seat_colour = wood_or_paint(rng) if rng.random() < 0.5 else plastic(rng)
        lw = float(rng.uniform(0.018, 0.03))
        x0, x1, y0, y1 = -d / 2, d / 2, -w / 2, w / 2
        base: list[Primitive] = []
        for sy in (y0, y1 - lw):
            base.append(box_from_bounds((x1 - lw, sy, 0.0), (x1, sy + lw, zs - ts), frame))  # front legs
            base.append(box_from_bounds((x0 - lw, sy, 0.0), (x0, sy + lw, zs + back_h), frame))  # back posts
            base.append(box_from_bounds((x0, sy, 0.08), (x1 - lw, sy + lw, 0.08 + lw), frame))  # side rails
        base.append(box_from_bounds((x1 - lw, y0 + lw, 0.1), (x1, y1 - lw, 0.1 + lw), frame))  # front rail
        panel = ("panel", "slats")[int(rng.integers(2))]
        if panel == "panel":
            base.append(
                box_from_bounds(
                    (x0 - lw, y0 + lw, zs + 0.45 * back_h), (x0 - 0.003, y1 - lw, zs + back_h), seat_colour
                )
            )
        else:
            for k in range(3):
                zb = zs + (0.35 + 0.22 * k) * back_h
                base.append(
                    box_from_bounds(
                        (x0 - lw, y0 + lw, zb), (x0 - 0.003, y1 - lw, zb + 0.12 * back_h), seat_colour
                    )
                )
        seat = box_from_bounds((x0, y0 + lw, zs - ts), (x1 - lw - 0.004, y1 - lw, zs), seat_colour)
        cushion = rng.random() < 0.35
        extra: list[Primitive] = []
        top = zs
        rects = []
        lid = seat
        if cushion:
            ch = float(rng.uniform(0.02, 0.05))
            pad = box_from_bounds(
                (x0 + 0.01, y0 + lw + 0.01, zs), (x1 - lw - 0.014, y1 - lw - 0.01, zs + ch), plastic(rng)
            )
            extra.append(pad)
            top = zs + ch
            rects = [box_face_rect(pad, _UP)]
        limit = float(rng.uniform(1.3, 1.7))
        lever = float(rng.uniform(0.15, 0.3)) * d
        if cushion:  # the cushion's top is the pull face; the slab's top under it is covered
            part = make_top_lid(
                "seat_0", pad, [seat], [], x0, top, limit, lever, noun="seat", top_rects=rects
            )
        else:
            part = make_top_lid("seat_0", lid, extra, [], x0, top, limit, lever, noun="seat")
        return describe(
            self.category,
            shape_id,
            base,
            [with_verb(part, "raise")],
            {"back": panel, "cushion": int(cushion)},
        )
