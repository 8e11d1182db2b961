"""A keyframe pose policy on a LeRobot robot: pose -> tool target -> LeRobot's IK processors -> joint steps.

:class:`KeyframeRollout` runs one keyframe at a time, as a keyframe policy was trained (one frame in, the
next keyframe's pose out): (1) the robot's observation (the camera image by name, the joints in LeRobot's
units); (2) the action from a pose source: SC-VLA or any LeRobot policy whose action is the pose contract
(:class:`PolicyPoseSource`, through the checkpoint's own processors), 9 floats or 10 with ``gripper_open``
(docs/contracts.md); the stop pose ends the rollout; (3) the pose, camera frame -> base frame through the
calibration's extrinsics -> the tool target (4x4: position = contact point, z axis = up (the approach), x
axis = forward); (4) LeRobot's ``EEBoundsAndSafety`` (workspace bounds; a target farther than
``max_ee_step_m`` from the tool is refused or clamped) and ``InverseKinematicsEEToJoints`` with
:class:`~lerobot_scvla.robot.lerobot_kinematics.PinocchioRobotKinematics` -> joint targets; (5) interpolated
``send_action`` steps of at most ``max_joint_step_deg``, then the gripper from ``gripper_open``; (6) the
report: the IK residual (FK of the solution vs the target), the reach error (FK of the joints the robot
reports after the move vs the target), and ``unreachable`` above ``unreachable_mm``.

The command line is :mod:`lerobot_scvla.robot.rollout_cli` (``scvla-rollout``). Nothing here was run on
hardware; the tests drive the simulated SO-101 (:mod:`lerobot_scvla.testing.sim_so101_robot`).
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.dataset_io import write_json_atomic
from lerobot_scvla.robot.camera_calibration import CameraCalibration
from lerobot_scvla.robot.kinematics import rotation_error_deg
from lerobot_scvla.robot.lerobot_kinematics import PinocchioRobotKinematics

logger = logging.getLogger(__name__)

PoseSource = Callable[[dict[str, Any]], NDArray[np.float64]]
"""Anything that maps the robot's raw observation to the action (9 or 10 floats, camera frame)."""

EE_KEYS = ("ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz")


class RolloutError(ValueError):
    """A robot, camera, URDF or policy that does not fit the rollout; the message names the flag."""


@dataclass(kw_only=True)
class RolloutSettings:
    """What the rollout does with each keyframe (the ``scvla-rollout`` flags of the same names).

    Attributes:
        camera: the robot's camera the policy sees (its name in ``get_observation()``, e.g. ``front``);
            None: no image (a pose source that needs none).
        policy_camera_key: the policy's image feature the camera feeds (default: the policy's only image
            input, or ``observation.images.<camera>``).
        pose_frame: ``camera`` (the pose contract; needs the calibration) or ``base`` (a policy trained on
            ``--pose_frame=base`` keyframes).
        task: the task prompt.
        max_keyframes: the most keyframes to run (the stop pose may end the rollout earlier).
        ee_bounds_min: the workspace's lower corner (base frame, m): targets are clipped into the box.
        ee_bounds_max: its upper corner.
        max_ee_step_m: the largest distance from the tool to a keyframe's target (``EEBoundsAndSafety``).
        raise_on_jump: refuse a farther target and end the rollout (true), or clamp it (false).
        max_joint_step_deg: the largest change of any arm joint per ``send_action``.
        step_period_s: the pause after each step (a real arm: about one control period, e.g. 0.033).
        settle_s: the pause after a move before the joints are read back.
        gripper_open: the gripper command (LeRobot's 0..100) for ``gripper_open`` = 1.
        gripper_closed: the command for ``gripper_open`` = 0.
        gripper_motor: the gripper's motor name (it must come after the arm's motors).
        orientation_weight: ``InverseKinematicsEEToJoints``'s orientation weight (0: position only).
        position_priority: IK reaches the position first and turns the tool within its null space (a 5-DoF
            arm); false: placo's weighted trade-off.
        unreachable_mm: an IK position residual above which the keyframe is reported unreachable.
        stop_on_unreachable: end the rollout at an unreachable keyframe instead of moving as close as it can.
    """

    camera: str | None = "front"
    policy_camera_key: str | None = None
    pose_frame: str = "camera"
    task: str = ""
    max_keyframes: int = 10
    ee_bounds_min: list[float] = field(default_factory=lambda: [-0.5, -0.5, -0.01])
    ee_bounds_max: list[float] = field(default_factory=lambda: [0.5, 0.5, 0.5])
    max_ee_step_m: float = 0.3
    raise_on_jump: bool = True
    max_joint_step_deg: float = 2.0
    step_period_s: float = 0.0
    settle_s: float = 0.0
    gripper_open: float = 60.0
    gripper_closed: float = 0.0
    gripper_motor: str = "gripper"
    orientation_weight: float = 0.01
    position_priority: bool = True
    unreachable_mm: float = 10.0
    stop_on_unreachable: bool = False

    def check(self) -> None:
        """Raises :class:`RolloutError` for settings that cannot work, naming the flag."""
        if self.pose_frame not in ("camera", "base"):
            raise RolloutError(f"--pose_frame must be 'camera' or 'base', got {self.pose_frame!r}.")
        if len(self.ee_bounds_min) != 3 or len(self.ee_bounds_max) != 3:
            raise RolloutError("--ee_bounds_min / --ee_bounds_max take 3 values each (x, y, z in metres).")
        if any(lo >= hi for lo, hi in zip(self.ee_bounds_min, self.ee_bounds_max, strict=True)):
            raise RolloutError(f"--ee_bounds_min {self.ee_bounds_min} must be below --ee_bounds_max.")
        for name in ("max_joint_step_deg", "max_ee_step_m"):
            if getattr(self, name) <= 0:
                raise RolloutError(f"--{name} must be positive, got {getattr(self, name)}.")
        if self.max_keyframes < 1:
            raise RolloutError(f"--max_keyframes must be at least 1, got {self.max_keyframes}.")


@dataclass
class KeyframeReport:
    """One keyframe: what the policy asked, what IK found, where the robot went.

    Joints are in LeRobot's units (degrees, gripper 0..100), in the robot's motor order; poses in the base
    frame (m). Residuals compare the tool pose of some joints with the policy's target: position (mm), the
    whole rotation (deg) and the approach (up, z) axis alone (deg).
    """

    index: int
    action: list[float]
    outcome: str = "moved"
    """``moved``, ``stop`` (the stop pose), ``invalid`` (a non-finite action), ``refused`` (the safety step
    refused the jump), ``unreachable`` (not moved: ``--stop_on_unreachable``)."""
    pose_camera: list[float] | None = None
    target: list[list[float]] | None = None
    commanded_position: list[float] | None = None
    clipped_mm: float = 0.0
    """How far ``EEBoundsAndSafety`` moved the target's position (bounds, or a clamped jump)."""
    start_joints: list[float] = field(default_factory=list)
    ik_joints: list[float] | None = None
    ik_position_mm: float | None = None
    ik_rotation_deg: float | None = None
    ik_up_deg: float | None = None
    unreachable: bool = False
    steps: int = 0
    max_step_deg: float = 0.0
    gripper: float | None = None
    reached_joints: list[float] | None = None
    reach_position_mm: float | None = None
    reach_rotation_deg: float | None = None
    reach_up_deg: float | None = None
    policy_s: float = 0.0
    move_s: float = 0.0
    message: str = ""


@dataclass
class RolloutReport:
    """A rollout: its keyframes and why it ended.

    ``end_reason``: ``stop``, ``max_keyframes``, ``refused``, ``invalid`` or ``unreachable``.
    """

    keyframes: list[KeyframeReport]
    end_reason: str
    settings: dict[str, Any]
    robot_type: str
    info: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """Counts and the worst / mean residuals of the keyframes that moved."""
        moved = [k for k in self.keyframes if k.outcome == "moved"]

        def stats(name: str) -> dict[str, float | None]:
            values = [getattr(k, name) for k in moved if getattr(k, name) is not None]
            return {"mean": float(np.mean(values)), "max": float(np.max(values))} if values else {}

        return {
            "keyframes": len(self.keyframes),
            "moved": len(moved),
            "unreachable": sum(k.unreachable for k in self.keyframes),
            "end_reason": self.end_reason,
            **{name: stats(name) for name in ("ik_position_mm", "ik_rotation_deg", "reach_position_mm")},
            "reach_rotation_deg": stats("reach_rotation_deg"),
        }

    def to_json(self) -> dict[str, Any]:
        """The report as JSON data."""
        return {
            "summary": self.summary(),
            "robot_type": self.robot_type,
            "settings": self.settings,
            "info": self.info,
            "keyframes": [asdict(k) for k in self.keyframes],
        }

    def write(self, path: str | Path) -> None:
        """Writes :meth:`to_json` (atomically)."""
        write_json_atomic(Path(path), self.to_json())


def tool_target(
    action: NDArray[np.float64], camera_from_base: NDArray[np.float64] | None
) -> NDArray[np.float64]:
    """The tool's 4x4 target in the base frame from a pose ``[point, up, forward]`` (orthonormalized here).

    Args:
        action: the action; its first 9 values are the pose.
        camera_from_base: the camera's extrinsics (the pose is in the camera frame), or None (base frame).
    """
    pose = pose_lib.orthonormalize(np.asarray(action, dtype=np.float64)[: pose_lib.POSE_DIM])
    target = np.eye(4)
    target[:3, :3] = pose_lib.rotation_matrix(pose)  # columns: forward (x), up x forward (y), up (z)
    target[:3, 3] = pose[pose_lib.POINT]
    if camera_from_base is not None:
        target = np.linalg.inv(camera_from_base) @ target
    return target


def _residual(reached: NDArray[np.float64], target: NDArray[np.float64]) -> tuple[float, float, float]:
    """Position (mm), rotation (deg) and approach-axis (deg) errors of ``reached`` against ``target``."""
    up = float(np.degrees(np.arccos(np.clip(reached[:3, 2] @ target[:3, 2], -1.0, 1.0))))
    return (
        float(np.linalg.norm(reached[:3, 3] - target[:3, 3]) * 1e3),
        rotation_error_deg(reached, target),
        up,
    )


def _ee_action(pose: NDArray[np.float64], gripper: float) -> dict[str, float]:
    from lerobot.utils.rotation import Rotation

    values = [*pose[:3, 3], *Rotation.from_matrix(pose[:3, :3]).as_rotvec()]
    return {**{k: float(v) for k, v in zip(EE_KEYS, values, strict=True)}, "ee.gripper_pos": float(gripper)}


def robot_motors(robot: Any, gripper_motor: str) -> list[str]:
    """The robot's motors (``<name>.pos`` observation features, in order), the gripper last.

    Raises:
        RolloutError: when the robot reports no joint positions, or the gripper is not last (LeRobot's IK
            step reads the joints in observation order, the arm's first).
    """
    motors = [k.removesuffix(".pos") for k, v in robot.observation_features.items() if k.endswith(".pos")]
    if not motors:
        raise RolloutError(
            f"The robot {robot.name} reports no joint positions ('<motor>.pos' observation features): "
            f"{sorted(robot.observation_features)}."
        )
    if gripper_motor in motors and motors[-1] != gripper_motor:
        raise RolloutError(
            f"The robot's gripper motor {gripper_motor!r} must come after its arm motors {motors} "
            "(LeRobot's InverseKinematicsEEToJoints reads the joints in that order)."
        )
    return motors


def robot_cameras(robot: Any) -> list[str]:
    """The robot's cameras: the observation features with a shape."""
    return [k for k, v in robot.observation_features.items() if isinstance(v, tuple)]


class KeyframeRollout:
    """Runs a pose source on a connected LeRobot robot, one keyframe at a time (see the module docstring).

    Args:
        robot: a LeRobot ``Robot`` whose joints are in degrees (``use_degrees=True``), connected before
            :meth:`run` (the checks here read only its features and config).
        pose_source: observation -> action (:class:`PolicyPoseSource`, or any callable); a ``reset()``
            method, if it has one, is called before each keyframe.
        kinematics: the arm's kinematics; its ``joint_names`` must be the robot's arm motors, in order.
        calibration: the camera's calibration (None only with ``pose_frame="base"``).
        settings: what to do per keyframe.

    Raises:
        RolloutError: a camera the robot does not have, joints that do not match the kinematics, a missing
            calibration or unusable settings; each message names the flag.
    """

    def __init__(
        self,
        robot: Any,
        pose_source: PoseSource,
        kinematics: PinocchioRobotKinematics,
        calibration: CameraCalibration | None,
        settings: RolloutSettings,
    ) -> None:
        from lerobot.processor import (
            RobotProcessorPipeline,
            robot_action_observation_to_transition,
            transition_to_robot_action,
        )
        from lerobot.robots.so_follower.robot_kinematic_processor import (
            EEBoundsAndSafety,
            InverseKinematicsEEToJoints,
        )

        settings.check()
        if getattr(getattr(robot, "config", None), "use_degrees", True) is False:
            raise RolloutError(
                "The robot reports joints in -100..100 (--robot.use_degrees=false); the kinematics need "
                "degrees: --robot.use_degrees=true."
            )
        self.motors = robot_motors(robot, settings.gripper_motor)
        self.arm_motors = [m for m in self.motors if m != settings.gripper_motor]
        self.gripper = settings.gripper_motor if settings.gripper_motor in self.motors else None
        if list(kinematics.joint_names) != self.arm_motors:
            raise RolloutError(
                f"The robot's arm motors {self.arm_motors} are not the kinematics' joints "
                f"{kinematics.joint_names} ({kinematics.urdf_path}): pass the URDF of this arm (--urdf), "
                "whose joints are named as the motors, or --gripper_motor."
            )
        if settings.camera is not None and settings.camera not in robot_cameras(robot):
            raise RolloutError(
                f"The robot has no camera {settings.camera!r} (--camera); its cameras: {robot_cameras(robot)}"
                " (set them with --robot.cameras)."
            )
        if settings.pose_frame == "camera" and calibration is None:
            raise RolloutError(
                "Camera-frame poses need the camera's calibration (--camera_calibration=<json>), or "
                "--pose_frame=base for a policy trained on base-frame keyframes."
            )
        self.robot, self.pose_source, self.kinematics = robot, pose_source, kinematics
        self.calibration, self.settings = calibration, settings
        bounds = {"min": np.asarray(settings.ee_bounds_min), "max": np.asarray(settings.ee_bounds_max)}
        jump = {"max_ee_step_m": settings.max_ee_step_m, "raise_on_jump": settings.raise_on_jump}
        self.safety = EEBoundsAndSafety(end_effector_bounds=bounds, **jump)
        self.ik = InverseKinematicsEEToJoints(
            kinematics=kinematics, motor_names=self.motors, orientation_weight=settings.orientation_weight
        )
        self.pipeline = RobotProcessorPipeline(
            steps=[self.safety, self.ik],
            to_transition=robot_action_observation_to_transition,
            to_output=transition_to_robot_action,
            name="scvla_keyframe_ik",
        )

    def _joints(self, observation: dict[str, Any]) -> NDArray[np.float64]:
        return np.array([float(observation[f"{m}.pos"]) for m in self.motors])

    def _fk(self, joints: NDArray[np.float64]) -> NDArray[np.float64]:
        return self.kinematics.forward_kinematics(joints[: len(self.arm_motors)])

    def run(self) -> RolloutReport:
        """Runs keyframes until the stop pose, ``max_keyframes`` or a refusal; returns the report."""
        self.pipeline.reset()
        observation = self.robot.get_observation()
        if self.settings.camera is not None and self.settings.camera not in observation:
            raise RolloutError(
                f"The robot's observation has no {self.settings.camera!r} (--camera); it has "
                f"{sorted(observation)}."
            )
        keyframes: list[KeyframeReport] = []
        end_reason = "max_keyframes"
        for index in range(self.settings.max_keyframes):
            report, observation = self.step(index, observation)
            keyframes.append(report)
            logger.info(
                "keyframe %d: %s; IK %.1f mm / %.1f deg, reach %s mm",
                index,
                report.outcome,
                report.ik_position_mm or 0.0,
                report.ik_rotation_deg or 0.0,
                "-" if report.reach_position_mm is None else f"{report.reach_position_mm:.1f}",
            )
            if report.outcome != "moved":
                end_reason = report.outcome
                break
            if report.unreachable and self.settings.stop_on_unreachable:
                end_reason = "unreachable"
                break
        robot_type = getattr(getattr(self.robot, "config", None), "type", None) or self.robot.name
        return RolloutReport(keyframes, end_reason, asdict(self.settings), str(robot_type))

    def step(self, index: int, observation: dict[str, Any]) -> tuple[KeyframeReport, dict[str, Any]]:
        """One keyframe from ``observation``: returns its report and the observation after the move."""
        settings = self.settings
        start = self._joints(observation)
        reset = getattr(self.pose_source, "reset", None)
        if callable(reset):
            reset()
        began = time.perf_counter()
        action = np.asarray(self.pose_source(observation), dtype=np.float64).reshape(-1)
        report = KeyframeReport(index, action.tolist(), start_joints=start.tolist())
        report.policy_s = time.perf_counter() - began
        if len(action) < pose_lib.POSE_DIM:
            raise RolloutError(f"The policy's action has {len(action)} values; a pose needs 9 (or 10).")
        if not np.all(np.isfinite(action)):
            report.outcome, report.message = "invalid", "a non-finite action"
            return report, observation
        if pose_lib.is_stop(action[: pose_lib.POSE_DIM]):
            report.outcome = "stop"
            return report, observation
        report.pose_camera = pose_lib.orthonormalize(action[: pose_lib.POSE_DIM]).tolist()
        extrinsics = None if settings.pose_frame == "base" else self.calibration.camera_from_base  # type: ignore[union-attr]
        target = tool_target(action, extrinsics)
        report.target = target.tolist()
        current_gripper = float(start[-1]) if self.gripper else 0.0

        # LeRobot's safety step measures the jump from the last commanded position: the tool's, here.
        from lerobot.processor import TransitionKey, create_transition

        self.safety.reset()
        self.safety(create_transition(action=_ee_action(self._fk(start), current_gripper)))
        try:
            stages = list(
                self.pipeline.step_through((_ee_action(target, current_gripper), dict(observation)))
            )
        except ValueError as exc:
            if "jump" not in str(exc):
                raise
            report.outcome = "refused"
            report.message = f"{exc} (--max_ee_step_m={settings.max_ee_step_m}, --raise_on_jump)"
            return report, observation
        safe = stages[1][TransitionKey.ACTION]
        commanded = np.array([safe["ee.x"], safe["ee.y"], safe["ee.z"]], dtype=np.float64)
        report.commanded_position = commanded.tolist()
        report.clipped_mm = float(np.linalg.norm(commanded - target[:3, 3]) * 1e3)
        joints_action = self.pipeline.to_output(stages[-1])
        goal = np.array([joints_action[f"{m}.pos"] for m in self.motors], dtype=np.float64)
        solution = self._fk(goal)
        report.ik_joints = goal.tolist()
        report.ik_position_mm, report.ik_rotation_deg, report.ik_up_deg = _residual(solution, target)
        report.unreachable = report.ik_position_mm > settings.unreachable_mm
        if report.unreachable and settings.stop_on_unreachable:
            report.outcome = "unreachable"
            report.message = f"the IK solution misses by {report.ik_position_mm:.1f} mm (--unreachable_mm)"
            return report, observation

        began = time.perf_counter()
        if self.gripper and len(action) > pose_lib.POSE_DIM:
            report.gripper = settings.gripper_open if action[9] > 0.5 else settings.gripper_closed
        report.steps, report.max_step_deg = self._move(start, goal, current_gripper, report.gripper)
        if settings.settle_s > 0:
            time.sleep(settings.settle_s)
        after = self.robot.get_observation()
        report.move_s = time.perf_counter() - began
        reached = self._joints(after)
        report.reached_joints = reached.tolist()
        report.reach_position_mm, report.reach_rotation_deg, report.reach_up_deg = _residual(
            self._fk(reached), target
        )
        return report, after

    def _move(
        self, start: NDArray[np.float64], goal: NDArray[np.float64], gripper: float, final: float | None
    ) -> tuple[int, float]:
        """``send_action`` steps from ``start`` to ``goal``, then the gripper: (steps, largest step).

        The arm's joints are interpolated linearly, the gripper held at ``gripper`` while they move.
        """
        arm = len(self.arm_motors)
        delta = goal[:arm] - start[:arm]
        steps = max(
            1, math.ceil(float(np.abs(delta).max(initial=0.0)) / self.settings.max_joint_step_deg - 1e-9)
        )
        largest, previous = 0.0, start[:arm]
        for i in range(1, steps + 2 if final is not None else steps + 1):
            joints = start[:arm] + delta * (min(i, steps) / steps)
            largest, previous = max(largest, float(np.abs(joints - previous).max(initial=0.0))), joints
            command = {f"{m}.pos": float(v) for m, v in zip(self.arm_motors, joints, strict=True)}
            if self.gripper:
                command[f"{self.gripper}.pos"] = float(final if i > steps else gripper)
            self.robot.send_action(command)
            if self.settings.step_period_s > 0:
                time.sleep(self.settings.step_period_s)
        return steps, largest


def load_policy(policy_path: str | Path, device: str = "cpu") -> tuple[Any, Any, Any]:
    """:func:`lerobot_scvla.robot.policy_loading.load_policy`, its error a :class:`RolloutError`."""
    from lerobot_scvla.robot.policy_loading import load_policy as load

    try:
        return load(policy_path, device)
    except FileNotFoundError as exc:
        raise RolloutError(str(exc)) from exc


class PolicyPoseSource:
    """A LeRobot policy as the rollout's pose source, run as ``lerobot-rollout`` runs one.

    The robot's observation becomes a dataset frame (``observation.state`` = the joints, the camera under
    the policy's image key), then ``prepare_observation_for_inference`` -> pre-processor ->
    ``select_action`` -> post-processor (unnormalized: camera-frame metres). The policy and its processors
    are reset before every keyframe: each keyframe is one sample, as in training.

    Args:
        policy: the policy (``eval()`` mode).
        preprocessor: its pre-processor.
        postprocessor: its post-processor.
        observation_features: the robot's ``observation_features``.
        camera: the robot's camera (None: no image).
        policy_camera_key: the policy's image feature (default: see :class:`RolloutSettings`).
        task: the task prompt.
        robot_type: the robot's type (``observation["robot_type"]``).
        device: the torch device.

    Raises:
        RolloutError: when the camera cannot be matched to the policy's image input.
    """

    def __init__(
        self,
        policy: Any,
        preprocessor: Any,
        postprocessor: Any,
        observation_features: dict[str, Any],
        *,
        camera: str | None,
        policy_camera_key: str | None = None,
        task: str = "",
        robot_type: str = "",
        device: str = "cpu",
    ) -> None:
        from lerobot.configs import FeatureType
        from lerobot.utils.feature_utils import hw_to_dataset_features

        self.policy, self.preprocessor, self.postprocessor = policy, preprocessor, postprocessor
        self.camera, self.task, self.robot_type, self.device = camera, task, robot_type, device
        visual = [k for k, f in policy.config.input_features.items() if f.type is FeatureType.VISUAL]
        own = f"observation.images.{camera}"
        if policy_camera_key is not None and policy_camera_key not in visual:
            raise RolloutError(
                f"The policy has no image input {policy_camera_key!r} (--policy_camera_key): {visual}."
            )
        if not visual:
            self.image_key = None
        elif camera is None:
            raise RolloutError(f"The policy reads the image(s) {visual}: name the robot's camera (--camera).")
        elif policy_camera_key is not None or own in visual or len(visual) == 1:
            self.image_key = policy_camera_key or (own if own in visual else visual[0])
        else:
            raise RolloutError(
                f"The policy reads several images {visual}: say which one the robot's camera {camera!r} "
                "feeds (--policy_camera_key)."
            )
        if self.image_key and len(visual) > 1:
            logger.warning(
                "The policy also reads %s, which the rollout does not feed.",
                sorted(set(visual) - {self.image_key}),
            )
        kept = {k: v for k, v in observation_features.items() if not isinstance(v, tuple) or k == camera}
        self.features = hw_to_dataset_features(kept, "observation")

    def reset(self) -> None:
        """Resets the policy and its processors (before each keyframe)."""
        self.policy.reset()
        self.preprocessor.reset()
        self.postprocessor.reset()

    def __call__(self, observation: dict[str, Any]) -> NDArray[np.float64]:
        """The action for the robot's raw observation (unnormalized floats)."""
        import torch
        from lerobot.policies.utils import prepare_observation_for_inference
        from lerobot.utils.feature_utils import build_dataset_frame

        frame = build_dataset_frame(self.features, observation, prefix="observation")
        own = f"observation.images.{self.camera}"
        if self.image_key is not None and own in frame:
            frame[self.image_key] = frame.pop(own)
        with torch.inference_mode():
            batch = prepare_observation_for_inference(
                frame, torch.device(self.device), self.task, self.robot_type
            )
            action = self.postprocessor(self.policy.select_action(self.preprocessor(batch)))
        return action.reshape(-1).detach().cpu().numpy().astype(np.float64)


def policy_pose_source(
    policy_path: str | Path, robot: Any, settings: RolloutSettings, device: str = "cpu"
) -> PolicyPoseSource:
    """:class:`PolicyPoseSource` for a checkpoint folder (``--policy.path``) on a robot."""
    policy, pre, post = load_policy(policy_path, device)
    return PolicyPoseSource(
        policy,
        pre,
        post,
        robot.observation_features,
        camera=settings.camera,
        policy_camera_key=settings.policy_camera_key,
        task=settings.task,
        robot_type=str(robot.name),
        device=device,
    )
