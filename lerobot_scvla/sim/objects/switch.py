"""Switch: a wall plate with rockers (revolute about their middle) or toggle levers (revolute at the root).

A rocker rocks about a horizontal axis through its middle: pulling the upper half's face outwards turns it.
A toggle lever turns about a horizontal axis at the plate: lifting its top turns it up.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    ObjectDescription,
    ObjectGenerator,
    Part,
    Primitive,
    box_face_rect,
    revolute_part,
)
from lerobot_scvla.sim.objects.common import describe, face_part, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds

_FRONT = (1.0, 0.0, 0.0)
_UP = (0.0, 0.0, 1.0)


class SwitchGenerator(ObjectGenerator):
    """Wall switches: 1–3 gangs, rockers or toggles, plate size and thickness, colours."""

    category = "Switch"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        gangs = int(rng.integers(1, 4))
        kind = "rocker" if rng.random() < 0.65 else "toggle"
        plate_colour = plastic(rng)
        key_colour = plate_colour if rng.random() < 0.6 else shade(plate_colour, 0.75)
        pt = float(rng.uniform(0.006, 0.012))
        ph = float(rng.uniform(0.075, 0.12))
        pitch = float(rng.uniform(0.032, 0.045))
        pw = float(rng.uniform(0.07, 0.09)) + (gangs - 1) * pitch
        base: list[Primitive] = [box_from_bounds((-pt, -pw / 2, 0.0), (0.0, pw / 2, ph), plate_colour)]
        parts: list[Part] = []
        zc = ph / 2
        for k in range(gangs):
            yc = (k - (gangs - 1) / 2) * pitch
            if kind == "rocker":
                rw = float(rng.uniform(0.6, 0.8)) * pitch
                rh = float(rng.uniform(0.4, 0.6)) * ph
                rt = float(rng.uniform(0.006, 0.012))
                rocker = box_from_bounds(
                    (0.0, yc - rw / 2, zc - rh / 2), (rt, yc + rw / 2, zc + rh / 2), key_colour
                )
                base += _bezel(yc, zc, rw, rh, shade(plate_colour, 0.85))
                pull = face_part(rocker, _FRONT, 2, zc, zc + rh / 2)
                part = revolute_part(
                    f"rocker_{k}",
                    "switch",
                    [rocker],
                    [pull],
                    _FRONT,
                    (rt, yc, zc),
                    (0.0, 0.0, 1.0),
                    float(rng.uniform(0.3, 0.5)),
                    float(rng.uniform(0.2, 0.35)) * rh / 2,
                )
            else:
                ll = float(rng.uniform(0.016, 0.026))
                lw = float(rng.uniform(0.008, 0.012))
                lt = float(rng.uniform(0.006, 0.009))
                base.append(
                    box_from_bounds(
                        (0.0, yc - 0.008, zc - 0.012), (0.003, yc + 0.008, zc + 0.012), shade(key_colour, 0.8)
                    )
                )
                lever = box_from_bounds(
                    (0.003, yc - lw / 2, zc - lt / 2), (0.003 + ll, yc + lw / 2, zc + lt / 2), key_colour
                )
                part = revolute_part(
                    f"toggle_{k}",
                    "switch",
                    [lever],
                    [box_face_rect(lever, _UP)],
                    _UP,
                    (0.003, yc, zc + lt / 2),
                    (1.0, 0.0, 0.0),
                    float(rng.uniform(0.5, 1.0)),
                    float(rng.uniform(0.15, 0.3)) * ll,
                )
            parts.append(with_verb(part, "turn"))
        return describe(self.category, shape_id, base, parts, {"gangs": gangs, "kind": kind})


def _bezel(yc: float, zc: float, rw: float, rh: float, colour) -> list[Primitive]:
    """A thin frame around a rocker's opening (four strips, clear of the rocker)."""
    b, t = 0.003, 0.0012
    y0, y1, z0, z1 = yc - rw / 2, yc + rw / 2, zc - rh / 2, zc + rh / 2
    return [
        box_from_bounds((0.0, y0 - b, z0 - b), (t, y0, z1 + b), colour),
        box_from_bounds((0.0, y1, z0 - b), (t, y1 + b, z1 + b), colour),
        box_from_bounds((0.0, y0, z0 - b), (t, y1, z0), colour),
        box_from_bounds((0.0, y0, z1), (t, y1, z1 + b), colour),
    ]
