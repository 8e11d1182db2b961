"""Scripted demonstrators: each task's keyframes (7-DoF targets: tool pose + gripper) from its geometry.

A keyframe means: move the tool in a straight line to its pose (with the gripper as it is), then set the
gripper to the keyframe's state. So a grasp is one keyframe (arrive open, then close) and so is a release.

* ``take_usb_out``: approach high above the stick, clear of the computer; pre-grasp above the stick (open);
  grasp at the stick's body (close); pull along the port's axis (then release); retreat upwards.
* ``unplug_charger``: approach in front of the charger along the socket's axis, the tool pointing at the
  wall; pre-grasp just in front of its body (open); grasp its top and bottom near the wall (close); pull
  along the axis (then release); retreat along the axis.
* ``close_box``: approach behind the open lid (backed off along the push direction); pre-push behind its top
  face; push through the closing arc in :data:`PUSH_KEYFRAMES` keyframes (the tool's z axis along the
  arc's tangent, the fingers closed as a pusher); retreat along the tool's z axis.
* ``toilet_seat_down``: as ``close_box``, on the seat's top face nearer its free edge
  (:data:`SEAT_PUSH_RADIUS`, so the palm clears the tank), in :data:`SEAT_PUSH_KEYFRAMES` pushes; past its
  tipping point the seat runs ahead of the pusher by itself.
* ``close_fridge``: approach above the cabinet's top, over the pre-push; go down to the pre-push beside the
  door's outer face; push through the closing arc in :data:`PUSH_KEYFRAMES` keyframes; retreat along the
  tool's z axis, away from the shut door.

Every tool frame keeps its x axis horizontal (the hinge axis, the door's width, the port axis, the wall),
away from the singularity of the gripper's Euler chain.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask
from lerobot_scvla.sim.keyframe_tasks.close_box import BoxGeometry, CloseBoxTask
from lerobot_scvla.sim.keyframe_tasks.close_fridge import CloseFridgeTask, DoorGeometry
from lerobot_scvla.sim.keyframe_tasks.gripper import PAD_DEPTH
from lerobot_scvla.sim.keyframe_tasks.take_usb_out import PortGeometry, TakeUsbOutTask
from lerobot_scvla.sim.keyframe_tasks.toilet_seat_down import SeatGeometry, ToiletSeatDownTask
from lerobot_scvla.sim.keyframe_tasks.unplug_charger import SocketGeometry, UnplugChargerTask
from lerobot_scvla.sim.rotations import quat_from_matrix

PUSH_KEYFRAMES = 4
"""Keyframes along the lid's closing arc."""

PUSH_RADIUS = 0.7
"""Where the lid is pushed, as a fraction of its length from the hinge."""

PUSH_DEPTH = 0.003
"""How far the last push aims past the shut lid's surface (m), so it presses the lid down."""

PRE_PUSH = 0.05
"""The pre-push pose's distance behind the lid's top face (m)."""

SEAT_PUSH_KEYFRAMES = 3
"""Keyframes along the toilet seat's arc."""

SEAT_PUSH_RADIUS = 0.8
"""Where the seat is pushed, as a fraction of its length from the hinge."""

DOOR_CLEARANCE = 0.1
"""The fridge approach's height above the cabinet's top (m)."""

PULL = 0.062
"""How far the demonstrator pulls the stick along the port's axis (m): past the success threshold, short of
the joint limit."""

CHARGER_PULL = 0.06
"""How far the demonstrator pulls the charger along the socket's axis (m)."""

TIP_GAP = 0.006
"""How far in front of the socket plate the fingertips close on the charger (m)."""

PRE_GRASP = 0.04
"""The charger pre-grasp's distance in front of the grasp, along the socket's axis (m): the fingertips are
then in front of the body."""

CLEARANCE = 0.08
"""Height of the pre-grasp and retreat poses above the grasp and the pull (m)."""

FREE_SPEED = 0.3
"""Tool speed of moves through free space (m/s)."""

CONTACT_SPEED = 0.1
"""Tool speed of moves near or in contact (m/s)."""

SAFE_HEIGHT = 0.06
"""The approach's height above the computer's top (m)."""

HOME = (0.0, 0.0, 0.45)
"""Where an episode's tool starts (pointing down)."""


@dataclass(frozen=True)
class Keyframe7:
    """One 7-DoF keyframe: a tool pose and the gripper state to set on arrival.

    Attributes:
        position: ``(3,)`` tool position (world).
        rotation: ``(3, 3)`` tool rotation (world; its z axis is the approach direction).
        gripper_open: the gripper state set on arrival.
        label: what the keyframe is for (``pre_grasp``, ``grasp``, ``push_2``, ...).
        speed: the tool speed of the move there (m/s).
    """

    position: NDArray[np.float64]
    rotation: NDArray[np.float64]
    gripper_open: bool
    label: str
    speed: float = CONTACT_SPEED

    @property
    def pose(self) -> Any:
        """The tool pose as a ``sapien.Pose``."""
        import sapien

        return sapien.Pose(self.position, quat_from_matrix(self.rotation))

    @property
    def vector(self) -> NDArray[np.float64]:
        """``(7,)``: position, rotation vector (axis * angle), gripper (1 open, 0 closed)."""
        rotvec = Rotation.from_matrix(self.rotation).as_rotvec()
        return np.concatenate([self.position, rotvec, [1.0 if self.gripper_open else 0.0]])


def tool_rotation(approach: ArrayLike, x_hint: ArrayLike) -> NDArray[np.float64]:
    """The tool rotation whose z axis is ``approach`` and whose x axis is ``x_hint`` made orthogonal to it."""
    z = np.asarray(approach, float)
    z = z / np.linalg.norm(z)
    x = np.asarray(x_hint, float)
    x = x - (x @ z) * z
    x = x / np.linalg.norm(x)
    return np.stack([x, np.cross(z, x), z], axis=1)


def home_pose() -> Any:
    """The tool's start pose: :data:`HOME`, pointing down, x along world x."""
    import sapien

    return sapien.Pose(np.asarray(HOME, float), quat_from_matrix(tool_rotation([0, 0, -1], [1, 0, 0])))


def take_usb_out_keyframes(geometry: PortGeometry, grasp_offset: float = 0.0) -> list[Keyframe7]:
    """The ``take_usb_out`` keyframes.

    Args:
        geometry: the port's ground truth.
        grasp_offset: shifts the grasp (and what follows) along the port's axis, away from the computer (m):
            a deliberately wrong demonstration when it exceeds the stick's body.
    """
    rot = tool_rotation([0.0, 0.0, -1.0], geometry.axis)
    up = np.array([0.0, 0.0, CLEARANCE])
    grasp = geometry.stick_centre() + grasp_offset * geometry.axis
    pull = grasp + PULL * geometry.axis
    high = grasp.copy()
    high[2] = max(grasp[2] + CLEARANCE, geometry.top_height + SAFE_HEIGHT)
    return [
        Keyframe7(high, rot, True, "approach", FREE_SPEED),
        Keyframe7(grasp + up, rot, True, "pre_grasp", FREE_SPEED),
        Keyframe7(grasp, rot, False, "grasp"),
        Keyframe7(pull, rot, True, "pull_release"),
        Keyframe7(pull + up, rot, True, "retreat"),
    ]


def unplug_charger_keyframes(geometry: SocketGeometry, grasp_offset: float = 0.0) -> list[Keyframe7]:
    """The ``unplug_charger`` keyframes.

    Args:
        geometry: the socket's ground truth.
        grasp_offset: shifts the grasp (and what follows) along the socket's axis, away from the wall (m): a
            deliberately wrong demonstration when the fingertips end up in front of the body.
    """
    out = geometry.axis
    rot = tool_rotation(-out, geometry.width_axis)
    grasp = geometry.body_point(PAD_DEPTH + TIP_GAP + grasp_offset)
    pre = grasp + PRE_GRASP * out
    pull = grasp + CHARGER_PULL * out
    return [
        Keyframe7(pre + CLEARANCE * out, rot, True, "approach", FREE_SPEED),
        Keyframe7(pre, rot, True, "pre_grasp"),
        Keyframe7(grasp, rot, False, "grasp"),
        Keyframe7(pull, rot, True, "pull_release"),
        Keyframe7(pull + CLEARANCE * out, rot, True, "retreat"),
    ]


_ToolAt = Callable[[float, float], tuple[NDArray[np.float64], NDArray[np.float64]]]


def _arc_push(
    at: _ToolAt, start: float, push_keyframes: int, approach: NDArray[np.float64] | None = None
) -> list[Keyframe7]:
    """Approach, pre-push, pushes through a hinged panel's closing arc, retreat (the gripper stays closed).

    Args:
        at: ``at(angle, back)``: the tool position and rotation whose fingertips touch the panel at ``angle``
            from ``back`` behind its face (negative: past it), the tool's z axis the push direction.
        start: the panel's starting angle (rad); the pushes end at 0.
        push_keyframes: keyframes along the arc; 0 leaves the push out (a wrong demonstration).
        approach: the approach position; by default :data:`CLEARANCE` behind the pre-push along the tool's z.
    """
    pre, pre_rot = at(start, PRE_PUSH)
    first = pre - CLEARANCE * pre_rot[:, 2] if approach is None else approach
    frames = [
        Keyframe7(first, pre_rot, False, "approach", FREE_SPEED),
        Keyframe7(pre, pre_rot, False, "pre_push"),
    ]
    for k in range(1, push_keyframes + 1):
        angle = start * (1.0 - k / push_keyframes)
        p, rot = at(angle, -PUSH_DEPTH if k == push_keyframes else 0.0)
        frames.append(Keyframe7(p, rot, False, f"push_{k}"))
    last_p, last_rot = frames[-1].position, frames[-1].rotation
    frames.append(Keyframe7(last_p - CLEARANCE * last_rot[:, 2], last_rot, False, "retreat"))
    return frames


def close_box_keyframes(
    geometry: BoxGeometry, push_keyframes: int = PUSH_KEYFRAMES, radius: float = PUSH_RADIUS
) -> list[Keyframe7]:
    """The ``close_box`` keyframes (the gripper closed throughout).

    Args:
        geometry: the box's ground truth.
        push_keyframes: keyframes along the closing arc; 0 leaves the push out (a wrong demonstration).
        radius: where the lid is pushed, as a fraction of its length from the hinge.
    """

    def at(angle: float, back: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        z = geometry.push_direction(angle)
        tip = geometry.face_point(angle, radius * geometry.lid_length) - back * z
        return tip - PAD_DEPTH * z, tool_rotation(z, geometry.hinge_axis)

    return _arc_push(at, geometry.start_angle, push_keyframes)


def toilet_seat_down_keyframes(
    geometry: SeatGeometry, push_keyframes: int = SEAT_PUSH_KEYFRAMES
) -> list[Keyframe7]:
    """The ``toilet_seat_down`` keyframes: :func:`close_box_keyframes` at :data:`SEAT_PUSH_RADIUS`.

    Args:
        geometry: the seat's ground truth.
        push_keyframes: keyframes along the seat's arc; 0 leaves the push out (a wrong demonstration).
    """
    return close_box_keyframes(geometry, push_keyframes, SEAT_PUSH_RADIUS)


def close_fridge_keyframes(geometry: DoorGeometry, push_keyframes: int = PUSH_KEYFRAMES) -> list[Keyframe7]:
    """The ``close_fridge`` keyframes (the gripper closed throughout).

    Args:
        geometry: the door's ground truth.
        push_keyframes: keyframes along the closing arc; 0 leaves the push out (a wrong demonstration).
    """
    radius = PUSH_RADIUS * geometry.door_width

    def at(angle: float, back: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        z = geometry.push_direction(angle)
        tip = geometry.face_point(angle, radius) - back * z
        return tip - PAD_DEPTH * z, tool_rotation(z, geometry.panel_rotation(angle)[:, 0])

    above = at(geometry.start_angle, PRE_PUSH)[0].copy()
    above[2] = geometry.top_height + DOOR_CLEARANCE
    return _arc_push(at, geometry.start_angle, push_keyframes, approach=above)


def demonstrate(task: KeyframeTask) -> list[Keyframe7]:
    """The scripted keyframes of a built task.

    Raises:
        TypeError: for a task without a demonstrator.
    """
    if isinstance(task, TakeUsbOutTask):
        return take_usb_out_keyframes(task.geometry)
    if isinstance(task, UnplugChargerTask):
        return unplug_charger_keyframes(task.geometry)
    if isinstance(task, ToiletSeatDownTask):
        return toilet_seat_down_keyframes(task.geometry)
    if isinstance(task, CloseBoxTask):
        return close_box_keyframes(task.geometry)
    if isinstance(task, CloseFridgeTask):
        return close_fridge_keyframes(task.geometry)
    raise TypeError(f"No demonstrator for {type(task).__name__}.")


__all__ = [
    "CHARGER_PULL",
    "CLEARANCE",
    "CONTACT_SPEED",
    "DOOR_CLEARANCE",
    "FREE_SPEED",
    "HOME",
    "PRE_GRASP",
    "PRE_PUSH",
    "PULL",
    "PUSH_DEPTH",
    "PUSH_KEYFRAMES",
    "PUSH_RADIUS",
    "SAFE_HEIGHT",
    "SEAT_PUSH_KEYFRAMES",
    "SEAT_PUSH_RADIUS",
    "TIP_GAP",
    "Keyframe7",
    "close_box_keyframes",
    "close_fridge_keyframes",
    "demonstrate",
    "home_pose",
    "take_usb_out_keyframes",
    "toilet_seat_down_keyframes",
    "tool_rotation",
    "unplug_charger_keyframes",
]
