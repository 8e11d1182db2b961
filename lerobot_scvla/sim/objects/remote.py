"""Remote: a remote control whose flip cover (over the lower button panel) is hinged across it (revolute).

A PartNet remote's own moving parts are push buttons, which a suction pull cannot actuate. Many remotes (air
conditioners, set-top boxes) have a hinged flip cover over their extra buttons: that is the part pulled here.
The buttons are modelled, static.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import ObjectDescription, ObjectGenerator, Primitive
from lerobot_scvla.sim.objects.common import describe, plastic, shade
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid


class RemoteGenerator(ObjectGenerator):
    """Remotes: length, width, thickness, cover length and tint, button layout, colours."""

    category = "Remote"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        length = float(rng.uniform(0.14, 0.22))  # along x, the cover's free end at +x
        width = float(rng.uniform(0.04, 0.06))
        h = float(rng.uniform(0.014, 0.024))
        body = plastic(rng)
        x0, x1, y0, y1 = -length / 2, length / 2, -width / 2, width / 2
        base: list[Primitive] = [box_from_bounds((x0, y0, 0.0), (x1, y1, h), body)]
        cover_frac = float(rng.uniform(0.35, 0.55))
        xh = x1 - cover_frac * length
        tinted = rng.random() < 0.4
        cover_colour = (0.25, 0.3, 0.35) if tinted else (body if rng.random() < 0.5 else shade(body, 0.8))
        tc = float(rng.uniform(0.003, 0.006))
        cover = box_from_bounds((xh, y0, h), (x1 - 0.004, y1, h + tc), cover_colour)
        # Buttons on the exposed panel (static), in a grid.
        cols = int(rng.integers(2, 4))
        rows = int(rng.integers(2, 5))
        bcol = (0.85, 0.85, 0.85) if body[0] < 0.5 else (0.15, 0.15, 0.15)
        span_x = (xh - 0.01) - (x0 + 0.015)
        bw = min(0.8 * width / cols / 2, 0.006)
        for i in range(rows):
            for j in range(cols):
                cx = x0 + 0.015 + (i + 0.5) * span_x / rows
                cy = y0 + (j + 0.5) * width / cols
                base.append(box_from_bounds((cx - bw, cy - bw, h), (cx + bw, cy + bw, h + 0.6 * tc), bcol))
        base.append(
            box_from_bounds((x1, -0.3 * width, 0.3 * h), (x1 + 0.002, 0.3 * width, 0.8 * h), (0.1, 0.0, 0.0))
        )
        limit = float(rng.uniform(1.6, 2.6))
        lever = float(rng.uniform(0.15, 0.3)) * (x1 - xh)
        part = make_top_lid("cover_0", cover, [], [], xh, h + tc, limit, lever, noun="cover")
        return describe(
            self.category, shape_id, base, [part], {"rows": rows, "cols": cols, "tinted": int(tinted)}
        )
