"""StorageFurniture: cabinets of drawers (prismatic) and doors (revolute about vertical axes)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Part,
    handle_colour,
    wood_or_paint,
)
from lerobot_scvla.sim.objects.parts import HandleStyle, carcass, legs, make_door, make_drawer

MAX_PARTS = 8


def ensure_drawer_depth(
    width: float, height: float, depth: float, travel_frac: float, min_range: float
) -> float:
    """The smallest depth ``>= depth`` whose drawers still open by ``min_range`` after normalization."""
    for _ in range(20):
        half_diag = 0.5 * float(np.sqrt(width**2 + height**2 + (depth + 0.08) ** 2))
        need = min_range * half_diag / travel_frac + 0.04
        if depth >= need:
            return depth
        depth = need
    return depth


class StorageFurnitureGenerator(ObjectGenerator):
    """Cabinets: 1–3 columns of 1–5 cells; each cell a drawer or a door (single or double), on legs or not."""

    category = "StorageFurniture"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        width = float(rng.uniform(0.45, 1.5))
        height = float(rng.uniform(0.45, 1.9))
        travel = float(rng.uniform(0.7, 0.9))
        depth = ensure_drawer_depth(width, height, float(rng.uniform(0.38, 0.65)), travel, 0.3)
        t = float(rng.uniform(0.015, 0.03))
        body = wood_or_paint(rng)
        front = body if rng.random() < 0.5 else wood_or_paint(rng)
        handle = HandleStyle.sample(rng, handle_colour(rng))
        leg_h = float(rng.uniform(0.05, 0.15)) if rng.random() < 0.4 else 0.0
        max_cols = int(np.clip(width // 0.4, 1, 3))
        ncols = int(rng.integers(1, max_cols + 1))
        columns = list(rng.uniform(0.8, 1.2, size=ncols))
        max_rows = int(np.clip(height // 0.2, 1, 5))
        budget = MAX_PARTS
        patterns, rows = [], []
        for ci in range(ncols):
            left_cols = ncols - ci - 1
            cap = max(1, min(max_rows, budget - left_cols))
            n = int(rng.integers(1, cap + 1))
            pattern = ("drawers", "doors", "mixed")[int(rng.integers(3))]
            if n == 1 and pattern == "mixed":
                pattern = "drawers" if rng.random() < 0.5 else "doors"
            rows.append(list(rng.uniform(0.7, 1.3, size=n)))
            patterns.append(pattern)
            budget -= n if pattern != "doors" else 1
        panels, cells = carcass(width, depth, height, t, body, columns, rows, z0=leg_h)
        base = list(panels)
        if leg_h > 0:
            base += legs(depth / 2, width / 2, leg_h, leg_h, float(rng.uniform(0.03, 0.06)), body, 0.01)
        front_x = depth / 2.0
        ft = float(rng.uniform(0.015, 0.03))
        gap = float(rng.uniform(0.003, 0.008))
        parts: list[Part] = []
        for ci, col in enumerate(cells):
            pattern = patterns[ci]
            if pattern == "mixed":
                n_drawers = int(rng.integers(1, len(col)))
            else:
                n_drawers = len(col) if pattern == "drawers" else 0
            # Mixed columns: drawers on top, one door over the rest.
            drawer_cells = col[len(col) - n_drawers :]
            door_cells = col[: len(col) - n_drawers]
            for cell in drawer_cells:
                if len(parts) >= MAX_PARTS:
                    break
                parts.append(
                    make_drawer(
                        f"drawer_{len(parts)}",
                        cell,
                        front_x,
                        depth - t - 0.01,
                        ft,
                        gap,
                        front,
                        handle,
                        travel,
                    )
                )
            if door_cells and len(parts) < MAX_PARTS:
                y0, y1 = door_cells[0].outer[0], door_cells[0].outer[1]
                z0, z1 = door_cells[0].outer[2], door_cells[-1].outer[3]
                limit = float(rng.uniform(1.3, 2.0))
                lever = float(rng.uniform(0.15, 0.3))
                if y1 - y0 > 0.5 and rng.random() < 0.5 and len(parts) + 2 <= MAX_PARTS:
                    ym = (y0 + y1) / 2.0
                    for bounds, hinge in (((y0, ym, z0, z1), "left"), ((ym, y1, z0, z1), "right")):
                        parts.append(
                            make_door(
                                f"door_{len(parts)}",
                                bounds,
                                front_x,
                                ft,
                                gap,
                                front,
                                hinge,
                                handle,
                                limit,
                                lever,
                            )
                        )
                else:
                    hinge = "left" if rng.random() < 0.5 else "right"
                    parts.append(
                        make_door(
                            f"door_{len(parts)}",
                            (y0, y1, z0, z1),
                            front_x,
                            ft,
                            gap,
                            front,
                            hinge,
                            handle,
                            limit,
                            lever,
                        )
                    )
        return ObjectDescription(
            self.category,
            shape_id,
            tuple(base),
            tuple(parts),
            {"columns": ncols, "handle": handle.kind, "legs": int(leg_h > 0)},
        )
