"""Box: a hollow box with a lid hinged at its back top edge (revolute about a horizontal axis)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    Rect,
    handle_colour,
    wood_or_paint,
)
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, make_handle, make_top_lid


def hollow_box(
    width: float, depth: float, height: float, t: float, colour: tuple[float, float, float]
) -> list[Primitive]:
    """A bottom and four walls: an open-topped box centred on x, y with its bottom at z = 0."""
    x0, x1, y0, y1 = -depth / 2, depth / 2, -width / 2, width / 2
    return [
        box_from_bounds((x0, y0, 0.0), (x1, y1, t), colour),
        box_from_bounds((x0, y0, 0.0), (x0 + t, y1, height), colour),
        box_from_bounds((x1 - t, y0, 0.0), (x1, y1, height), colour),
        box_from_bounds((x0 + t, y0, 0.0), (x1 - t, y0 + t, height), colour),
        box_from_bounds((x0 + t, y1 - t, 0.0), (x1 - t, y1, height), colour),
    ]


class BoxGenerator(ObjectGenerator):
    """Boxes: sizes, wall and lid thickness, overhang, a skirt or not, a knob/block on the lid or not."""

    category = "Box"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        width = float(rng.uniform(0.2, 0.6))
        depth = float(rng.uniform(0.2, 0.6))
        height = float(rng.uniform(0.1, 0.45))
        t = float(rng.uniform(0.008, 0.02))
        colour = wood_or_paint(rng)
        lid_colour = colour if rng.random() < 0.6 else wood_or_paint(rng)
        base = hollow_box(width, depth, height, t, colour)
        o = float(rng.uniform(0.0, 0.015))
        tl = float(rng.uniform(0.01, 0.03))
        x0, x1, y0, y1 = -depth / 2 - o, depth / 2 + o, -width / 2 - o, width / 2 + o
        lid = box_from_bounds((x0, y0, height), (x1, y1, height + tl), lid_colour)
        extra: list[Primitive] = []
        rects: list[Rect] = []
        skirt = rng.random() < 0.4 and o > 0.004
        if skirt:
            s = float(rng.uniform(0.02, min(0.05, 0.4 * height)))
            extra += [
                box_from_bounds((x1 - o, y0, height - s), (x1, y1, height), lid_colour),
                box_from_bounds((x0, y0, height - s), (x1 - o, y0 + o, height), lid_colour),
                box_from_bounds((x0, y1 - o, height - s), (x1 - o, y1, height), lid_colour),
            ]
        style = HandleStyle.sample(rng, handle_colour(rng), kinds=("block", "knob", "none", "none"))
        if style.kind != "none":
            hx = x1 - float(rng.uniform(0.1, 0.25)) * (x1 - x0)
            hs, hr = make_handle(style, height + tl, 0.0, hx, "y", y1 - y0, normal_axis=2)
            extra += hs
            rects += hr
        limit = float(rng.uniform(1.5, 2.4))
        lever = float(rng.uniform(0.15, 0.3)) * (x1 - x0)
        part = make_top_lid("lid_0", lid, extra, rects, x0, height, limit, lever)
        return ObjectDescription(
            self.category, shape_id, tuple(base), (part,), {"skirt": int(skirt), "handle": style.kind}
        )
