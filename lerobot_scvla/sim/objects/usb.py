"""USB: a flash drive with a swivel cover (revolute about the pivot pin) or a pull-off cap (prismatic).

The swivel cover turns about a pin through the drive's flat faces. The drive lies flat, so that pin is
vertical; the cover's side wall faces the viewer (``+x``), and a pull on it swings the cover off the
connector. A capped drive lies with its cap towards the viewer; pulling the cap's end slides it off.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    prismatic_part,
    revolute_part,
)
from lerobot_scvla.sim.objects.common import describe, metal, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds

_FRONT = (1.0, 0.0, 0.0)


class USBGenerator(ObjectGenerator):
    """USB drives: swivel cover or cap, body length, width and thickness, finish, keyring loop or not."""

    category = "USB"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        bw = float(rng.uniform(0.015, 0.021))
        bl = float(rng.uniform(0.04, 0.06))
        bt = float(rng.uniform(0.006, 0.009))
        body = plastic(rng)
        loop = rng.random() < 0.5
        if rng.random() < 0.6:
            return self._swivel(shape_id, rng, bw, bl, bt, body, loop)
        return self._cap(shape_id, rng, bw, bl, bt, body, loop)

    def _swivel(self, shape_id, rng, bw, bl, bt, body, loop) -> ObjectDescription:
        # Body along y, connector at -y, pivot near +y.
        y0, y1 = -bl / 2, bl / 2
        base: list[Primitive] = [
            box_from_bounds((-bw / 2, y0, 0.0), (bw / 2, y1, bt), body),
            box_from_bounds(
                (-0.006, y0 - 0.012, bt / 2 - 0.0023), (0.006, y0, bt / 2 + 0.0023), (0.8, 0.8, 0.82)
            ),
        ]
        yp = y1 - float(rng.uniform(0.012, 0.02))
        if loop:
            base.append(
                box_from_bounds((-0.004, y1, 0.3 * bt), (0.004, y1 + 0.006, 0.7 * bt), shade(body, 0.7))
            )
        tc = float(rng.uniform(0.0008, 0.0015))
        steel = metal(rng)
        yc0, yc1 = y0 - 0.014, yp + 0.005
        xw = bw / 2 + tc
        wall = box_from_bounds((bw / 2, yc0, -tc), (xw, yc1, bt + tc), steel)
        shapes: list[Primitive] = [
            wall,
            box_from_bounds((-bw / 2, yc0, bt), (bw / 2, yc1, bt + tc), steel),
            box_from_bounds((-bw / 2, yc0, -tc), (bw / 2, yc1, 0.0), steel),
            box_from_bounds((-0.0065, yc0, 0.0), (bw / 2, yc0 + tc, bt), steel),
        ]
        for zc in (bt + tc + 0.0004, -tc - 0.0004):  # the pin's heads, outside the cover's plates
            base.append(Cylinder((0.0, yp, zc), 0.0025, 0.0004, 2, shade(steel, 0.8)))
        limit = float(rng.uniform(1.5, 3.0))
        lever = float(rng.uniform(0.15, 0.3)) * (yc1 - yc0)
        part = revolute_part(
            "cover_0",
            "cover",
            shapes,
            [box_face_rect(wall, _FRONT)],
            _FRONT,
            (xw, yp, bt / 2),
            (0.0, -1.0, 0.0),
            limit,
            lever,
        )
        return describe(
            self.category, shape_id, base, [with_verb(part, "rotate")], {"kind": "swivel", "loop": int(loop)}
        )

    def _cap(self, shape_id, rng, bw, bl, bt, body, loop) -> ObjectDescription:
        # Body along x, cap over the connector at +x.
        x0, x1 = -bl / 2, bl / 2
        base: list[Primitive] = [
            box_from_bounds((x0, -bw / 2, 0.0), (x1, bw / 2, bt), body),
            box_from_bounds(
                (x1, -0.006, bt / 2 - 0.0023), (x1 + 0.012, 0.006, bt / 2 + 0.0023), (0.8, 0.8, 0.82)
            ),
        ]
        if loop:
            base.append(
                box_from_bounds((x0 - 0.006, -0.004, 0.3 * bt), (x0, 0.004, 0.7 * bt), shade(body, 0.7))
            )
        cap_colour = body if rng.random() < 0.5 else plastic(rng)
        m = 0.0012
        cl = float(rng.uniform(0.016, 0.024))
        cap = box_from_bounds((x1, -bw / 2 - m, -m), (x1 + cl, bw / 2 + m, bt + m), cap_colour)
        part = prismatic_part("cap_0", "cap", [cap], [box_face_rect(cap, _FRONT)], _FRONT, 0.5 * cl)
        return describe(
            self.category, shape_id, base, [with_verb(part, "pull")], {"kind": "cap", "loop": int(loop)}
        )
