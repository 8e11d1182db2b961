"""``take_usb_out``: a USB stick sits in a computer's port; the gripper grasps it and pulls it out.

The "computer" is a fixed tower (bottom at ``z = 0``, its front face at local ``+x``) with a port on its front
face. The stick (its connector inside the port, its body sticking out) slides on a prismatic joint along the
port's axis (local ``+x``): ``0`` is fully in, :data:`STICK_LIMIT` the end of its travel. The joint has dry
friction :data:`STICK_FRICTION` (a force-capped velocity drive, see
:func:`~.physics.add_coulomb_friction`) and viscous damping, so the stick stays
in when untouched and when bumped, and comes out only under a sustained pull along the axis: a squeeze between
the gripper's pads (``2 * PAD_FRICTION * FINGER_FORCE``, tens of newtons) is far above it. Success: the stick
is out by more than :data:`OUT_THRESHOLD`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask, to_world
from lerobot_scvla.sim.keyframe_tasks.physics import (
    TASK_GROUPS,
    add_boxes,
    add_coulomb_friction,
    joint_frame,
    pose_matrix,
    yaw_quat,
)
from lerobot_scvla.sim.objects.parts import box_from_bounds

OUT_THRESHOLD = 0.05
"""Success: the stick is pulled out by more than this (m)."""

STICK_LIMIT = 0.07
"""The stick joint's travel (m), a bit beyond :data:`OUT_THRESHOLD`."""

STICK_FRICTION = 3.0
"""Dry friction of the stick in its port (N): a light bump or its weight never moves it."""

STICK_DAMPING = 2.0
"""Viscous damping of the stick joint (N·s/m)."""

STICK_DENSITY = 1200.0
"""Density of the stick (kg/m^3)."""

CONNECTOR_DEPTH = 0.012
"""How deep the stick's connector sits inside the port when fully in (m)."""

_TOWER_DENSITY = 300.0
_BODY = (0.15, 0.15, 0.17)
_STICK = (0.1, 0.2, 0.6)
_METAL = (0.8, 0.8, 0.82)


@dataclass(frozen=True)
class PortGeometry:
    """The ground truth a demonstrator needs (world frame).

    Attributes:
        base_matrix: the computer's ``(4, 4)`` world pose (front face = local ``+x``).
        port_point: the port's centre on the front face (world).
        axis: the port's unit axis, pointing out of the computer (world); the stick comes out along it.
        width_axis: the unit horizontal axis across the stick (world).
        stick_length: how far the stick's body sticks out of the face when fully in (m).
        stick_width: the stick's extent along ``width_axis`` (m).
        stick_thickness: its vertical extent (m).
        top_height: the computer's top (world z, m); free moves pass above it.
    """

    base_matrix: NDArray[np.float64]
    port_point: NDArray[np.float64]
    axis: NDArray[np.float64]
    width_axis: NDArray[np.float64]
    stick_length: float
    stick_width: float
    stick_thickness: float
    top_height: float

    def stick_centre(self, travel: float = 0.0) -> NDArray[np.float64]:
        """The centre of the stick's outside body when it is out by ``travel`` (world)."""
        return self.port_point + (travel + self.stick_length / 2) * self.axis


class TakeUsbOutTask(KeyframeTask):
    """A built ``take_usb_out`` task (see the module).

    Args:
        scene: the scene.
        articulation: the computer (root) and the stick (link 1).
        seed: the seed.
        geometry: its ground truth.
    """

    name = "take_usb_out"

    geometry: PortGeometry

    def success(self) -> bool:
        """The stick is out by more than :data:`OUT_THRESHOLD`."""
        return self.joint_value > OUT_THRESHOLD


def build(scene: Any, seed: int) -> TakeUsbOutTask:
    """Builds a seeded ``take_usb_out`` task in ``scene``.

    The tower's size, the port's height and lateral place, the stick's size, and the tower's placement and
    yaw come from ``numpy.random.default_rng(seed)``.
    """
    import sapien

    rng = np.random.default_rng(seed)
    depth, width = float(rng.uniform(0.18, 0.3)), float(rng.uniform(0.12, 0.2))
    height = float(rng.uniform(0.25, 0.38))
    port_z = float(rng.uniform(0.08, height - 0.06))
    port_y = float(rng.uniform(-0.3, 0.3) * width)
    length = float(rng.uniform(0.034, 0.04))
    stick_w, stick_t = float(rng.uniform(0.015, 0.021)), float(rng.uniform(0.007, 0.009))
    position = np.array([rng.uniform(0.15, 0.3), rng.uniform(-0.15, 0.15), 0.0])
    yaw = float(rng.uniform(-np.pi / 2, np.pi / 2))
    ab = scene.create_articulation_builder()
    ab.set_initial_pose(sapien.Pose(position, yaw_quat(yaw)))
    root = ab.create_link_builder()
    root.set_name("computer")
    root.collision_groups = list(TASK_GROUPS)
    front = depth / 2
    tower = box_from_bounds((-front, -width / 2, 0.0), (front, width / 2, height), _BODY)
    add_boxes(root, [tower], _TOWER_DENSITY)
    stick = ab.create_link_builder(root)
    stick.set_name("usb_stick")
    stick.set_joint_name("usb_stick")
    stick.collision_groups = list(TASK_GROUPS)
    lo, hi = (port_y - stick_w / 2, port_z - stick_t / 2), (port_y + stick_w / 2, port_z + stick_t / 2)
    connector = box_from_bounds(
        (front - CONNECTOR_DEPTH, port_y - 0.006, port_z - 0.0023),
        (front, port_y + 0.006, port_z + 0.0023),
        _METAL,
    )
    body = box_from_bounds((front, lo[0], lo[1]), (front + length, hi[0], hi[1]), _STICK)
    add_boxes(stick, [connector, body], STICK_DENSITY)
    frame = joint_frame((front, port_y, port_z), (1.0, 0.0, 0.0))
    stick.set_joint_properties("prismatic", [[0.0, STICK_LIMIT]], frame, frame, damping=STICK_DAMPING)
    art = ab.build(fix_root_link=True)
    art.set_name("take_usb_out")
    art.set_qpos(np.zeros(1, dtype=np.float32))
    add_coulomb_friction(art.get_active_joints()[0], STICK_FRICTION)
    m = pose_matrix(art.get_root_pose())
    geometry = PortGeometry(
        base_matrix=m,
        port_point=to_world(m, np.array([front, port_y, port_z])),
        axis=m[:3, 0].copy(),
        width_axis=m[:3, 1].copy(),
        stick_length=length,
        stick_width=stick_w,
        stick_thickness=stick_t,
        top_height=float(m[2, 3] + height),
    )
    return TakeUsbOutTask(scene, art, seed, geometry)


__all__ = [
    "CONNECTOR_DEPTH",
    "OUT_THRESHOLD",
    "STICK_DAMPING",
    "STICK_DENSITY",
    "STICK_FRICTION",
    "STICK_LIMIT",
    "PortGeometry",
    "TakeUsbOutTask",
    "build",
]
