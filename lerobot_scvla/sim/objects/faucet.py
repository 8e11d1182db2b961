"""Faucet: a single-lever mixer whose lever lifts about a horizontal axis at its root (revolute).

A faucet's handles also swivel about the vertical axis (mixing) and cross handles turn about their own
axes; a pull along the gripper's z-axis works the lever's lift: pulling up on the lever turns the water on.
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
from lerobot_scvla.sim.objects.common import describe, metal, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds

_UP = (0.0, 0.0, 1.0)


class FaucetGenerator(ObjectGenerator):
    """Faucets: round or square plate and body, straight or gooseneck spout, lever pointing front or back."""

    category = "Faucet"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        finish = metal(rng)
        lever_colour = finish if rng.random() < 0.8 else (0.9, 0.9, 0.9)
        square = rng.random() < 0.35
        rp = float(rng.uniform(0.035, 0.055))
        tp = float(rng.uniform(0.006, 0.012))
        rc = float(rng.uniform(0.022, 0.032))
        hc = float(rng.uniform(0.08, 0.16))
        base: list[Primitive] = []
        if square:
            base.append(box_from_bounds((-rp, -rp, 0.0), (rp, rp, tp), finish))
            base.append(box_from_bounds((-rc, -rc, tp), (rc, rc, tp + hc), finish))
        else:
            base.append(Cylinder((0.0, 0.0, tp / 2), rp, tp / 2, 2, finish))
            base.append(Cylinder((0.0, 0.0, tp + hc / 2), rc, hc / 2, 2, finish))
        zt = tp + hc
        goose = rng.random() < 0.35
        sl = float(rng.uniform(0.08, 0.16))
        st = float(rng.uniform(0.018, 0.026))
        if goose:  # a riser at the front of the body, up, forward, down
            rise = float(rng.uniform(0.08, 0.15))
            xa = rc - st
            base += [
                box_from_bounds((xa, -st / 2, zt - 0.02), (rc, st / 2, zt + rise), finish),
                box_from_bounds((xa, -st / 2, zt + rise), (rc + sl, st / 2, zt + rise + st), finish),
                box_from_bounds(
                    (rc + sl - st, -st / 2, zt + rise - 0.04), (rc + sl, st / 2, zt + rise), finish
                ),
            ]
        else:
            zs = tp + float(rng.uniform(0.45, 0.7)) * hc
            base.append(box_from_bounds((0.0, -st / 2, zs - st), (rc + sl, st / 2, zs), finish))
            base.append(
                box_from_bounds(
                    (rc + sl - st, -st / 2, zs - st - 0.012), (rc + sl, st / 2, zs - st), shade(finish, 0.8)
                )
            )
        cap_h = float(rng.uniform(0.008, 0.016))
        base.append(Cylinder((0.0, 0.0, zt + cap_h / 2), 0.8 * rc, cap_h / 2, 2, shade(finish, 0.92)))
        # A gooseneck's lever points back, behind the riser; otherwise forward or back.
        forward = not goose and rng.random() < 0.5
        ll = float(rng.uniform(0.06, 0.11))
        lw = float(rng.uniform(0.016, 0.024))
        lt = float(rng.uniform(0.008, 0.012))
        z0 = zt + cap_h
        if forward:
            xr = -0.6 * rc
            lever = box_from_bounds((xr, -lw / 2, z0), (xr + ll, lw / 2, z0 + lt), lever_colour)
            origin, free = (xr, 0.0, z0 + lt), (1.0, 0.0, 0.0)
        else:
            xr = (rc - st - 0.002) if goose else 0.6 * rc
            lever = box_from_bounds((xr - ll, -lw / 2, z0), (xr, lw / 2, z0 + lt), lever_colour)
            origin, free = (xr, 0.0, z0 + lt), (-1.0, 0.0, 0.0)
        limit = float(rng.uniform(0.35, 0.7))
        lever_min = float(rng.uniform(0.15, 0.3)) * ll
        part = revolute_part(
            "lever_0", "lever", [lever], [box_face_rect(lever, _UP)], _UP, origin, free, limit, lever_min
        )
        return describe(
            self.category,
            shape_id,
            base,
            [with_verb(part, "lift")],
            {
                "square": int(square),
                "spout": "goose" if goose else "straight",
                "lever": "front" if forward else "back",
            },
        )
