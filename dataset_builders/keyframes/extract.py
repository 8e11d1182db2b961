"""Per episode: the keyframes (the library's rule) and the end effector's pose at each.

Poses come from LeRobot's end-effector features (``ee.x .. ee.wz``, a rotation vector) where the state has
them, otherwise from forward kinematics of the arm's URDF. Each sample pairs the image of the *previous*
keyframe (the episode's first frame for the first one) with the pose of the next, as PerAct does: the fast
system sees the scene before the move and predicts where the gripper goes.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from dataset_builders.keyframes.config import BuildKeyframesConfig
from dataset_builders.keyframes.source import (
    EE_GRIPPER,
    EE_POSITION,
    EE_ROTVEC,
    Episode,
    RecordingError,
    motor_name,
)
from lerobot_scvla.robot import so101
from lerobot_scvla.robot.joint_units import read_calibration, to_radians
from lerobot_scvla.robot.keyframes import Keyframe, find_keyframes, gripper_events
from lerobot_scvla.robot.kinematics import ArmKinematics, urdf_joint_names

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class StateLayout:
    """Which state values are the arm's joints, the gripper, or end-effector features.

    Attributes:
        names: the state feature's names.
        gripper_column: the gripper's column.
        arm_columns: the arm joints' columns (empty with end-effector features).
        arm_joints: their URDF joint names.
        ee_columns: the columns of ``ee.x, ee.y, ee.z, ee.wx, ee.wy, ee.wz``, or None.
    """

    names: list[str]
    gripper_column: int
    arm_columns: list[int]
    arm_joints: list[str]
    ee_columns: list[int] | None = None

    @property
    def arm_motors(self) -> list[str]:
        """The recording's names of the arm joints, without ``.pos``."""
        return [motor_name(self.names[c]) for c in self.arm_columns]


def default_urdf(robot_type: str | None) -> Path:
    """The URDF for a recording without ``--urdf``: the SO-101's, for SO-101 recordings (one arm or two) only.

    Raises:
        RecordingError: for any other robot type, naming ``--urdf``.
    """
    if robot_type and "so101" in robot_type:
        return so101.urdf_path("new")
    raise RecordingError(
        f"The recording's robot_type is {robot_type!r}: there is no default URDF for it (only SO-101 "
        "arms); pass "
        "--urdf=<the arm's URDF> and --tool_link=<its end-effector link>."
    )


def resolve_layout(names: list[str], cfg: BuildKeyframesConfig, urdf_joints: list[str] | None) -> StateLayout:
    """Matches the state's names to the gripper, the URDF's joints or LeRobot's end-effector features.

    Raises:
        RecordingError: no gripper, or values that match no URDF joint (a bimanual or mobile robot's state),
            naming them and the flags that map them.
    """
    short = [motor_name(n) for n in names]
    if all(k in names for k in EE_POSITION + EE_ROTVEC):
        if EE_GRIPPER in names:
            gripper = names.index(EE_GRIPPER)
        elif cfg.gripper_joint in short:
            gripper = short.index(cfg.gripper_joint)
        else:
            raise RecordingError(
                f"{cfg.state_key!r} has end-effector features but no gripper ({EE_GRIPPER!r} or "
                f"{cfg.gripper_joint!r}); its names: {names}; name the gripper with --gripper_joint."
            )
        return StateLayout(names, gripper, [], [], [names.index(k) for k in EE_POSITION + EE_ROTVEC])
    if cfg.gripper_joint not in short:
        raise RecordingError(
            f"{cfg.state_key!r} has no gripper joint {cfg.gripper_joint!r} (--gripper_joint); its names: "
            f"{names}."
        )
    gripper = short.index(cfg.gripper_joint)
    ignored = set(cfg.ignore_joints)
    columns, joints, unmatched = [], [], []
    for column, (name, motor) in enumerate(zip(names, short, strict=True)):
        if column == gripper or name in ignored or motor in ignored:
            continue
        joint = cfg.joint_map.get(motor, cfg.joint_map.get(name, motor))
        if urdf_joints is not None and joint not in urdf_joints:
            unmatched.append(name)
            continue
        columns.append(column)
        joints.append(joint)
    if unmatched:
        more = " ..." if len(unmatched) > 8 else ""
        raise RecordingError(
            f"{cfg.state_key!r} ({len(names)} values) has {len(unmatched)} that match no joint of the URDF "
            f"{cfg.urdf or 'SO-101'} (its joints: {urdf_joints}): {unmatched[:8]}{more}."
            ' For a bimanual or mobile robot, pick one arm: map its motors with --joint_map=\'{"motor": '
            "\"urdf_joint\"}' and leave the others out with --ignore_joints='[...]'; or pass this "
            "arm's --urdf."
        )
    if not columns:
        raise RecordingError(f"{cfg.state_key!r} has no arm joints besides the gripper; its names: {names}.")
    return StateLayout(names, gripper, columns, joints)


class PoseSource:
    """End-effector poses of a recording's states: forward kinematics or its ``ee.*`` features."""

    def __init__(self, layout: StateLayout, cfg: BuildKeyframesConfig, robot_type: str | None):
        self.layout = layout
        self.cfg = cfg
        self.kinematics: ArmKinematics | None = None
        self.calibration = read_calibration(cfg.calibration) if cfg.calibration else None
        if layout.ee_columns is None:
            urdf = Path(cfg.urdf) if cfg.urdf else default_urdf(robot_type)
            tool = cfg.tool_link or so101.TOOL_LINK
            self.kinematics = ArmKinematics(urdf, layout.arm_joints, tool)

    def arm_radians(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """The arm joints in radians (for the keyframe rule's stillness); end-effector positions with ee."""
        if self.layout.ee_columns is not None:
            return state[:, self.layout.ee_columns]
        return to_radians(
            state[:, self.layout.arm_columns], self.layout.arm_motors, self.cfg.joint_units, self.calibration
        )

    def tool_poses(self, state: NDArray[np.float64]) -> NDArray[np.float64]:
        """``(T, 4, 4)`` base_from_tool."""
        if self.layout.ee_columns is not None:
            ee = state[:, self.layout.ee_columns]
            out = np.tile(np.eye(4), (len(ee), 1, 1))
            out[:, :3, :3] = Rotation.from_rotvec(ee[:, 3:6]).as_matrix()
            out[:, :3, 3] = ee[:, :3]
            return out
        assert self.kinematics is not None
        return self.kinematics.forward(self.arm_radians(state))


@dataclass(frozen=True)
class KeyframeSample:
    """One keyframe of an episode, with its pose and the frame whose image goes with it.

    Attributes:
        keyframe: the rule's keyframe (frame, reasons, gripper command).
        timestamp: the keyframe's time in the episode.
        observation_frame: the frame whose image the sample uses (the previous keyframe, or 0).
        observation_global_index: that frame's dataset-wide index.
        gripper_value: the recorded gripper value at the keyframe.
        joints: the recorded state at the keyframe (its units).
        base_from_tool: the end effector's pose in the base frame.
    """

    keyframe: Keyframe
    timestamp: float
    observation_frame: int
    observation_global_index: int
    gripper_value: float
    joints: NDArray[np.float64]
    base_from_tool: NDArray[np.float64]


@dataclass(frozen=True)
class EpisodeKeyframes:
    """An episode's keyframes.

    Attributes:
        episode: the source episode.
        samples: its keyframes in order.
        grasps: the gripper's close events.
        releases: the gripper's open events.
    """

    episode: Episode
    samples: list[KeyframeSample]
    grasps: int
    releases: int


def extract_episode(episode: Episode, poses: PoseSource, cfg: BuildKeyframesConfig) -> EpisodeKeyframes:
    """The keyframes of one episode and their end-effector poses."""
    state = episode.state
    if len(state) == 0:
        logger.warning("Episode %d has no frames; skipped.", episode.index)
        return EpisodeKeyframes(episode, [], 0, 0)
    gripper = state[:, poses.layout.gripper_column]
    arm = poses.arm_radians(state)
    keyframes = find_keyframes(arm, gripper, cfg.keyframes)
    tools = poses.tool_poses(state[[k.frame_index for k in keyframes]]) if keyframes else np.zeros((0, 4, 4))
    samples = []
    previous = 0
    for keyframe, tool in zip(keyframes, tools, strict=True):
        frame = keyframe.frame_index
        samples.append(
            KeyframeSample(
                keyframe=keyframe,
                timestamp=float(episode.timestamps[frame]),
                observation_frame=previous,
                observation_global_index=int(episode.global_index[previous]),
                gripper_value=float(gripper[frame]),
                joints=state[frame].copy(),
                base_from_tool=tool,
            )
        )
        previous = frame
    events = gripper_events(gripper, cfg.keyframes)
    releases = sum(opens for _, opens in events)
    return EpisodeKeyframes(episode, samples, len(events) - releases, releases)


def urdf_joints_for(cfg: BuildKeyframesConfig, names: list[str], robot_type: str | None) -> list[str] | None:
    """The URDF's movable joints, or None when the state carries end-effector features (no URDF needed)."""
    if all(k in names for k in EE_POSITION + EE_ROTVEC):
        return None
    urdf = Path(cfg.urdf) if cfg.urdf else default_urdf(robot_type)
    if not urdf.is_file():
        raise RecordingError(f"URDF {urdf} does not exist (--urdf).")
    return urdf_joint_names(urdf.read_text())
