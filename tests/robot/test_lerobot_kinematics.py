"""``PinocchioRobotKinematics``: LeRobot's ``RobotKinematics`` without placo, alone and in LeRobot's steps."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_scvla.robot import so101
from lerobot_scvla.robot.kinematics import ArmKinematics, urdf_joint_limits
from lerobot_scvla.robot.lerobot_kinematics import PinocchioRobotKinematics


@pytest.fixture(scope="module")
def kin() -> PinocchioRobotKinematics:
    return PinocchioRobotKinematics.so101()


@pytest.fixture(scope="module")
def arm() -> ArmKinematics:
    return ArmKinematics(so101.urdf_path(), list(so101.ARM_JOINTS), so101.TOOL_LINK)


def _random_joints_deg(
    rng: np.random.Generator, arm: ArmKinematics, n: int, scale: float = 0.7
) -> np.ndarray:
    return np.rad2deg(rng.uniform(arm.limits[:, 0] * scale, arm.limits[:, 1] * scale, (n, arm.dof)))


def _yawed(pose: np.ndarray, degrees: float) -> np.ndarray:
    """The same tool point, the tool turned about the vertical: out of a 5-DoF arm's reach."""
    out = pose.copy()
    out[:3, :3] = Rotation.from_euler("z", degrees, degrees=True).as_matrix() @ pose[:3, :3]
    return out


def test_it_is_lerobots_interface_and_fk_equals_arm_kinematics(kin, arm):
    from lerobot.model.kinematics import RobotKinematics

    assert isinstance(kin, RobotKinematics)
    assert kin.joint_names == list(so101.ARM_JOINTS) and kin.target_frame_name == so101.TOOL_LINK
    rng = np.random.default_rng(0)
    for q_deg in _random_joints_deg(rng, arm, 10, scale=1.0):
        with_gripper = np.append(q_deg, 37.0)  # LeRobot passes every motor; the gripper is ignored
        np.testing.assert_allclose(kin.forward_kinematics(with_gripper), arm.forward(np.deg2rad(q_deg)))
    # joint_names=None: the URDF's movable joints (file order), as LeRobot's placo class does
    default = PinocchioRobotKinematics(so101.urdf_path())
    assert sorted(default.joint_names) == sorted(so101.MOTORS)


def test_the_jacobian_matches_finite_differences(arm):
    q = np.deg2rad([10.0, -20.0, 30.0, 40.0, 15.0])
    jac = arm.jacobian(q)
    eps = 1e-4
    for i in range(arm.dof):
        dq = np.zeros(arm.dof)
        dq[i] = eps
        plus, minus = arm.forward(q + dq), arm.forward(q - dq)
        np.testing.assert_allclose(jac[:3, i], (plus[:3, 3] - minus[:3, 3]) / (2 * eps), atol=2e-3)
        turn = Rotation.from_matrix(plus[:3, :3] @ minus[:3, :3].T).as_rotvec() / (2 * eps)
        np.testing.assert_allclose(jac[3:, i], turn, atol=2e-3)
    assert arm.moves_tool.all()
    with_gripper = ArmKinematics(so101.urdf_path(), list(so101.MOTORS), so101.TOOL_LINK)
    assert with_gripper.moves_tool.tolist() == [True] * 5 + [False]


@pytest.mark.parametrize("position_priority", [True, False])
def test_ik_round_trip_on_reachable_poses(arm, position_priority):
    kin = PinocchioRobotKinematics.so101(position_priority=position_priority)
    rng = np.random.default_rng(1)
    for q_deg in _random_joints_deg(rng, arm, 15):
        target = kin.forward_kinematics(q_deg)
        start = np.append(np.clip(q_deg + rng.normal(0.0, 15.0, 5), -90, 90), 42.0)
        out = kin.inverse_kinematics(start, target, orientation_weight=1.0)
        assert out.shape == (6,) and out[5] == 42.0  # the gripper passes through, as in LeRobot's
        reached = kin.forward_kinematics(out)
        assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-4  # 0.1 mm
        assert kin.last_result is not None and kin.last_result.rotation_error_deg < 0.05
        lo, hi = np.rad2deg(arm.limits).T
        assert np.all(out[:5] >= lo - 1e-9) and np.all(out[:5] <= hi + 1e-9)


def test_an_unreachable_orientation_still_reaches_the_position(kin, arm):
    """The SO-101 has 5 joints: a tool turned 30 deg about the vertical is out of reach, the point is not."""
    rng = np.random.default_rng(2)
    weighted = PinocchioRobotKinematics.so101(position_priority=False)
    misses, weighted_misses = [], []
    for q_deg in _random_joints_deg(rng, arm, 12):
        target = _yawed(kin.forward_kinematics(q_deg), 30.0)
        out = kin.inverse_kinematics(q_deg, target, orientation_weight=0.01)
        reached = kin.forward_kinematics(out)
        misses.append(np.linalg.norm(reached[:3, 3] - target[:3, 3]))
        assert kin.last_result.rotation_error_deg < 30.0 + 1e-6  # the wrist turns what it can
        far = weighted.inverse_kinematics(q_deg, target, orientation_weight=0.01)
        weighted_misses.append(np.linalg.norm(weighted.forward_kinematics(far)[:3, 3] - target[:3, 3]))
        position_only = weighted.inverse_kinematics(q_deg, target, orientation_weight=0.0)
        assert np.linalg.norm(weighted.forward_kinematics(position_only)[:3, 3] - target[:3, 3]) < 1e-3
    print(f"\nposition miss, position first: max {max(misses) * 1e3:.4f} mm; placo-like weights at 0.01: "
          f"median {np.median(weighted_misses) * 1e3:.1f} mm")  # fmt: skip
    assert max(misses) < 1e-3
    # placo's soft trade-off (position_priority=False) gives up millimetres for degrees at the same weight
    assert np.median(weighted_misses) > 2e-3


def test_ik_stays_within_the_joint_limits(kin):
    target = np.eye(4)
    target[:3, 3] = [0.0, 0.0, 0.9]  # far above the arm: every joint would need to stretch further
    out = kin.inverse_kinematics(np.zeros(6), target)
    lo, hi = np.rad2deg(kin.arm.limits).T
    assert np.all(out[:5] >= lo - 1e-9) and np.all(out[:5] <= hi + 1e-9)
    assert kin.last_result.position_error > 0.3


def test_urdf_joint_limits():
    limits = urdf_joint_limits(so101.urdf_path().read_text())
    assert set(limits) == set(so101.MOTORS)
    assert limits["shoulder_pan"] == (-1.91986, 1.91986)


def _ee_action(pose: np.ndarray, gripper: float) -> dict[str, float]:
    from lerobot.utils.rotation import Rotation as LeRobotRotation

    rotvec = LeRobotRotation.from_matrix(pose[:3, :3]).as_rotvec()
    keys = ("ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz")
    return {**dict(zip(keys, [*pose[:3, 3], *rotvec], strict=True)), "ee.gripper_pos": gripper}


def _pipeline(kin, bounds, max_step=0.5):
    from lerobot.processor import (
        RobotProcessorPipeline,
        robot_action_observation_to_transition,
        transition_to_robot_action,
    )
    from lerobot.robots.so_follower.robot_kinematic_processor import (
        EEBoundsAndSafety,
        InverseKinematicsEEToJoints,
    )

    return RobotProcessorPipeline(
        steps=[
            EEBoundsAndSafety(end_effector_bounds=bounds, max_ee_step_m=max_step),
            InverseKinematicsEEToJoints(kinematics=kin, motor_names=list(so101.MOTORS)),
        ],
        to_transition=robot_action_observation_to_transition,
        to_output=transition_to_robot_action,
    )


def test_inside_lerobots_ee_steps(kin):
    from lerobot.robots.so_follower.robot_kinematic_processor import ForwardKinematicsJointsToEEObservation

    bounds = {"min": np.array([-0.5, -0.5, 0.0]), "max": np.array([0.5, 0.5, 0.5])}
    pipeline = _pipeline(kin, bounds)
    current = np.array([0.0, -40.0, 40.0, 50.0, 0.0, 30.0])
    observation = {f"{m}.pos": float(v) for m, v in zip(so101.MOTORS, current, strict=True)}
    goal = np.array([15.0, -10.0, 20.0, 45.0, 10.0])
    target = kin.forward_kinematics(goal)
    joints = pipeline((_ee_action(target, 55.0), observation))
    assert list(joints) == [f"{m}.pos" for m in so101.MOTORS]
    assert joints["gripper.pos"] == 55.0
    reached = kin.forward_kinematics([joints[f"{m}.pos"] for m in so101.ARM_JOINTS])
    assert np.linalg.norm(reached[:3, 3] - target[:3, 3]) < 1e-4
    assert np.degrees(Rotation.from_matrix(reached[:3, :3].T @ target[:3, :3]).magnitude()) < 0.1
    # LeRobot's FK observation step reads the same pose
    ee = ForwardKinematicsJointsToEEObservation(kinematics=kin, motor_names=list(so101.MOTORS)).observation(
        dict(joints)
    )
    np.testing.assert_allclose([ee["ee.x"], ee["ee.y"], ee["ee.z"]], target[:3, 3], atol=1e-4)
    # A target below the table is clipped onto the bounds before IK
    low = target.copy()
    low[2, 3] = -0.05
    pipeline.reset()
    clipped = pipeline((_ee_action(low, 55.0), observation))
    z = kin.forward_kinematics([clipped[f"{m}.pos"] for m in so101.ARM_JOINTS])[2, 3]
    assert abs(z - 0.0) < 1e-3
    # A jump larger than max_ee_step_m from the last commanded position is refused
    jumpy = _pipeline(kin, bounds, max_step=0.02)
    jumpy((_ee_action(kin.forward_kinematics(current), 30.0), observation))
    with pytest.raises(ValueError, match="EE jump"):
        jumpy((_ee_action(target, 30.0), observation))
