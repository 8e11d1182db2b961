"""Laptop: a base and a lid hinged at its back edge (revolute about a horizontal axis)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import ObjectDescription, ObjectGenerator, random_colour
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid


class LaptopGenerator(ObjectGenerator):
    """Laptops of various footprints, thicknesses, colours and hinge ranges; the task opens the lid."""

    category = "Laptop"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        width = float(rng.uniform(0.28, 0.42))
        depth = float(rng.uniform(0.19, 0.3))
        tb = float(rng.uniform(0.012, 0.025))
        tl = float(rng.uniform(0.005, 0.012))
        g = float(rng.uniform(0.1, 0.85))
        shell = (g, g, g * 1.02) if rng.random() < 0.7 else random_colour(rng, 0.1, 0.8)
        dark = (0.05, 0.05, 0.06)
        x0, x1, y0, y1 = -depth / 2, depth / 2, -width / 2, width / 2
        kb = 0.0015
        base = [
            box_from_bounds((x0, y0, 0.0), (x1, y1, tb), shell),
            # keyboard and touchpad, standing proud of the deck by kb
            box_from_bounds(
                (x0 + 0.1 * depth, y0 + 0.06 * width, tb),
                (x0 + 0.55 * depth, y1 - 0.06 * width, tb + kb),
                dark,
            ),
            box_from_bounds(
                (x0 + 0.65 * depth, -0.15 * width, tb),
                (x0 + 0.9 * depth, 0.15 * width, tb + kb),
                (0.3, 0.3, 0.32),
            ),
        ]
        z_lid = tb + kb
        lid = box_from_bounds((x0, y0, z_lid), (x1, y1, z_lid + tl), shell)
        screen = box_from_bounds(
            (x0 + 0.05 * depth, y0 + 0.04 * width, z_lid - 0.0005),
            (x1 - 0.05 * depth, y1 - 0.04 * width, z_lid + 0.001),
            dark,
        )
        limit = float(rng.uniform(1.6, 2.2))
        lever = float(rng.uniform(0.15, 0.3)) * depth
        part = make_top_lid("lid_0", lid, [screen], [], x0, z_lid, limit, lever)
        return ObjectDescription(self.category, shape_id, tuple(base), (part,), {"width": round(width, 3)})
