"""Microwave: a box with a door (vertical hinge on the side, or a drop-down door hinged at the bottom)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import ObjectDescription, ObjectGenerator, handle_colour, random_colour
from lerobot_scvla.sim.objects.parts import HandleStyle, box_from_bounds, carcass, make_door


class MicrowaveGenerator(ObjectGenerator):
    """Microwaves and toaster-oven-like boxes: side-hinged (left or right) or drop-down doors, a panel."""

    category = "Microwave"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        width = float(rng.uniform(0.4, 0.65))
        depth = float(rng.uniform(0.3, 0.5))
        height = float(rng.uniform(0.22, 0.4))
        t = float(rng.uniform(0.012, 0.025))
        g = float(rng.uniform(0.1, 0.95))
        body = (g, g, g) if rng.random() < 0.6 else random_colour(rng, 0.1, 0.85)
        door_colour = (0.08, 0.08, 0.1) if rng.random() < 0.6 else body
        panel_colour = (0.15, 0.15, 0.17) if rng.random() < 0.5 else body
        drop_down = rng.random() < 0.25
        panel_frac = float(rng.uniform(0.2, 0.32))
        panel_left = rng.random() < 0.3
        columns = [panel_frac, 1.0 - panel_frac] if panel_left else [1.0 - panel_frac, panel_frac]
        panels, cells = carcass(width, depth, height, t, body, columns, [[1.0], [1.0]])
        base = list(panels)
        front_x = depth / 2.0
        ft = float(rng.uniform(0.015, 0.03))
        gap = float(rng.uniform(0.003, 0.006))
        door_cell = cells[1][0] if panel_left else cells[0][0]
        panel_cell = cells[0][0] if panel_left else cells[1][0]
        # The control panel: a static front with a few buttons.
        py0, py1, pz0, pz1 = panel_cell.outer
        base.append(
            box_from_bounds(
                (front_x, py0 + gap, pz0 + gap), (front_x + ft, py1 - gap, pz1 - gap), panel_colour
            )
        )
        button = (0.8, 0.8, 0.82) if panel_colour[0] < 0.5 else (0.2, 0.2, 0.2)
        nb = int(rng.integers(1, 4))
        for k in range(nb):
            cz = pz1 - (pz1 - pz0) * (0.3 + 0.2 * k)
            cy = (py0 + py1) / 2.0
            hb = min(0.02, (py1 - py0) / 6.0)
            base.append(
                box_from_bounds(
                    (front_x + ft, cy - hb, cz - hb), (front_x + ft + 0.006, cy + hb, cz + hb), button
                )
            )
        handle = HandleStyle.sample(rng, handle_colour(rng), kinds=("bar", "block", "none"))
        lever = float(rng.uniform(0.15, 0.3))
        if drop_down:
            limit = float(rng.uniform(1.2, 1.57))
            hinge = "bottom"
        else:
            limit = float(rng.uniform(1.3, 1.9))
            hinge = "right" if panel_left else "left"  # hinged on the outer edge, opening away from the panel
        door = make_door(
            "door_0", door_cell.outer, front_x, ft, gap, door_colour, hinge, handle, limit, lever, 0.04
        )
        return ObjectDescription(
            self.category,
            shape_id,
            tuple(base),
            (door,),
            {"hinge": hinge, "handle": handle.kind},
        )
