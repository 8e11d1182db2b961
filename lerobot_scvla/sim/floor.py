"""The floor under every object: a support plane the camera sees, so depth carries a background.

Without it "depth > 0" is the object's exact outline, a free segmentation that no real camera gives. The floor
is a horizontal plane just below the object's lowest point over every part's range of motion; its colour is
drawn per scene from ``key.action_rng("floor")``, a stream of its own, so the object, camera and lighting
draws are the ones the scene had before the floor existed.

Physics: the floor is a static body that stops the gripper's approach ray (a pose on the floor touches
nothing movable and fails, in the world and in :mod:`lerobot_scvla.sim.labels` alike); it does not collide
with the object's parts (their base is fixed; no part reaches :data:`FLOOR_GAP` below its lowest point).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.objects import OBJECT_RADIUS, ObjectDescription, Primitive
from lerobot_scvla.sim.objects.base import Colour

FLOOR_GAP = 0.005 * OBJECT_RADIUS
"""The floor lies this far below the object's lowest point."""
FLOOR_HALF_EXTENT = 40.0 * OBJECT_RADIUS
"""Half the floor's side: it fills the view behind the object at the lowest camera elevation."""
FLOOR_THICKNESS = 0.02 * OBJECT_RADIUS

_TONES: tuple[Colour, ...] = (
    (0.55, 0.42, 0.30),  # oak
    (0.36, 0.25, 0.17),  # walnut
    (0.62, 0.60, 0.56),  # concrete
    (0.40, 0.40, 0.42),  # slate
    (0.75, 0.72, 0.66),  # linoleum
    (0.30, 0.33, 0.36),  # carpet
    (0.68, 0.55, 0.42),  # cork
)
_MOTION_SAMPLES = 5


@dataclass(frozen=True)
class FloorSpec:
    """The floor of one scene (world frame).

    Attributes:
        height: the floor's top surface, world ``z``.
        colour: its RGB base colour.
    """

    height: float
    colour: Colour

    def ray_distance(self, origins: NDArray[np.floating], directions: NDArray[np.floating]) -> NDArray:
        """Distance along rays ``origins + s * directions`` (``(N, 3)``) to the floor slab (``inf``: a miss).

        The slab the world builds: top at ``height``, :data:`FLOOR_THICKNESS` thick, :data:`FLOOR_HALF_EXTENT`
        to each side; a ray from below meets its underside, one starting inside it is at distance 0.
        """
        d = np.atleast_2d(np.asarray(directions, dtype=np.float64))
        o = np.broadcast_to(np.asarray(origins, dtype=np.float64), d.shape)
        top, bottom = self.height, self.height - FLOOR_THICKNESS
        inside = (o[:, 2] <= top) & (o[:, 2] >= bottom)
        with np.errstate(divide="ignore", invalid="ignore"):
            face = np.where(o[:, 2] > top, top, bottom)
            s = np.where(inside, 0.0, (face - o[:, 2]) / d[:, 2])
        towards = inside | ((o[:, 2] > top) & (d[:, 2] < -1e-12)) | ((o[:, 2] < bottom) & (d[:, 2] > 1e-12))
        s = np.where(towards & (s >= 0.0), s, np.inf)
        xy = o[:, :2] + np.where(np.isfinite(s), s, 0.0)[:, None] * d[:, :2]
        return np.where(np.all(np.abs(xy) <= FLOOR_HALF_EXTENT, axis=1), s, np.inf)


def _lowest_z(prim: Primitive, rot: NDArray[np.float64], trans: NDArray[np.float64]) -> float:
    lo, hi = prim.aabb()
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    return float((corners @ rot.T + trans)[:, 2].min())


def lowest_point(obj: ObjectDescription) -> float:
    """The object's lowest ``z`` (object frame, which the world's yaw keeps) over every part's full range.

    Conservative: each primitive's axis-aligned box, posed at five joint values from closed to the limit.
    """
    eye, zero = np.eye(3), np.zeros(3)
    low = min(_lowest_z(p, eye, zero) for p in obj.base) if obj.base else np.inf
    for part in obj.parts:
        for q in np.linspace(0.0, part.joint.limit, _MOTION_SAMPLES):
            rot, trans = part.transform(float(q))
            low = min(low, *(_lowest_z(p, rot, trans) for p in part.shapes))
    return float(low)


def make_floor(key: SceneKey, obj: ObjectDescription) -> FloorSpec:
    """The floor of scene ``key`` holding ``obj``: :data:`FLOOR_GAP` below it, in a drawn tone."""
    rng = key.action_rng("floor")
    tone = np.asarray(_TONES[int(rng.integers(len(_TONES)))])
    colour = np.clip(tone * rng.uniform(0.85, 1.15) + rng.uniform(-0.03, 0.03, size=3), 0.0, 1.0)
    return FloorSpec(lowest_point(obj) - FLOOR_GAP, tuple(float(c) for c in colour))


__all__ = ["FLOOR_GAP", "FLOOR_HALF_EXTENT", "FLOOR_THICKNESS", "FloorSpec", "lowest_point", "make_floor"]
