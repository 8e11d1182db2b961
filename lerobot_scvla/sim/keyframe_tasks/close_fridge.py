"""``close_fridge``: a cabinet's door, hinged on a vertical axis, starts open; the gripper pushes it shut.

The cabinet (a carcass of :func:`lerobot_scvla.sim.objects.parts.carcass`, open at local ``+x``, bottom at
``z = 0``) is fixed; its door, a slab just in front of the opening, turns about a vertical hinge along one
front edge (the side is seeded). The door's joint opens towards positive angles (0 = shut, the free edge
swinging out of the front) and starts :data:`START_RANGE` open. Gravity has no torque about a vertical axis,
so the hinge's dry friction :data:`DOOR_FRICTION` (and a little viscous damping) is what keeps the door where
it is left and stops it when the push stops. No grasp is needed. Success: the door's angle is below
:data:`CLOSED_THRESHOLD`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.keyframe_tasks.base import HingedPanel, KeyframeTask, to_world
from lerobot_scvla.sim.keyframe_tasks.physics import (
    TASK_GROUPS,
    add_boxes,
    add_coulomb_friction,
    joint_frame,
    pose_matrix,
    yaw_quat,
)
from lerobot_scvla.sim.objects.parts import box_from_bounds, carcass

CLOSED_THRESHOLD = 0.2
"""Success: the door is closer than this to shut (rad, about 11 degrees)."""

START_RANGE = (1.0, 1.5)
"""The door's starting angle (rad): well open, short of square to the front."""

DOOR_LIMIT = 2.0
"""The door's upper joint limit (rad)."""

DOOR_FRICTION = 0.5
"""The hinge's dry friction (N·m): a bump or a light touch does not swing the door."""

HINGE_DAMPING = 0.5
"""The hinge's viscous damping (N·m·s/rad)."""

DENSITY = 300.0
"""Density of the cabinet and the door (kg/m^3)."""

DOOR_THICKNESS = 0.02
"""The door slab's thickness (m)."""

_PANEL = 0.012
_GAP = 0.002
_COLOUR = (0.9, 0.9, 0.92)


@dataclass(frozen=True)
class DoorGeometry(HingedPanel):
    """The ground truth a demonstrator needs (world frame).

    The door's own frame: ``x`` from the hinge to the free edge, ``z`` the outer face's normal (out of the
    cabinet's front when shut), ``y = z × x`` (vertical, against the hinge axis).

    Attributes:
        base_matrix: the cabinet's ``(4, 4)`` world pose (front = local ``+x``).
        hinge_point: the hinge line's point at half the cabinet's height, on the door's inner face (world).
        hinge_axis: the hinge's unit axis (world, vertical); the door opens by a positive rotation about it.
        shut_rotation: the door frame's ``(3, 3)`` world rotation when shut.
        door_width: the door's extent from the hinge to its free edge (m).
        door_height: the door's vertical extent (m).
        door_thickness: the slab's thickness (m).
        top_height: the cabinet's top (world z, m); free moves pass above it.
        start_angle: the door's starting angle (rad).
    """

    base_matrix: NDArray[np.float64]
    hinge_point: NDArray[np.float64]
    hinge_axis: NDArray[np.float64]
    shut_rotation: NDArray[np.float64]
    door_width: float
    door_height: float
    door_thickness: float
    top_height: float
    start_angle: float

    @property
    def rest_rotation(self) -> NDArray[np.float64]:
        """The shut door's frame (see the class)."""
        return self.shut_rotation

    @property
    def panel_thickness(self) -> float:
        """The door's thickness."""
        return self.door_thickness


class CloseFridgeTask(KeyframeTask):
    """A built ``close_fridge`` task (see the module).

    Args:
        scene: the scene.
        articulation: the cabinet (root) and the door (link 1).
        seed: the seed.
        geometry: its ground truth.
    """

    name = "close_fridge"

    geometry: DoorGeometry

    def success(self) -> bool:
        """The door is within :data:`CLOSED_THRESHOLD` of shut."""
        return self.joint_value < CLOSED_THRESHOLD


def build(scene: Any, seed: int) -> CloseFridgeTask:
    """Builds a seeded ``close_fridge`` task in ``scene``.

    Size (width, depth, height), the hinge's side, placement (x, y in front of the gripper's start, facing it)
    and yaw come from ``numpy.random.default_rng(seed)``, and so does the door's starting angle.
    """
    import sapien

    rng = np.random.default_rng(seed)
    width, depth = float(rng.uniform(0.22, 0.3)), float(rng.uniform(0.2, 0.28))
    height = float(rng.uniform(0.26, 0.36))
    side = 1.0 if rng.random() < 0.5 else -1.0  # +1: hinge on the -y edge, the door spans towards +y
    position = np.array([rng.uniform(0.32, 0.42), rng.uniform(-0.1, 0.1), 0.0])
    yaw = float(np.pi + rng.uniform(-np.pi / 4, np.pi / 4))
    start = float(rng.uniform(*START_RANGE))
    ab = scene.create_articulation_builder()
    ab.set_initial_pose(sapien.Pose(position, yaw_quat(yaw)))
    root = ab.create_link_builder()
    root.set_name("fridge")
    root.collision_groups = list(TASK_GROUPS)
    panels, _ = carcass(width, depth, height, _PANEL, _COLOUR, [1.0], [[1.0]])
    add_boxes(root, panels, DENSITY)
    front = depth / 2 + _GAP
    hinge = np.array([front, -side * width / 2, height / 2])
    door = ab.create_link_builder(root)
    door.set_name("door")
    door.set_joint_name("door")
    door.collision_groups = list(TASK_GROUPS)
    slab = box_from_bounds((front, -width / 2, _GAP), (front + DOOR_THICKNESS, width / 2, height), _COLOUR)
    add_boxes(door, [slab], DENSITY)
    frame = joint_frame(hinge, (0.0, 0.0, -side))
    door.set_joint_properties("revolute", [[0.0, DOOR_LIMIT]], frame, frame, damping=HINGE_DAMPING)
    art = ab.build(fix_root_link=True)
    art.set_name("close_fridge")
    art.set_qpos(np.array([start], dtype=np.float32))
    add_coulomb_friction(art.get_active_joints()[0], DOOR_FRICTION)
    m = pose_matrix(art.get_root_pose())
    geometry = DoorGeometry(
        base_matrix=m,
        hinge_point=to_world(m, hinge),
        hinge_axis=m[:3, :3] @ np.array([0.0, 0.0, -side]),
        shut_rotation=m[:3, :3] @ np.array([[0.0, 0.0, 1.0], [side, 0.0, 0.0], [0.0, side, 0.0]]),
        door_width=width,
        door_height=height - _GAP,
        door_thickness=DOOR_THICKNESS,
        top_height=float(m[2, 3] + height),
        start_angle=start,
    )
    return CloseFridgeTask(scene, art, seed, geometry)


__all__ = [
    "CLOSED_THRESHOLD",
    "DENSITY",
    "DOOR_FRICTION",
    "DOOR_LIMIT",
    "DOOR_THICKNESS",
    "HINGE_DAMPING",
    "START_RANGE",
    "CloseFridgeTask",
    "DoorGeometry",
    "build",
]
