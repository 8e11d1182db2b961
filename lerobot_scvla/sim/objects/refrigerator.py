"""Refrigerator: tall bodies with one or two doors (vertical hinges) and sometimes a freezer drawer."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Colour,
    ObjectDescription,
    ObjectGenerator,
    Part,
    handle_colour,
    random_colour,
)
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, carcass, make_door, make_drawer
from lerobot_scvla.sim.objects.storage_furniture import ensure_drawer_depth


def grey(level: float, rng: np.random.Generator) -> Colour:
    """A near-grey colour around ``level``."""
    c = np.clip(level + rng.normal(0, 0.03, 3), 0.05, 0.98)
    return (float(c[0]), float(c[1]), float(c[2]))


LAYOUTS = ("single", "top_freezer", "bottom_freezer_door", "bottom_freezer_drawer", "side_by_side")


class RefrigeratorGenerator(ObjectGenerator):
    """Fridges: single door, top/bottom freezer (door or drawer) or side-by-side; bar, block or no handles."""

    category = "Refrigerator"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        layout = LAYOUTS[int(rng.integers(len(LAYOUTS)))]
        width = float(rng.uniform(0.55, 0.95))
        height = float(rng.uniform(1.2, 1.9))
        travel = float(rng.uniform(0.6, 0.8))
        depth = float(rng.uniform(0.55, 0.8))
        if layout == "bottom_freezer_drawer":
            depth = ensure_drawer_depth(width, height, depth, travel, 0.3)
        t = float(rng.uniform(0.03, 0.05))
        g = rng.uniform(0.75, 0.97)
        body = random_colour(rng, 0.1, 0.8) if rng.random() < 0.25 else grey(g, rng)
        style = HandleStyle.sample(rng, handle_colour(rng), kinds=("bar", "bar", "block", "none"))
        style = HandleStyle(
            style.kind, style.thickness * 1.3, style.standoff * 1.3, rng.uniform(0.3, 0.7), style.colour
        )
        split = float(rng.uniform(0.25, 0.38))
        if layout == "side_by_side":
            columns, rows = [split + 0.1, 1.0 - split - 0.1], [[1.0], [1.0]]
        elif layout == "single":
            columns, rows = [1.0], [[1.0]]
        elif layout == "top_freezer":
            columns, rows = [1.0], [[1.0 - split, split]]
        else:
            columns, rows = [1.0], [[split, 1.0 - split]]
        leg_h = float(rng.uniform(0.02, 0.06))
        panels, cells = carcass(width, depth, height, t, body, columns, rows, z0=leg_h)
        base = list(panels)
        plinth = (-depth / 2 + 0.03, -width / 2 + 0.03, 0.0), (depth / 2 - 0.03, width / 2 - 0.03, leg_h)
        base.append(box_from_bounds(*plinth, (0.1, 0.1, 0.1)))
        front_x = depth / 2.0
        ft = float(rng.uniform(0.04, 0.07))
        gap = float(rng.uniform(0.004, 0.01))
        hinge = "left" if rng.random() < 0.5 else "right"
        limit = float(rng.uniform(1.3, 2.0))
        lever = float(rng.uniform(0.15, 0.3))
        parts: list[Part] = []

        def door(cell_bounds: tuple[float, float, float, float], h: str) -> None:
            parts.append(
                make_door(
                    f"door_{len(parts)}", cell_bounds, front_x, ft, gap, body, h, style, limit, lever, 0.07
                )
            )

        if layout == "side_by_side":
            door(cells[0][0].outer, "left")
            door(cells[1][0].outer, "right")
        elif layout == "bottom_freezer_drawer":
            parts.append(
                make_drawer("drawer_0", cells[0][0], front_x, depth - t - 0.02, ft, gap, body, style, travel)
            )
            door(cells[0][1].outer, hinge)
        else:
            for cell in cells[0]:
                door(cell.outer, hinge)
        return ObjectDescription(
            self.category, shape_id, tuple(base), tuple(parts), {"layout": layout, "handle": style.kind}
        )
