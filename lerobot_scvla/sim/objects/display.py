"""Display: a monitor on a stand whose screen tilts about a horizontal axis (revolute)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Primitive,
    revolute_part,
)
from lerobot_scvla.sim.objects.common import describe, face_part, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds

_FRONT = (1.0, 0.0, 0.0)


class DisplayGenerator(ObjectGenerator):
    """Monitors: screen size and aspect, bezel, stand (disc / plate / legs), neck height, pivot height.

    The screen tilts back about a horizontal axis through the neck: pulling the upper part of its front
    towards the viewer turns its top forward (the real monitor's tilt joint).
    """

    category = "Display"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        width = float(rng.uniform(0.4, 0.8))
        aspect = float(rng.choice([9 / 16, 10 / 16, 3 / 4]))
        sh = width * aspect + 0.04
        st = float(rng.uniform(0.02, 0.05))
        casing = plastic(rng)
        dark = (0.03, 0.03, 0.04) if rng.random() < 0.7 else (0.08, 0.1, 0.16)
        foot = ("disc", "plate", "legs")[int(rng.integers(3))]
        lift = float(rng.uniform(0.08, 0.2))  # screen bottom above the desk
        neck_w = float(rng.uniform(0.04, 0.1))
        neck_d = float(rng.uniform(0.02, 0.04))
        fd = float(rng.uniform(0.14, 0.24))
        base: list[Primitive] = []
        xs0 = -st / 2.0  # screen back
        xs1 = st / 2.0  # screen front
        neck_x1 = xs0 - 0.002
        pivot_frac = float(rng.uniform(0.3, 0.5))
        z_pivot = lift + pivot_frac * sh
        if foot == "disc":
            base.append(Cylinder((xs0 - fd / 4, 0.0, 0.006), fd / 2, 0.006, 2, casing))
        elif foot == "plate":
            base.append(
                box_from_bounds((xs0 - 0.8 * fd, -0.5 * fd, 0.0), (xs0 + 0.2 * fd, 0.5 * fd, 0.012), casing)
            )
        else:
            for s in (-1.0, 1.0):
                base.append(
                    box_from_bounds(
                        (xs0 - 0.8 * fd, s * 0.35 * width - 0.02, 0.0),
                        (xs0 + 0.25 * fd, s * 0.35 * width + 0.02, 0.015),
                        casing,
                    )
                )
            base.append(
                box_from_bounds((neck_x1 - neck_d, -0.35 * width, 0.0), (neck_x1, 0.35 * width, 0.03), casing)
            )
        base.append(
            box_from_bounds(
                (neck_x1 - neck_d, -neck_w / 2, 0.0),
                (neck_x1, neck_w / 2, z_pivot + 0.03),
                shade(casing, 0.9),
            )
        )
        screen = box_from_bounds((xs0, -width / 2, lift), (xs1, width / 2, lift + sh), casing)
        b = float(rng.uniform(0.008, 0.025))
        panel = box_from_bounds(
            (xs1, -width / 2 + b, lift + b), (xs1 + 0.002, width / 2 - b, lift + sh - b), dark
        )
        limit = float(rng.uniform(0.3, 0.5))
        top = lift + sh
        pull = [face_part(screen, _FRONT, 2, z_pivot, top), face_part(panel, _FRONT, 2, z_pivot, top)]
        lever = float(rng.uniform(0.2, 0.35)) * (top - z_pivot)
        part = revolute_part(
            "screen_0",
            "screen",
            [screen, panel],
            pull,
            _FRONT,
            (xs1, 0.0, z_pivot),
            (0.0, 0.0, 1.0),
            limit,
            lever,
        )
        part = with_verb(part, "rotate")
        return describe(
            self.category,
            shape_id,
            base,
            [part],
            {"foot": foot, "aspect": round(aspect, 3), "tint": int(dark[2] > 0.1)},
        )
