"""A floating parallel-jaw gripper built from boxes: six PD-driven virtual joints, a palm and two fingers.

The articulation's root is fixed at the world origin. Three prismatic joints (world x, y, z) and three
revolute joints (yaw about z, pitch about y, roll about x, so the palm's rotation is
``Rz(yaw) @ Ry(pitch) @ Rx(roll) @ TOOL_FLIP``) carry the palm; two prismatic fingers slide on the palm along
the tool's ``±y`` axis. The palm link's frame *is* the tool frame: its origin is the fingertip centre (the
point between the finger pads, :data:`PAD_DEPTH` inside the tips) and its z axis is the approach direction
(from the palm towards the tips). At zero joints the tool points down (``TOOL_FLIP`` turns z to -z), so the
Euler chain is singular only when the tool's x axis is vertical; the keyframe tasks keep it horizontal.

Every joint has a PD drive. The finger drives are force-limited (:data:`FINGER_FORCE`), so a closed gripper
squeezes a part between its pads, and the pads carry a high-friction material so the part does not slip.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from lerobot_scvla.sim.keyframe_tasks.physics import GRIPPER_GROUPS, add_boxes, joint_frame, pose_matrix
from lerobot_scvla.sim.objects.parts import box_from_bounds
from lerobot_scvla.sim.rotations import quat_from_matrix

TOOL_FLIP = np.diag([1.0, -1.0, -1.0])
"""The tool's rotation at zero joints: pointing down (a half turn about x)."""

MAX_HALF_GAP = 0.04
"""Each finger's travel from the centre line (m): the gripper opens to an 8 cm gap."""

PAD_DEPTH = 0.015
"""How far inside the fingertips the tool point lies (m)."""

FINGER_LENGTH = 0.05
"""Finger length along the tool z axis (m)."""

FINGER_FORCE = 20.0
"""The most force each finger drive pushes with (N): the squeeze on a grasped part."""

PAD_FRICTION = 1.5
"""Static and dynamic friction of the finger pads (PhysX averages it with the other surface's)."""

FINGER_HALF_WIDTH = 0.008
"""Half the fingers' (and palm's) extent along the tool x axis (m)."""

SOLVER_ITERATIONS = 16
"""PhysX position iterations of the gripper articulation (a firm grasp needs more than the default 4)."""

_COLOUR = (0.5, 0.5, 0.55)
_DENSITY = 800.0
_FINGER_THICKNESS = 0.008
_VIRTUAL_MASS = 0.05
_LINEAR = (2.0e4, 4.0e2, 2.0e2)  # stiffness N/m, damping N·s/m, force limit N
_ANGULAR = (2.0e2, 1.0e1, 2.0e1)  # stiffness N·m/rad, damping N·m·s/rad, torque limit N·m
_FINGER = (2.0e3, 5.0e1, FINGER_FORCE)


def _euler_chain(rot: NDArray[np.float64], near: NDArray[np.float64]) -> NDArray[np.float64]:
    """The ``(yaw, pitch, roll)`` of tool rotation ``rot``, each wrapped to the value nearest ``near``."""
    angles = Rotation.from_matrix(rot @ TOOL_FLIP.T).as_euler("ZYX")
    return near + (angles - near + np.pi) % (2.0 * np.pi) - np.pi


@dataclass(frozen=True)
class MoveResult:
    """What one :meth:`FloatingGripper.move_to` did.

    Attributes:
        arrived: the tool ended within the tolerances of the target.
        position_error: the final distance to the target position (m).
        angle_error_deg: the final rotation error (degrees).
        steps: physics steps taken.
    """

    arrived: bool
    position_error: float
    angle_error_deg: float
    steps: int

    def __bool__(self) -> bool:
        """Whether it arrived."""
        return self.arrived


class FloatingGripper:
    """The floating two-finger gripper of the keyframe tasks.

    Build it with :meth:`build`; one gripper lives in one scene and serves many tasks (:meth:`reset` between
    episodes). The ``on_step`` hooks of :meth:`step` and :meth:`move_to` run after every physics step, so an
    executor can record a dense trajectory.

    Args:
        scene: the SAPIEN scene (physics-only is enough).
        articulation: the built articulation.
    """

    def __init__(self, scene: Any, articulation: Any) -> None:
        self.scene = scene
        self.articulation = articulation
        links = list(articulation.get_links())
        self.palm = links[6]
        self.fingers = (links[7], links[8])
        self._joints = list(articulation.get_active_joints())
        self._closed = False
        self._targets = np.zeros(6)

    # ----------------------------------------------------------------------------------------- building
    @classmethod
    def build(cls, scene: Any, pose: Any | None = None, name: str = "gripper") -> FloatingGripper:
        """Builds the gripper in ``scene`` with its tool at ``pose`` (default: 0.5 m up, pointing down)."""
        import sapien

        ab = scene.create_articulation_builder()
        root = ab.create_link_builder()
        root.set_name(f"{name}_root")
        parent = root
        axes = np.eye(3)
        virtual = [("x", axes[0], "prismatic"), ("y", axes[1], "prismatic"), ("z", axes[2], "prismatic")]
        virtual += [("yaw", axes[2], "revolute"), ("pitch", axes[1], "revolute")]
        for label, axis, kind in virtual:
            lb = ab.create_link_builder(parent)
            lb.set_name(f"{name}_{label}")
            lb.set_joint_name(f"{name}_{label}")
            lb.set_mass_and_inertia(_VIRTUAL_MASS, sapien.Pose(), [1e-4, 1e-4, 1e-4])
            frame = joint_frame((0.0, 0.0, 0.0), axis)
            limit = [-3.0, 3.0] if kind == "prismatic" else [-10.0, 10.0]
            lb.set_joint_properties(kind, [limit], frame, frame)
            parent = lb
        palm = ab.create_link_builder(parent)
        palm.set_name(f"{name}_palm")
        palm.set_joint_name(f"{name}_roll")
        palm.collision_groups = list(GRIPPER_GROUPS)
        top = -(FINGER_LENGTH - PAD_DEPTH)
        hw = FINGER_HALF_WIDTH
        add_boxes(palm, [box_from_bounds((-hw, -0.055, top - 0.016), (hw, 0.055, top), _COLOUR)], _DENSITY)
        flip = sapien.Pose(q=quat_from_matrix(TOOL_FLIP))
        palm.set_joint_properties("revolute", [[-10.0, 10.0]], sapien.Pose(), flip.inv())
        pad = scene.create_physical_material(PAD_FRICTION, PAD_FRICTION, 0.0)
        for side, sign in (("left", 1.0), ("right", -1.0)):
            fb = ab.create_link_builder(palm)
            fb.set_name(f"{name}_finger_{side}")
            fb.set_joint_name(f"{name}_finger_{side}")
            fb.collision_groups = list(GRIPPER_GROUPS)
            lo, hi = sorted((0.0, sign * _FINGER_THICKNESS))
            add_boxes(fb, [box_from_bounds((-hw, lo, top), (hw, hi, PAD_DEPTH), _COLOUR)], _DENSITY, pad)
            frame = joint_frame((0.0, 0.0, 0.0), (0.0, sign, 0.0))
            fb.set_joint_properties("prismatic", [[0.0, MAX_HALF_GAP]], frame, frame)
        art = ab.build(fix_root_link=True)
        art.set_name(name)
        art.set_solver_position_iterations(SOLVER_ITERATIONS)
        art.set_solver_velocity_iterations(4)
        for link in art.get_links():
            link.disable_gravity = True
        gripper = cls(scene, art)
        for i, joint in enumerate(gripper._joints):
            stiffness, damping, limit = _LINEAR if i < 3 else _ANGULAR if i < 6 else _FINGER
            joint.set_drive_property(stiffness, damping, limit)
        gripper.reset(pose if pose is not None else sapien.Pose([0.0, 0.0, 0.5], quat_from_matrix(TOOL_FLIP)))
        return gripper

    def reset(self, pose: Any, open_gripper: bool = True) -> None:
        """Teleports the gripper to tool ``pose`` at rest, open or closed, and holds it there."""
        q = np.zeros(8)
        q[:6] = self._arm_q(pose, np.zeros(3))
        q[6:] = MAX_HALF_GAP if open_gripper else 0.0
        self.articulation.set_qpos(q.astype(np.float32))
        self.articulation.set_qvel(np.zeros(8, dtype=np.float32))
        self._closed = not open_gripper
        self._set_arm_targets(q[:6])
        for joint in self._joints[6:]:
            joint.set_drive_target(float(q[6]))

    # -------------------------------------------------------------------------------------------- state
    @property
    def tool_pose(self) -> Any:
        """The tool pose (fingertip centre; z axis = approach direction) in the world."""
        return self.palm.entity_pose

    @property
    def finger_gap(self) -> float:
        """The distance between the finger pads (m), 0 when closed on nothing."""
        q = self.articulation.get_qpos()
        return float(q[6] + q[7])

    @property
    def is_closed(self) -> bool:
        """Whether the last gripper command was close."""
        return self._closed

    def finger_contacts(self, body: Any, min_impulse: float = 1e-6) -> tuple[bool, bool]:
        """Whether the left and the right finger touch ``body`` (an entity or its rigid component) now.

        Read from the last step's contacts: a finger touches when its contact with ``body`` carries an
        impulse above ``min_impulse`` (N·s).
        """
        import sapien

        target = body
        if isinstance(body, sapien.Entity):
            target = body.find_component_by_type(sapien.physx.PhysxRigidBaseComponent)
        touching = [False, False]
        for contact in self.scene.get_contacts():
            bodies = contact.bodies
            if target not in bodies:
                continue
            for k, finger in enumerate(self.fingers):
                if finger in bodies and sum(np.linalg.norm(p.impulse) for p in contact.points) > min_impulse:
                    touching[k] = True
        return touching[0], touching[1]

    def is_grasping(self, body: Any, min_impulse: float = 1e-6) -> bool:
        """Whether both fingers touch ``body`` (an entity or a link/rigid component) in the last step."""
        return all(self.finger_contacts(body, min_impulse))

    # ----------------------------------------------------------------------------------------- commands
    def open(self) -> None:
        """Commands the fingers fully open."""
        self._closed = False
        for joint in self._joints[6:]:
            joint.set_drive_target(MAX_HALF_GAP)

    def close(self) -> None:
        """Commands the fingers shut; the force-limited drives squeeze whatever lies between the pads."""
        self._closed = True
        for joint in self._joints[6:]:
            joint.set_drive_target(0.0)

    def step(self, steps: int = 1, on_step: Callable[[], None] | None = None) -> None:
        """Steps the scene ``steps`` times holding the current targets."""
        for _ in range(steps):
            self.scene.step()
            if on_step is not None:
                on_step()

    def move_to(
        self,
        pose: Any,
        speed: float = 0.15,
        angular_speed: float = 1.5,
        tolerance: float = 0.005,
        angle_tolerance_deg: float = 5.0,
        settle_steps: int = 50,
        on_step: Callable[[], None] | None = None,
    ) -> MoveResult:
        """Moves the tool to ``pose`` along a straight line (position lerped, rotation slerped).

        The drive targets follow the line at ``speed`` (m/s) and ``angular_speed`` (rad/s), whichever takes
        longer; then the targets stay at ``pose`` for up to ``settle_steps`` steps until the tool is within
        the tolerances.

        Args:
            pose: the target tool pose.
            speed: the linear speed of the targets.
            angular_speed: the angular speed of the targets.
            tolerance: the position tolerance of arrival (m).
            angle_tolerance_deg: the rotation tolerance of arrival.
            settle_steps: the most steps to wait at the end.
            on_step: called after every physics step.

        Returns:
            Whether and how closely it arrived.
        """
        dt = self.scene.get_timestep()
        start = pose_matrix(self._target_pose())
        goal = pose_matrix(pose)
        rots = Rotation.from_matrix(np.stack([start[:3, :3], goal[:3, :3]]))
        distance = float(np.linalg.norm(goal[:3, 3] - start[:3, 3]))
        angle = float((rots[0].inv() * rots[1]).magnitude())
        n = max(1, int(np.ceil(max(distance / speed, angle / angular_speed) / dt)))
        slerp = Slerp([0.0, 1.0], rots)
        fractions = np.arange(1, n + 1) / n
        rot_path = slerp(fractions).as_matrix()
        near = self._targets[3:6]
        steps = 0
        for s, rot in zip(fractions, rot_path, strict=True):
            p = (1.0 - s) * start[:3, 3] + s * goal[:3, 3]
            euler = _euler_chain(rot, near)
            near = euler
            self._set_arm_targets(np.concatenate([p, euler]))
            self.step(1, on_step)
            steps += 1
        result = self.error_to(goal, tolerance, angle_tolerance_deg)
        for _ in range(settle_steps):
            if result.arrived:
                break
            self.step(1, on_step)
            steps += 1
            result = self.error_to(goal, tolerance, angle_tolerance_deg)
        return MoveResult(result.arrived, result.position_error, result.angle_error_deg, steps)

    # ---------------------------------------------------------------------------------------- internals
    def _arm_q(self, pose: Any, near: NDArray[np.float64]) -> NDArray[np.float64]:
        m = pose_matrix(pose)
        return np.concatenate([m[:3, 3], _euler_chain(m[:3, :3], near)])

    def _set_arm_targets(self, q: NDArray[np.float64]) -> None:
        self._targets = np.asarray(q, dtype=np.float64).copy()
        for joint, value in zip(self._joints[:6], self._targets, strict=True):
            joint.set_drive_target(float(value))

    def _target_pose(self) -> Any:
        import sapien

        x, y, z, yaw, pitch, roll = self._targets
        rot = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_matrix() @ TOOL_FLIP
        return sapien.Pose([x, y, z], quat_from_matrix(rot))

    def error_to(self, goal: NDArray[np.float64], tolerance: float, angle_deg: float) -> MoveResult:
        """How far the tool is now from the ``(4, 4)`` world pose ``goal``, and whether within tolerance."""
        now = pose_matrix(self.tool_pose)
        dp = float(np.linalg.norm(now[:3, 3] - goal[:3, 3]))
        cos = (np.trace(now[:3, :3].T @ goal[:3, :3]) - 1.0) / 2.0
        da = float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))
        return MoveResult(dp <= tolerance and da <= angle_deg, dp, da, 0)


__all__ = [
    "FINGER_FORCE",
    "FINGER_HALF_WIDTH",
    "FINGER_LENGTH",
    "MAX_HALF_GAP",
    "PAD_DEPTH",
    "PAD_FRICTION",
    "SOLVER_ITERATIONS",
    "TOOL_FLIP",
    "FloatingGripper",
    "MoveResult",
]
