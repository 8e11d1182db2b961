"""Table: a table with drawers in its apron (prismatic) and, for desks, a pedestal of drawers or a door."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Part,
    Primitive,
    handle_colour,
    wood_or_paint,
)
from lerobot_scvla.sim.objects.common import describe
from lerobot_scvla.sim.objects.parts import (
    Cell,
    HandleStyle,
    box_from_bounds,
    carcass,
    legs,
    make_door,
    make_drawer,
)


class TableGenerator(ObjectGenerator):
    """Tables and desks: size, 1–3 apron drawers, a pedestal (drawers or a door) or not, handles."""

    category = "Table"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        w = float(rng.uniform(0.8, 1.5))
        d = float(rng.uniform(0.5, 0.8))
        h = float(rng.uniform(0.7, 0.78))
        tt = float(rng.uniform(0.025, 0.045))
        colour = wood_or_paint(rng)
        front = colour if rng.random() < 0.6 else wood_or_paint(rng)
        style = HandleStyle.sample(rng, handle_colour(rng))
        ls = float(rng.uniform(0.04, 0.07))
        ah = float(rng.uniform(0.1, 0.15))  # apron height
        at = 0.02
        za = h - tt - ah
        x0, x1, y0, y1 = -d / 2, d / 2, -w / 2, w / 2
        pedestal = ("none", "drawers", "door")[int(rng.choice(3, p=[0.45, 0.3, 0.25]))]
        pw = float(rng.uniform(0.35, 0.45)) if pedestal != "none" else 0.0
        side = 1.0 if rng.random() < 0.5 else -1.0
        base: list[Primitive] = [
            box_from_bounds((x0 - 0.02, y0 - 0.02, h - tt), (x1 + 0.02, y1 + 0.02, h), colour)
        ]
        all_legs = legs(d / 2, w / 2, h - tt, h - tt, ls, colour, 0.0)
        if pedestal != "none":  # the pedestal stands in for the legs on its side
            all_legs = [lg for lg in all_legs if np.sign(lg.center[1]) != side]
        base += all_legs
        # Apron boards: back and sides, and the front between the drawers.
        base.append(box_from_bounds((x0 + ls / 2, y0 + ls, za), (x0 + ls / 2 + at, y1 - ls, h - tt), colour))
        if pedestal == "none" or side > 0:  # a pedestal's own side panel replaces the apron board on its side
            base.append(
                box_from_bounds((x0 + ls, y0 + ls / 2, za), (x1 - ls, y0 + ls / 2 + at, h - tt), colour)
            )
        if pedestal == "none" or side < 0:
            base.append(
                box_from_bounds((x0 + ls, y1 - ls / 2 - at, za), (x1 - ls, y1 - ls / 2, h - tt), colour)
            )
        front_x = x1 - ls / 2
        # The apron's drawer span, left of / right of the pedestal.
        ya, yb = y0 + ls, y1 - ls
        if pedestal != "none":
            if side > 0:
                yb = y1 - pw
            else:
                ya = y0 + pw
        n = int(rng.integers(1, 4)) if yb - ya > 0.6 else 1
        bounds = np.linspace(ya, yb, n + 1)
        ft = float(rng.uniform(0.015, 0.025))
        gap = float(rng.uniform(0.003, 0.007))
        travel = float(rng.uniform(0.7, 0.85))
        parts: list[Part] = []
        depth_in = d - ls - 0.05
        for k in range(n):
            ca, cb = float(bounds[k]), float(bounds[k + 1])
            cell = Cell((ca, cb, za, h - tt), (ca + 0.01, cb - 0.01, za + 0.01, h - tt - 0.005))
            parts.append(
                make_drawer(
                    f"drawer_{len(parts)}", cell, front_x - ft, depth_in, ft, gap, front, style, travel
                )
            )
            if k < n:
                base.append(
                    box_from_bounds(
                        (front_x - ft - at, ca - 0.01, za), (front_x - ft, ca + 0.01, h - tt), colour
                    )
                )
        if pedestal != "none":
            py0, py1 = (y1 - pw, y1) if side > 0 else (y0, y0 + pw)
            rows = [1.0, 1.0, 1.0] if pedestal == "drawers" else [1.0]
            panels, cells = carcass(pw, d - 0.02, h - tt, 0.018, colour, [1.0], [rows])
            off = (py0 + py1) / 2
            panels = [box_from_bounds(_sh(p, off, -1), _sh(p, off, 1), p.colour) for p in panels]
            base += panels
            pfront = (d - 0.02) / 2
            for cell in cells[0]:
                cell = Cell(_shc(cell.outer, off), _shc(cell.inner, off))
                if pedestal == "drawers":
                    parts.append(
                        make_drawer(
                            f"drawer_{len(parts)}", cell, pfront, d - 0.08, ft, gap, front, style, travel
                        )
                    )
                else:
                    hinge = "left" if side < 0 else "right"
                    parts.append(
                        make_door(
                            f"door_{len(parts)}",
                            cell.outer,
                            pfront,
                            ft,
                            gap,
                            front,
                            hinge,
                            style,
                            float(rng.uniform(1.3, 1.9)),
                            float(rng.uniform(0.15, 0.3)),
                        )
                    )
        return describe(
            self.category, shape_id, base, parts, {"pedestal": pedestal, "handle": style.kind, "drawers": n}
        )


def _sh(box, dy: float, sgn: int) -> tuple[float, float, float]:
    c, hs = np.asarray(box.center), np.asarray(box.half_size)
    p = c + sgn * hs
    return (float(p[0]), float(p[1] + dy), float(p[2]))


def _shc(b: tuple[float, float, float, float], dy: float) -> tuple[float, float, float, float]:
    return (b[0] + dy, b[1] + dy, b[2], b[3])
