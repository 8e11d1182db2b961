"""``unplug_charger``: a charger is plugged into a wall socket; the gripper grasps it and pulls it out.

The wall is a fixed vertical panel (bottom at ``z = 0``, its front face at local ``+x``) carrying a socket
plate. The charger, a block-shaped body whose two prongs sit in the socket, slides on a prismatic joint along
the socket's axis (local ``+x``, horizontal): ``0`` is plugged in, :data:`PLUG_LIMIT` the end of its travel.
The joint has dry friction :data:`PLUG_FRICTION` (a force-capped velocity drive, see
:func:`~.physics.add_coulomb_friction`) and viscous damping, so the charger stays in when untouched and comes
out only under a sustained pull along the axis. Unlike ``take_usb_out``'s stick, the body is bigger than a
finger's width in every direction, sticks straight out of a vertical wall and is grasped from the front, the
fingers closing on its top and bottom. Success: the charger is out by more than :data:`OUT_THRESHOLD`.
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

OUT_THRESHOLD = 0.04
"""Success: the charger is pulled out by more than this (m), its prongs well clear of the socket."""

PLUG_LIMIT = 0.08
"""The charger joint's travel (m)."""

PLUG_FRICTION = 4.5
"""Dry friction of the prongs in the socket (N)."""

PLUG_DAMPING = 2.0
"""Viscous damping of the charger joint (N·s/m)."""

PLUG_DENSITY = 1000.0
"""Density of the charger (kg/m^3)."""

PRONG_DEPTH = 0.016
"""How deep the prongs sit inside the socket when plugged in (m)."""

_WALL_THICKNESS = 0.03
_PLATE_THICKNESS = 0.006
_WALL_DENSITY = 500.0
_WALL = (0.85, 0.83, 0.78)
_PLATE = (0.95, 0.95, 0.95)
_BODY = (0.12, 0.12, 0.13)
_METAL = (0.8, 0.8, 0.82)


@dataclass(frozen=True)
class SocketGeometry:
    """The ground truth a demonstrator needs (world frame).

    Attributes:
        base_matrix: the wall's ``(4, 4)`` world pose (front face = local ``+x``).
        socket_point: the socket's centre on the plate's front face (world).
        axis: the socket's unit axis, horizontal, pointing out of the wall (world); the charger comes out
            along it.
        width_axis: the unit horizontal axis along the wall (world).
        body_depth: how far the charger's body sticks out of the plate when plugged in (m).
        body_width: the body's extent along ``width_axis`` (m).
        body_height: its vertical extent (m).
    """

    base_matrix: NDArray[np.float64]
    socket_point: NDArray[np.float64]
    axis: NDArray[np.float64]
    width_axis: NDArray[np.float64]
    body_depth: float
    body_width: float
    body_height: float

    def body_point(self, distance: float, travel: float = 0.0) -> NDArray[np.float64]:
        """The point on the body's centre line ``distance`` in front of its back face, out by ``travel``."""
        return self.socket_point + (travel + distance) * self.axis


class UnplugChargerTask(KeyframeTask):
    """A built ``unplug_charger`` task (see the module).

    Args:
        scene: the scene.
        articulation: the wall (root) and the charger (link 1).
        seed: the seed.
        geometry: its ground truth.
    """

    name = "unplug_charger"

    geometry: SocketGeometry

    def success(self) -> bool:
        """The charger is out by more than :data:`OUT_THRESHOLD`."""
        return self.joint_value > OUT_THRESHOLD


def build(scene: Any, seed: int) -> UnplugChargerTask:
    """Builds a seeded ``unplug_charger`` task in ``scene``.

    The wall's size, the socket's height and lateral place, the charger's size, and the wall's placement (in
    front of the gripper's start) and yaw (facing it) come from ``numpy.random.default_rng(seed)``.
    """
    import sapien

    rng = np.random.default_rng(seed)
    wall_w, wall_h = float(rng.uniform(0.28, 0.4)), float(rng.uniform(0.32, 0.42))
    socket_z = float(rng.uniform(0.1, 0.25))
    socket_y = float(rng.uniform(-0.25, 0.25) * wall_w)
    depth, width = float(rng.uniform(0.025, 0.035)), float(rng.uniform(0.035, 0.05))
    height = float(rng.uniform(0.03, 0.045))
    position = np.array([rng.uniform(0.32, 0.42), rng.uniform(-0.12, 0.12), 0.0])
    yaw = float(np.pi + rng.uniform(-np.pi / 4, np.pi / 4))
    ab = scene.create_articulation_builder()
    ab.set_initial_pose(sapien.Pose(position, yaw_quat(yaw)))
    root = ab.create_link_builder()
    root.set_name("wall")
    root.collision_groups = list(TASK_GROUPS)
    back = _WALL_THICKNESS / 2
    face = back + _PLATE_THICKNESS
    wall = box_from_bounds((-back, -wall_w / 2, 0.0), (back, wall_w / 2, wall_h), _WALL)
    plate = box_from_bounds(
        (back, socket_y - 0.04, socket_z - 0.045), (face, socket_y + 0.04, socket_z + 0.045), _PLATE
    )
    add_boxes(root, [wall, plate], _WALL_DENSITY)
    charger = ab.create_link_builder(root)
    charger.set_name("charger")
    charger.set_joint_name("charger")
    charger.collision_groups = list(TASK_GROUPS)
    prongs = [
        box_from_bounds(
            (face - PRONG_DEPTH, socket_y + dy - 0.001, socket_z - 0.003),
            (face, socket_y + dy + 0.001, socket_z + 0.003),
            _METAL,
        )
        for dy in (-0.009, 0.009)
    ]
    body = box_from_bounds(
        (face, socket_y - width / 2, socket_z - height / 2),
        (face + depth, socket_y + width / 2, socket_z + height / 2),
        _BODY,
    )
    add_boxes(charger, [*prongs, body], PLUG_DENSITY)
    frame = joint_frame((face, socket_y, socket_z), (1.0, 0.0, 0.0))
    charger.set_joint_properties("prismatic", [[0.0, PLUG_LIMIT]], frame, frame, damping=PLUG_DAMPING)
    art = ab.build(fix_root_link=True)
    art.set_name("unplug_charger")
    art.set_qpos(np.zeros(1, dtype=np.float32))
    add_coulomb_friction(art.get_active_joints()[0], PLUG_FRICTION)
    m = pose_matrix(art.get_root_pose())
    geometry = SocketGeometry(
        base_matrix=m,
        socket_point=to_world(m, np.array([face, socket_y, socket_z])),
        axis=m[:3, 0].copy(),
        width_axis=m[:3, 1].copy(),
        body_depth=depth,
        body_width=width,
        body_height=height,
    )
    return UnplugChargerTask(scene, art, seed, geometry)


__all__ = [
    "OUT_THRESHOLD",
    "PLUG_DAMPING",
    "PLUG_DENSITY",
    "PLUG_FRICTION",
    "PLUG_LIMIT",
    "PRONG_DEPTH",
    "SocketGeometry",
    "UnplugChargerTask",
    "build",
]
