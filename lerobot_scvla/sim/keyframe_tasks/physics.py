"""Small SAPIEN helpers of the keyframe tasks: collision groups, box collisions, Coulomb joint friction.

Every shape here is a collision box only: the keyframe tasks run physics-only scenes
(``sapien.Scene([sapien.physx.PhysxCpuSystem()])``) and add no visuals.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.sim.objects.base import Box
from lerobot_scvla.sim.rotations import axis_angle_matrix, frame_with_x, quat_from_matrix

GRIPPER_GROUPS = [1, 1, 2, 0]
"""The gripper's collision groups: it touches the task objects, never itself (shared ``g2`` bit)."""

TASK_GROUPS = [1, 1, 4, 0]
"""A task object's collision groups: it touches the gripper, never itself."""

FRICTION_DAMPING = 1.0e4
"""The velocity gain of a friction drive (N·s/m or N·m·s/rad): large, so motion below the limit is nil."""


def add_boxes(builder: Any, boxes: Iterable[Box], density: float, material: Any = None) -> None:
    """Adds every box as a collision box (no visual) to an actor or link builder."""
    import sapien

    for box in boxes:
        builder.add_box_collision(sapien.Pose(box.center), box.half_size, material=material, density=density)


def joint_frame(origin: ArrayLike, axis: ArrayLike) -> Any:
    """The SAPIEN joint frame at ``origin`` whose x axis (the joint axis) is ``axis``."""
    import sapien

    return sapien.Pose(np.asarray(origin, float), quat_from_matrix(frame_with_x(axis)))


def add_coulomb_friction(joint: Any, limit: float) -> None:
    """Gives ``joint`` dry friction: a velocity drive towards 0 whose force is capped at ``limit``.

    Below ``limit`` (N or N·m) the drive cancels any motion (static friction); above it the joint slides
    against a constant ``limit`` (kinetic friction). PhysX's own joint friction coefficient scales with the
    joint's constraint force and barely acts on a light part, so it is not used.
    """
    joint.set_drive_property(0.0, FRICTION_DAMPING, limit)
    joint.set_drive_velocity_target(0.0)


def yaw_quat(yaw: float) -> NDArray[np.float64]:
    """SAPIEN's ``(w, x, y, z)`` of a rotation by ``yaw`` about world z."""
    return quat_from_matrix(axis_angle_matrix(np.array([0.0, 0.0, 1.0]), yaw))


def pose_matrix(pose: Any) -> NDArray[np.float64]:
    """The ``(4, 4)`` homogeneous matrix of a ``sapien.Pose``."""
    return np.asarray(pose.to_transformation_matrix(), dtype=np.float64)


__all__ = [
    "FRICTION_DAMPING",
    "GRIPPER_GROUPS",
    "TASK_GROUPS",
    "add_boxes",
    "add_coulomb_friction",
    "joint_frame",
    "pose_matrix",
    "yaw_quat",
]
