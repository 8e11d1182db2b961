"""TrashCan: square or round bins with a lid hinged at the back (revolute about a horizontal axis)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    Rect,
    handle_colour,
    random_colour,
)
from lerobot_scvla.sim.objects.box import hollow_box
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, make_handle, make_top_lid


class TrashCanGenerator(ObjectGenerator):
    """Bins: square (hollow) or round bodies, flat lids with or without a handle, with or without a pedal."""

    category = "TrashCan"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        round_body = rng.random() < 0.45
        height = float(rng.uniform(0.3, 0.8))
        width = float(rng.uniform(0.22, 0.45))
        depth = float(rng.uniform(0.22, 0.45)) if not round_body else width
        colour = random_colour(rng, 0.1, 0.9)
        lid_colour = colour if rng.random() < 0.5 else random_colour(rng, 0.1, 0.9)
        tl = float(rng.uniform(0.012, 0.03))
        o = float(rng.uniform(0.0, 0.012))
        base: list[Primitive]
        if round_body:
            r = width / 2.0
            base = [Cylinder((0.0, 0.0, height / 2.0), r, height / 2.0, 2, colour)]
            lr = r + o
            lid: Primitive = Cylinder((0.0, 0.0, height + tl / 2.0), lr, tl / 2.0, 2, lid_colour)
            # The round top face as a union of inscribed rectangles (covers ~93% of the disk).
            tops = [
                Rect(
                    (0.0, 0.0, height + tl), (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), lr * np.cos(a), lr * np.sin(a)
                )
                for a in np.radians([15.0, 32.0, 45.0, 58.0, 75.0])
            ]
            x0, x1 = -lr, lr
            y0, y1 = -lr, lr
        else:
            t = float(rng.uniform(0.008, 0.02))
            base = hollow_box(width, depth, height, t, colour)
            x0, x1, y0, y1 = -depth / 2 - o, depth / 2 + o, -width / 2 - o, width / 2 + o
            lid = box_from_bounds((x0, y0, height), (x1, y1, height + tl), lid_colour)
            tops = None
        pedal = rng.random() < 0.4
        if pedal:
            pw = 0.3 * width
            front = width / 2.0 if round_body else depth / 2.0
            base.append(
                box_from_bounds(
                    (front - 0.01, -pw / 2, 0.01), (front + 0.06, pw / 2, 0.035), handle_colour(rng)
                )
            )
        extra: list[Primitive] = []
        rects: list[Rect] = []
        style = HandleStyle.sample(rng, handle_colour(rng), kinds=("bar", "block", "none"))
        if style.kind != "none":
            hx = x1 - float(rng.uniform(0.12, 0.25)) * (x1 - x0)
            hs, hr = make_handle(style, height + tl, 0.0, hx, "y", 0.7 * (y1 - y0), normal_axis=2)
            extra += hs
            rects += hr
        limit = float(rng.uniform(1.2, 2.0))
        lever = float(rng.uniform(0.15, 0.3)) * (x1 - x0)
        part = make_top_lid("lid_0", lid, extra, rects, x0, height, limit, lever, top_rects=tops)
        return ObjectDescription(
            self.category,
            shape_id,
            tuple(base),
            (part,),
            {"round": int(round_body), "pedal": int(pedal), "handle": style.kind},
        )
