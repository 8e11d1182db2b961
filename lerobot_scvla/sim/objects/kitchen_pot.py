"""KitchenPot: a round or square pot whose lid lifts straight up (prismatic, vertical axis), as in PartNet."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    Rect,
    box_face_rect,
    prismatic_part,
)
from lerobot_scvla.sim.objects.common import (
    cylinder_cap_rects,
    describe,
    knob_top_rect,
    metal,
    plastic,
    with_verb,
)
from lerobot_scvla.sim.objects.parts import box_from_bounds

_UP = (0.0, 0.0, 1.0)


class KitchenPotGenerator(ObjectGenerator):
    """Pots: stock pot to casserole proportions, round or square, side handles, knob or bar on the lid."""

    category = "KitchenPot"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        round_body = rng.random() < 0.75
        r = float(rng.uniform(0.08, 0.16))
        h = float(rng.uniform(0.35, 1.1)) * 2 * r
        body = metal(rng) if rng.random() < 0.6 else plastic(rng)
        lid_colour = body if rng.random() < 0.5 else metal(rng)
        grip = (0.08, 0.08, 0.08) if rng.random() < 0.6 else metal(rng)
        tl = float(rng.uniform(0.006, 0.014))
        o = float(rng.uniform(0.0, 0.008))
        base: list[Primitive]
        rects: list[Rect]
        if round_body:
            base = [Cylinder((0.0, 0.0, h / 2), r, h / 2, 2, body)]
            lid: Primitive = Cylinder((0.0, 0.0, h + tl / 2), r + o, tl / 2, 2, lid_colour)
            rects = cylinder_cap_rects(lid, 1.0, (0.0, 1.0, 0.0))
        else:
            base = [box_from_bounds((-r, -r, 0.0), (r, r, h), body)]
            lid = box_from_bounds((-r - o, -r - o, h), (r + o, r + o, h + tl), lid_colour)
            rects = [box_face_rect(lid, _UP)]
        side = ("loops", "stubs", "long")[int(rng.integers(3))]
        hz = h - float(rng.uniform(0.15, 0.3)) * h
        if side == "long":  # one long handle (a saucepan)
            base.append(box_from_bounds((-0.015, r - 0.01, hz - 0.01), (0.015, r + 2.2 * r, hz + 0.01), grip))
        else:
            reach = 0.05 if side == "loops" else 0.025
            for s in (-1.0, 1.0):
                base.append(
                    box_from_bounds((-0.04, s * r, hz - 0.008), (0.04, s * (r + reach), hz + 0.008), grip)
                )
        knob_kind = ("knob", "bar")[int(rng.integers(2))]
        top = h + tl
        extra: list[Primitive] = []
        if knob_kind == "knob":
            kr = float(rng.uniform(0.015, 0.03))
            kh = float(rng.uniform(0.015, 0.03))
            knob = Cylinder((0.0, 0.0, top + kh / 2), kr, kh / 2, 2, grip)
            extra.append(knob)
            rects.append(knob_top_rect(knob, 1.0, (0.0, 1.0, 0.0)))
        else:
            bl = float(rng.uniform(0.3, 0.6)) * r
            bar = box_from_bounds((-0.01, -bl, top + 0.02), (0.01, bl, top + 0.032), grip)
            extra += [
                bar,
                box_from_bounds((-0.008, -bl, top), (0.008, -bl + 0.012, top + 0.02), grip),
                box_from_bounds((-0.008, bl - 0.012, top), (0.008, bl, top + 0.02), grip),
            ]
            rects.append(box_face_rect(bar, _UP))
        part = prismatic_part("lid_0", "lid", [lid, *extra], rects, _UP, 0.3 * r)
        part = with_verb(part, "lift")
        return describe(
            self.category,
            shape_id,
            base,
            [part],
            {"round": int(round_body), "handles": side, "grip": knob_kind},
        )
