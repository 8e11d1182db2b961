import numpy as np
import pytest

from lerobot_scvla.robot import so101
from lerobot_scvla.robot.kinematics import ArmKinematics, KinematicsError, urdf_joint_names

# Two revolute joints about z, links of 0.3 and 0.2 m along x, then a tool 0.05 m further along x.
PLANAR = """<?xml version="1.0"?>
<robot name="planar">
  <link name="base"/><link name="upper"/><link name="lower"/><link name="tool"/>
  <joint name="j1" type="revolute"><parent link="base"/><child link="upper"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1"
        velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="upper"/><child link="lower"/>
    <origin xyz="0.3 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1"
        velocity="1"/></joint>
  <joint name="fixed_tool" type="fixed"><parent link="lower"/><child link="tool"/>
    <origin xyz="0.25 0 0" rpy="0 0 0"/></joint>
</robot>
"""


@pytest.fixture
def planar(tmp_path):
    path = tmp_path / "planar.urdf"
    path.write_text(PLANAR)
    return path


def test_forward_kinematics_of_a_planar_arm(planar):
    arm = ArmKinematics(planar, ["j1", "j2"], "tool")
    q = np.array([[0.0, 0.0], [np.pi / 2, 0.0], [0.3, -0.7]])
    poses = arm.forward(q)
    for pose, (a, b) in zip(poses, q, strict=True):
        x = 0.3 * np.cos(a) + 0.25 * np.cos(a + b)
        y = 0.3 * np.sin(a) + 0.25 * np.sin(a + b)
        np.testing.assert_allclose(pose[:3, 3], [x, y, 0.1], atol=1e-6)  # SAPIEN's poses are float32
        np.testing.assert_allclose(pose[:3, 0], [np.cos(a + b), np.sin(a + b), 0.0], atol=1e-6)


def test_inverse_kinematics_round_trip_and_residual(planar):
    arm = ArmKinematics(planar, ["j1", "j2"], "tool")
    target = arm.forward([0.4, 0.9])
    result = arm.inverse(target, initial=[0.3, 0.5])
    assert result.converged and result.position_error < 1e-4 and result.rotation_error_deg < 0.01
    out_of_reach = target.copy()
    out_of_reach[:3, 3] = [2.0, 0.0, 0.1]
    far = arm.inverse(out_of_reach, initial=[0.0, 0.1], max_iterations=200)
    assert not far.converged and far.position_error > 1.0


def test_urdf_mismatch_names_the_flags(planar):
    with pytest.raises(KinematicsError, match="--joint_map") as err:
        ArmKinematics(planar, ["shoulder_pan", "j2"], "tool")
    assert "shoulder_pan" in str(err.value) and "j1" in str(err.value)
    with pytest.raises(KinematicsError, match="--tool_link"):
        ArmKinematics(planar, ["j1", "j2"], "gripper_frame_link")
    with pytest.raises(FileNotFoundError, match="--urdf"):
        ArmKinematics(planar.with_name("none.urdf"), ["j1"], "tool")
    assert urdf_joint_names(PLANAR) == ["j1", "j2"]


def test_joints_left_out_are_held_at_zero(planar):
    arm = ArmKinematics(planar, ["j1"], "tool")
    np.testing.assert_allclose(
        arm.forward([0.5])[:3, 3], ArmKinematics(planar, ["j1", "j2"], "tool").forward([0.5, 0.0])[:3, 3]
    )


def test_so101_urdf_from_the_wheel_matches_lerobots_motor_names():
    path = so101.urdf_path("new")
    assert path.is_file() and so101.urdf_path("old").is_file()
    assert set(urdf_joint_names(path.read_text())) == set(so101.MOTORS)
    arm = ArmKinematics(path, list(so101.ARM_JOINTS), so101.TOOL_LINK)
    home = arm.forward(np.zeros(5))
    # At the middle of every range the arm reaches forward; the tool's z axis (approach) points along +x.
    assert 0.3 < home[0, 3] < 0.45 and abs(home[1, 3]) < 1e-3
    np.testing.assert_allclose(home[:3, 2], [1.0, 0.0, 0.0], atol=1e-3)
    # Shoulder pan turns the tool about the (offset) pan axis, vertical: the height stays.
    turned = arm.forward(np.array([np.pi / 2, 0, 0, 0, 0]))
    assert turned[0, 3] < 0.06 and abs(turned[1, 3]) > 0.3
    assert abs(turned[2, 3] - home[2, 3]) < 1e-6
    with pytest.raises(ValueError, match="'new' or 'old'"):
        so101.urdf_path("middle")
