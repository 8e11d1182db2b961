"""``toilet_seat_down``: a toilet's seat starts up, near vertical; the gripper pushes it over and down.

The toilet (fixed; bottom at ``z = 0``, front at local ``+x``) is a bowl (an open-topped
:func:`~lerobot_scvla.sim.objects.box.hollow_box`) with a tank behind it. The seat, a slab on the bowl's rim,
turns about a horizontal hinge along the bowl's back top edge: 0 is down, positive angles lift it, and it
starts :data:`START_RANGE` up, around upright. Its upper limit :data:`SEAT_LIMIT`, a little past upright,
stands for the tank it would lean on. The hinge's dry friction is :data:`FRICTION_MARGIN` (well below 1) times
the gravity torque of a level seat, plus :data:`FRICTION_FLOOR`: near upright the seat's weight has almost no
lever, so it stays up where it is (measured: from 1.15 rad up it moves < 1e-3 rad in 2 s); pushed down past
its tipping point (measured: from 0.75 rad down) its weight beats the friction and it falls shut by itself,
slowed by the hinge's viscous damping (in between it creeps). Success: the seat's angle is below
:data:`DOWN_THRESHOLD`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask, to_world
from lerobot_scvla.sim.keyframe_tasks.close_box import BoxGeometry
from lerobot_scvla.sim.keyframe_tasks.physics import (
    TASK_GROUPS,
    add_boxes,
    add_coulomb_friction,
    joint_frame,
    pose_matrix,
    yaw_quat,
)
from lerobot_scvla.sim.objects.box import hollow_box
from lerobot_scvla.sim.objects.parts import box_from_bounds

DOWN_THRESHOLD = 0.2
"""Success: the seat is closer than this to down (rad, about 11 degrees)."""

START_RANGE = (1.4, 1.6)
"""The seat's starting angle (rad): around upright (pi/2)."""

SEAT_LIMIT = 1.75
"""The seat's upper joint limit (rad): leaning back on the tank."""

DENSITY = 500.0
"""Density of the toilet and the seat (kg/m^3)."""

FRICTION_MARGIN = 0.25
"""The hinge's dry friction, as a multiple of the level seat's gravity torque: well below 1, so a tipped seat
falls."""

FRICTION_FLOOR = 0.02
"""Added to the hinge friction (N·m)."""

HINGE_DAMPING = 0.1
"""The hinge's viscous damping (N·m·s/rad)."""

SEAT_THICKNESS = 0.015
"""The seat slab's thickness (m)."""

_GRAVITY = 9.81
_WALL = 0.012
_OVERHANG = 0.008
_TANK_GAP = SEAT_THICKNESS + 0.01
_CERAMIC = (0.93, 0.93, 0.92)


@dataclass(frozen=True)
class SeatGeometry(BoxGeometry):
    """The seat's ground truth: a :class:`~.close_box.BoxGeometry` whose box is the bowl, its lid the seat.

    ``height`` is the bowl's rim height above the toilet's bottom.
    """


class ToiletSeatDownTask(KeyframeTask):
    """A built ``toilet_seat_down`` task (see the module).

    Args:
        scene: the scene.
        articulation: the toilet (root) and the seat (link 1).
        seed: the seed.
        geometry: its ground truth.
    """

    name = "toilet_seat_down"

    geometry: SeatGeometry

    def success(self) -> bool:
        """The seat is within :data:`DOWN_THRESHOLD` of down."""
        return self.joint_value < DOWN_THRESHOLD


def build(scene: Any, seed: int) -> ToiletSeatDownTask:
    """Builds a seeded ``toilet_seat_down`` task in ``scene``.

    The bowl's size, the tank's size, placement (x, y on the ground in front of the gripper's start, the tank
    towards it) and yaw come from ``numpy.random.default_rng(seed)``, and so does the seat's starting angle.
    """
    import sapien

    rng = np.random.default_rng(seed)
    width, depth = float(rng.uniform(0.16, 0.22)), float(rng.uniform(0.18, 0.24))
    height = float(rng.uniform(0.1, 0.16))
    tank_depth, tank_rise = float(rng.uniform(0.06, 0.09)), float(rng.uniform(0.03, 0.06))
    position = np.array([rng.uniform(0.3, 0.4), rng.uniform(-0.1, 0.1), 0.0])
    yaw = float(rng.uniform(-np.pi / 6, np.pi / 6))
    start = float(rng.uniform(*START_RANGE))
    ab = scene.create_articulation_builder()
    ab.set_initial_pose(sapien.Pose(position, yaw_quat(yaw)))
    root = ab.create_link_builder()
    root.set_name("toilet")
    root.collision_groups = list(TASK_GROUPS)
    hinge_x = -depth / 2 - _OVERHANG
    tank_x = hinge_x - _TANK_GAP
    tank = box_from_bounds(
        (tank_x - tank_depth, -0.45 * width, 0.0), (tank_x, 0.45 * width, height + tank_rise), _CERAMIC
    )
    add_boxes(root, [*hollow_box(width, depth, height, _WALL, _CERAMIC), tank], DENSITY)
    length, seat_width = depth + 2 * _OVERHANG, width + 2 * _OVERHANG
    seat = ab.create_link_builder(root)
    seat.set_name("seat")
    seat.set_joint_name("seat")
    seat.collision_groups = list(TASK_GROUPS)
    slab = box_from_bounds(
        (hinge_x, -seat_width / 2, height),
        (hinge_x + length, seat_width / 2, height + SEAT_THICKNESS),
        _CERAMIC,
    )
    add_boxes(seat, [slab], DENSITY)
    frame = joint_frame((hinge_x, 0.0, height), (0.0, -1.0, 0.0))
    seat.set_joint_properties("revolute", [[0.0, SEAT_LIMIT]], frame, frame, damping=HINGE_DAMPING)
    art = ab.build(fix_root_link=True)
    art.set_name("toilet_seat_down")
    art.set_qpos(np.array([start], dtype=np.float32))
    mass = DENSITY * length * seat_width * SEAT_THICKNESS
    add_coulomb_friction(
        art.get_active_joints()[0], FRICTION_MARGIN * mass * _GRAVITY * length / 2 + FRICTION_FLOOR
    )
    m = pose_matrix(art.get_root_pose())
    geometry = SeatGeometry(
        base_matrix=m,
        hinge_point=to_world(m, np.array([hinge_x, 0.0, height])),
        hinge_axis=m[:3, :3] @ np.array([0.0, -1.0, 0.0]),
        lid_length=length,
        lid_width=seat_width,
        lid_thickness=SEAT_THICKNESS,
        height=height,
        start_angle=start,
    )
    return ToiletSeatDownTask(scene, art, seed, geometry)


__all__ = [
    "DENSITY",
    "DOWN_THRESHOLD",
    "FRICTION_FLOOR",
    "FRICTION_MARGIN",
    "HINGE_DAMPING",
    "SEAT_LIMIT",
    "SEAT_THICKNESS",
    "START_RANGE",
    "SeatGeometry",
    "ToiletSeatDownTask",
    "build",
]
