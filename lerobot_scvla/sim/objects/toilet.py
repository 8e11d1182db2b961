"""Toilet: a seat and a lid, each hinged at the back of the bowl (revolute, horizontal axis)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.sim.objects.base import (
    Cylinder,
    ObjectDescription,
    ObjectGenerator,
    Part,
    Primitive,
    box_face_rect,
)
from lerobot_scvla.sim.objects.common import describe, face_part, plastic, shade, with_verb
from lerobot_scvla.sim.objects.parts import box_from_bounds, make_top_lid

_UP = (0.0, 0.0, 1.0)


class ToiletGenerator(ObjectGenerator):
    """Toilets: round or square bowls, a cistern or not, lid or seat only, seat lip, colours.

    The lid is shorter than the seat by a lip at the front, as on real seats, so the seat can be lifted from
    that lip while the lid is down.
    """

    category = "Toilet"

    def generate(self, shape_id: int, rng: np.random.Generator) -> ObjectDescription:
        """See :class:`ObjectGenerator`."""
        ceramic = (0.93, 0.93, 0.92) if rng.random() < 0.8 else plastic(rng)
        seat_colour = ceramic if rng.random() < 0.6 else plastic(rng)
        lid_colour = seat_colour if rng.random() < 0.8 else plastic(rng)
        rb = float(rng.uniform(0.17, 0.21))
        zb = float(rng.uniform(0.36, 0.42))
        xc = 0.0
        round_bowl = rng.random() < 0.6
        x_back = xc - rb - float(rng.uniform(0.05, 0.12))
        base: list[Primitive] = []
        if round_bowl:
            base.append(Cylinder((xc, 0.0, zb - 0.11), rb, 0.11, 2, ceramic))
        else:
            base.append(box_from_bounds((xc - rb, -rb, zb - 0.22), (xc + rb, rb, zb), ceramic))
        base.append(box_from_bounds((x_back, -0.7 * rb, zb - 0.22), (xc, 0.7 * rb, zb), ceramic))
        base.append(box_from_bounds((x_back, -0.5 * rb, 0.0), (xc + 0.5 * rb, 0.5 * rb, zb - 0.22), ceramic))
        tank = rng.random() < 0.7
        if tank:
            tw = float(rng.uniform(0.34, 0.46))
            th = float(rng.uniform(0.3, 0.42))
            tx0 = x_back - float(rng.uniform(0.14, 0.2))
            base.append(box_from_bounds((tx0, -tw / 2, zb - 0.05), (x_back, tw / 2, zb + th), ceramic))
            base.append(
                box_from_bounds(
                    (tx0 - 0.01, -tw / 2 - 0.01, zb + th),
                    (x_back + 0.01, tw / 2 + 0.01, zb + th + 0.025),
                    shade(ceramic, 0.97),
                )
            )
            base.append(
                box_from_bounds(
                    (tx0 + 0.03, tw / 2 - 0.1, zb + th + 0.025),
                    (tx0 + 0.08, tw / 2 - 0.05, zb + th + 0.035),
                    (0.75, 0.75, 0.78),
                )
            )
        # The seat: a ring of four bars on the bowl, hinged at the back.
        xh = x_back + 0.02
        xf = xc + rb + float(rng.uniform(0.0, 0.02))
        ws = 2 * rb * float(rng.uniform(0.92, 1.02))
        rw = float(rng.uniform(0.05, 0.07))
        ts = float(rng.uniform(0.015, 0.025))
        z1 = zb + ts
        front_bar = box_from_bounds((xf - rw, -ws / 2, zb), (xf, ws / 2, z1), seat_colour)
        bars = [
            front_bar,
            box_from_bounds((xh, -ws / 2, zb), (xh + rw, ws / 2, z1), seat_colour),
            box_from_bounds((xh + rw, -ws / 2, zb), (xf - rw, -ws / 2 + rw, z1), seat_colour),
            box_from_bounds((xh + rw, ws / 2 - rw, zb), (xf - rw, ws / 2, z1), seat_colour),
        ]
        has_lid = rng.random() < 0.8
        lip = float(rng.uniform(0.035, 0.05))
        seat_len = xf - xh
        lever_s = float(rng.uniform(0.15, 0.3)) * seat_len
        limit = float(rng.uniform(1.5, 1.9))
        if has_lid:
            tops = [face_part(front_bar, _UP, 0, xf - lip, xf)]
        else:
            tops = [box_face_rect(b, _UP) for b in bars]
        seat = make_top_lid(
            "seat_0", bars[0], bars[1:], [], xh, z1, limit, lever_s, noun="seat", top_rects=tops
        )
        parts: list[Part] = [with_verb(seat, "lift")]
        if has_lid:
            tl = float(rng.uniform(0.012, 0.02))
            lid = box_from_bounds((xh, -ws / 2 + 0.004, z1), (xf - lip, ws / 2 - 0.004, z1 + tl), lid_colour)
            lever_l = float(rng.uniform(0.15, 0.3)) * (xf - lip - xh)
            parts.insert(
                0, make_top_lid("lid_0", lid, [], [], xh, z1 + tl, float(rng.uniform(1.5, 1.9)), lever_l)
            )
        return describe(
            self.category,
            shape_id,
            base,
            parts,
            {"round": int(round_bowl), "tank": int(tank), "lid": int(has_lid)},
        )
