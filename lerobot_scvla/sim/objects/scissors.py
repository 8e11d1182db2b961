"""Scissors: two blades crossing at a pivot; one half turns about the vertical pivot axis (revolute).

The scissors lie flat, blades along ``+y``, finger rings at ``-y``. The ``+x`` half (its ring, neck and
blade) opens by swinging its ring towards ``+x``: a suction pull on the outer (``+x``) face of that ring
opens the scissors.
"""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    box_face_rect,
    revolute_part,
)
from lerobot_scvla.sim.objects.common import bright, describe, metal, plastic
from lerobot_scvla.sim.objects.parts import box_from_bounds

_FRONT = (1.0, 0.0, 0.0)


def _ring(x0: float, x1: float, y0: float, y1: float, t: float, tz: float, colour) -> list[Primitive]:
    """A rectangular finger ring spanning ``x0..x1, y0..y1``, bar width ``t``; the outer (+x) bar first."""
    return [
        box_from_bounds((x1 - t, y0, 0.0), (x1, y1, tz), colour),
        box_from_bounds((x0, y0, 0.0), (x0 + t, y1, tz), colour),
        box_from_bounds((x0 + t, y0, 0.0), (x1 - t, y0 + t, tz), colour),
        box_from_bounds((x0 + t, y1 - t, 0.0), (x1 - t, y1, tz), colour),
    ]


class ScissorsGenerator(ObjectGenerator):
    """Scissors: blade length and width, ring sizes (symmetric or not), handle colour."""

    category = "Scissors"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        bl = float(rng.uniform(0.07, 0.13))
        bw = float(rng.uniform(0.012, 0.02))
        tb = float(rng.uniform(0.002, 0.003))
        tz = float(rng.uniform(0.01, 0.015))
        steel = metal(rng)
        handle = bright(rng) if rng.random() < 0.8 else plastic(rng)
        symmetric = rng.random() < 0.5
        rx = float(rng.uniform(0.024, 0.034))
        ry_b = float(rng.uniform(0.028, 0.045))
        ry_a = ry_b if symmetric else ry_b * float(rng.uniform(1.3, 1.7))
        rt = float(rng.uniform(0.006, 0.009))
        g = float(rng.uniform(0.002, 0.006))
        neck = float(rng.uniform(0.015, 0.03))
        pointed = rng.random() < 0.5
        tip = 0.5 if pointed else 0.9
        base: list[Primitive] = [
            box_from_bounds((-bw / 2, 0.0, 0.0), (bw / 2, 0.7 * bl, tb), steel),
            box_from_bounds((-tip * bw / 2, 0.7 * bl, 0.0), (tip * bw / 2, bl, tb), steel),
            box_from_bounds((-g / 2 - rx / 2 - 0.004, -neck, 0.0), (0.004, 0.0, tb), steel),
            *_ring(-g / 2 - rx, -g / 2, -neck - ry_a, -neck, rt, tz, handle),
        ]
        ring_b = _ring(g / 2, g / 2 + rx, -neck - ry_b, -neck, rt, tz, handle)
        xo = g / 2 + rx
        # The handle runs on to the screw, flush with the ring's outer face: that face pulls too (minus the
        # hinge strip), and its end by the screw is the strip a pull cannot turn.
        neck_b = box_from_bounds((-0.004, -neck, tb), (xo, 0.0, tz), handle)
        shapes: list[Primitive] = [
            *ring_b,
            neck_b,
            box_from_bounds((-bw / 2, 0.0, tb), (bw / 2, 0.7 * bl, 2 * tb), steel),
            box_from_bounds((-tip * bw / 2, 0.7 * bl, tb), (tip * bw / 2, bl, 2 * tb), steel),
            Cylinder((0.0, 0.0, 2 * tb + 0.0005), 0.004, 0.0005, 2, steel),  # the screw's head
        ]
        limit = float(rng.uniform(0.4, 0.9))
        lever = float(rng.uniform(0.15, 0.3)) * (neck + ry_b)
        part = revolute_part(
            "blade_0",
            "scissors",
            shapes,
            [box_face_rect(ring_b[0], _FRONT), box_face_rect(neck_b, _FRONT)],
            _FRONT,
            (xo, 0.0, tz / 2),
            (0.0, -1.0, 0.0),
            limit,
            lever,
        )
        return describe(
            self.category, shape_id, base, [part], {"symmetric": int(symmetric), "pointed": int(pointed)}
        )
