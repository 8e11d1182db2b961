"""``close_box``: a box whose hinged lid starts open; the gripper pushes it shut (no grasp).

The box (a hollow box of :func:`lerobot_scvla.sim.objects.box.hollow_box`, bottom at ``z = 0``, front at
local ``+x``) carries a lid hinged along its back top edge. The lid's joint opens towards positive angles
(0 = shut) and starts :data:`START_RANGE` open, past upright. The hinge has dry friction larger than the
lid's weight can overcome (:data:`FRICTION_MARGIN` times the gravity torque of a horizontal lid, plus
:data:`FRICTION_FLOOR`) and a little viscous damping, so the lid stays where it is when nothing touches it and
stops when the push stops. Success: the lid's angle is below :data:`CLOSED_THRESHOLD`.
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
from lerobot_scvla.sim.objects.box import hollow_box
from lerobot_scvla.sim.objects.parts import box_from_bounds

CLOSED_THRESHOLD = 0.2
"""Success: the lid is closer than this to shut (rad, about 11 degrees)."""

START_RANGE = (1.6, 2.0)
"""The lid's starting angle (rad): just past upright (pi/2) to well past it."""

LID_LIMIT = 2.3
"""The lid's upper joint limit (rad)."""

DENSITY = 300.0
"""Density of the box and lid (kg/m^3)."""

FRICTION_MARGIN = 2.0
"""The hinge's dry friction, as a multiple of the horizontal lid's gravity torque."""

FRICTION_FLOOR = 0.2
"""Added to the hinge friction (N·m), so a bump does not swing a light lid."""

HINGE_DAMPING = 0.5
"""The hinge's viscous damping (N·m·s/rad)."""

_GRAVITY = 9.81
_WALL = 0.01
_LID_THICKNESS = 0.015
_OVERHANG = 0.005
_COLOUR = (0.6, 0.45, 0.3)


@dataclass(frozen=True)
class BoxGeometry(HingedPanel):
    """The ground truth a demonstrator needs (world frame unless named local).

    Attributes:
        base_matrix: the box's ``(4, 4)`` world pose (front = local ``+x``, hinge at the back).
        hinge_point: a point on the hinge line, at the lid's bottom face (world).
        hinge_axis: the hinge's unit axis (world); the lid opens by a positive rotation about it.
        lid_length: the lid's extent from the hinge to its free edge (m).
        lid_width: the lid's extent along the hinge (m).
        lid_thickness: the lid slab's thickness (m).
        height: the box's wall height (m), the hinge's height above the bottom.
        start_angle: the lid's starting angle (rad).
    """

    base_matrix: NDArray[np.float64]
    hinge_point: NDArray[np.float64]
    hinge_axis: NDArray[np.float64]
    lid_length: float
    lid_width: float
    lid_thickness: float
    height: float
    start_angle: float

    @property
    def rest_rotation(self) -> NDArray[np.float64]:
        """The shut lid's frame (x from hinge to free edge, z up): the box's own rotation."""
        return self.base_matrix[:3, :3]

    @property
    def panel_thickness(self) -> float:
        """The lid's thickness."""
        return self.lid_thickness


class CloseBoxTask(KeyframeTask):
    """A built ``close_box`` task (see the module).

    Args:
        scene: the scene.
        articulation: the box (root) and the lid (link 1).
        seed: the seed.
        geometry: its ground truth.
    """

    name = "close_box"

    geometry: BoxGeometry

    def success(self) -> bool:
        """The lid is within :data:`CLOSED_THRESHOLD` of shut."""
        return self.joint_value < CLOSED_THRESHOLD


def build(scene: Any, seed: int) -> CloseBoxTask:
    """Builds a seeded ``close_box`` task in ``scene``.

    Size (width, depth, height), placement (x, y on the ground in front of the gripper's start) and yaw come
    from ``numpy.random.default_rng(seed)``, and so does the lid's starting angle.
    """
    import sapien

    rng = np.random.default_rng(seed)
    width, depth = float(rng.uniform(0.16, 0.28)), float(rng.uniform(0.16, 0.28))
    height = float(rng.uniform(0.08, 0.18))
    position = np.array([rng.uniform(0.2, 0.35), rng.uniform(-0.12, 0.12), 0.0])
    yaw = float(rng.uniform(-np.pi / 4, np.pi / 4))
    start = float(rng.uniform(*START_RANGE))
    ab = scene.create_articulation_builder()
    ab.set_initial_pose(sapien.Pose(position, yaw_quat(yaw)))
    root = ab.create_link_builder()
    root.set_name("box")
    root.collision_groups = list(TASK_GROUPS)
    add_boxes(root, hollow_box(width, depth, height, _WALL, _COLOUR), DENSITY)
    hinge_x = -depth / 2 - _OVERHANG
    length, lid_width = depth + 2 * _OVERHANG, width + 2 * _OVERHANG
    lid = ab.create_link_builder(root)
    lid.set_name("lid")
    lid.set_joint_name("lid")
    lid.collision_groups = list(TASK_GROUPS)
    slab = box_from_bounds(
        (hinge_x, -lid_width / 2, height), (hinge_x + length, lid_width / 2, height + _LID_THICKNESS), _COLOUR
    )
    add_boxes(lid, [slab], DENSITY)
    frame = joint_frame((hinge_x, 0.0, height), (0.0, -1.0, 0.0))
    lid.set_joint_properties("revolute", [[0.0, LID_LIMIT]], frame, frame, damping=HINGE_DAMPING)
    art = ab.build(fix_root_link=True)
    art.set_name("close_box")
    art.set_qpos(np.array([start], dtype=np.float32))
    mass = DENSITY * length * lid_width * _LID_THICKNESS
    add_coulomb_friction(
        art.get_active_joints()[0], FRICTION_MARGIN * mass * _GRAVITY * length / 2 + FRICTION_FLOOR
    )
    return CloseBoxTask(scene, art, seed, _geometry(art, hinge_x, height, length, lid_width, start))


def _geometry(
    art: Any, hinge_x: float, height: float, length: float, width: float, start: float
) -> BoxGeometry:
    m = pose_matrix(art.get_root_pose())
    return BoxGeometry(
        base_matrix=m,
        hinge_point=to_world(m, np.array([hinge_x, 0.0, height])),
        hinge_axis=m[:3, :3] @ np.array([0.0, -1.0, 0.0]),
        lid_length=length,
        lid_width=width,
        lid_thickness=_LID_THICKNESS,
        height=height,
        start_angle=start,
    )


__all__ = [
    "CLOSED_THRESHOLD",
    "DENSITY",
    "FRICTION_FLOOR",
    "FRICTION_MARGIN",
    "HINGE_DAMPING",
    "LID_LIMIT",
    "START_RANGE",
    "BoxGeometry",
    "CloseBoxTask",
    "build",
]
