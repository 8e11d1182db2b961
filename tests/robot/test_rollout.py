"""The keyframe rollout on the simulated SO-101: pose -> base-frame target -> LeRobot's IK steps -> joints.

Most tests run the simulated robot without its camera (kinematics only, no Vulkan, fast) and a pose source
whose poses are known (tool poses of chosen joints, written in the camera frame); one loads a real LeRobot
checkpoint (``scvla_constant``) through ``--policy.path``; the rendering test runs a tiny SC-VLA (random
weights, 7-DoF answer) on the rendered robot with the cabinet, through ``scvla-rollout``'s ``main``.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from lerobot_scvla.robot import so101
from lerobot_scvla.robot.camera_calibration import tool_pose_9
from lerobot_scvla.robot.lerobot_kinematics import PinocchioRobotKinematics
from lerobot_scvla.robot.rollout import KeyframeRollout, RolloutError, RolloutSettings, tool_target
from lerobot_scvla.testing.sim_so101_robot import SimSO101Robot, SimSO101RobotConfig

START = [0.0, -60.0, 60.0, 40.0, 0.0, 50.0]
# Arm joints (degrees) whose tool poses are the reachable keyframes.
REACHABLE = [[10.0, -20.0, 30.0, 50.0, 10.0], [-15.0, 10.0, 10.0, 60.0, -20.0], [0.0, -40.0, 50.0, 30.0, 0.0]]


@pytest.fixture
def robot(tmp_path):
    robot = SimSO101Robot(SimSO101RobotConfig(render=False, initial_joints=START, calibration_dir=tmp_path))
    robot.connect()
    yield robot
    robot.disconnect()


@pytest.fixture(scope="module")
def kin() -> PinocchioRobotKinematics:
    return PinocchioRobotKinematics.so101()


class Poses:
    """A pose source: the listed actions, then the stop pose; records what it was shown."""

    def __init__(self, actions):
        self.actions = [np.asarray(a, dtype=np.float64) for a in actions]
        self.seen: list[dict] = []
        self.resets = 0

    def reset(self):
        self.resets += 1

    def __call__(self, observation):
        self.seen.append(dict(observation))
        index = len(self.seen) - 1
        return self.actions[index] if index < len(self.actions) else np.zeros(9)


def _camera_pose(robot, tool: np.ndarray, gripper_open: float | None = None) -> np.ndarray:
    pose = tool_pose_9(tool, robot.camera_calibration().camera_from_base)
    return pose if gripper_open is None else np.append(pose, gripper_open)


def _record_commands(robot) -> list[dict]:
    sent: list[dict] = []
    send = robot.send_action

    def recording(action):
        sent.append(dict(action))
        return send(action)

    robot.send_action = recording
    return sent


def test_tool_target_inverts_tool_pose_9(robot, kin):
    tool = kin.forward_kinematics(REACHABLE[0])
    ext = robot.camera_calibration().camera_from_base
    # SAPIEN's FK is float32: orthonormalizing it moves it by ~1e-7
    np.testing.assert_allclose(tool_target(tool_pose_9(tool, ext), ext), tool, atol=1e-6)
    np.testing.assert_allclose(tool_target(tool_pose_9(tool), None), tool, atol=1e-6)


def test_reachable_keyframes_are_reached_in_small_joint_steps(robot, kin):
    actions = [
        _camera_pose(robot, kin.forward_kinematics(q), g) for q, g in zip(REACHABLE, (1, 0, 1), strict=True)
    ]
    source = Poses(actions)
    sent = _record_commands(robot)
    settings = RolloutSettings(camera=None, max_keyframes=10, max_joint_step_deg=3.0, gripper_closed=4.0)
    report = KeyframeRollout(robot, source, kin, robot.camera_calibration(), settings).run()
    assert report.end_reason == "stop" and [k.outcome for k in report.keyframes] == ["moved"] * 3 + ["stop"]
    assert source.resets == 4
    for k, q in zip(report.keyframes, REACHABLE, strict=False):
        assert k.ik_position_mm < 0.1 and k.ik_rotation_deg < 0.1 and not k.unreachable
        assert k.reach_position_mm < 1.0 and k.reach_rotation_deg < 0.5  # servo ticks of 0.088 deg
        np.testing.assert_allclose(k.reached_joints[:5], q, atol=0.1)
        assert k.max_step_deg <= 3.0 + 1e-9 and k.clipped_mm < 1e-6
    print("\n" + "\n".join(
        f"keyframe {k.index}: IK {k.ik_position_mm:.4f} mm / {k.ik_rotation_deg:.4f} deg, reach "
        f"{k.reach_position_mm:.3f} mm / {k.reach_rotation_deg:.3f} deg in {k.steps} steps"
        for k in report.keyframes[:3]
    ))  # fmt: skip
    # Every command moves each arm joint by at most the flag; the gripper changes only after the arm stops.
    arm = np.array([[c[f"{m}.pos"] for m in so101.ARM_JOINTS] for c in sent])
    previous = np.vstack([START[:5], arm[:-1]])
    assert np.abs(arm - previous).max() <= 3.0 + 1e-9
    grippers = [k.gripper for k in report.keyframes[:3]]
    assert grippers == [60.0, 4.0, 60.0]
    assert report.keyframes[1].reached_joints[5] == pytest.approx(4.0)
    assert robot.get_observation()["gripper.pos"] == pytest.approx(60.0)
    # The policy saw the joints the robot reported after each move.
    assert source.seen[1]["shoulder_pan.pos"] == pytest.approx(report.keyframes[0].reached_joints[0])
    summary = report.to_json()["summary"]
    assert summary["moved"] == 3 and summary["unreachable"] == 0 and summary["reach_position_mm"]["max"] < 1.0


def test_an_unreachable_target_is_reported(robot, kin):
    far = np.eye(4)
    far[:3, :3] = kin.forward_kinematics(REACHABLE[0])[:3, :3]
    far[:3, 3] = [0.47, 0.0, 0.35]  # inside the workspace box, beyond the arm's reach
    settings = RolloutSettings(camera=None, max_keyframes=1, max_ee_step_m=0.6, unreachable_mm=10.0)
    report = KeyframeRollout(
        robot, Poses([_camera_pose(robot, far)]), kin, robot.camera_calibration(), settings
    ).run()
    k = report.keyframes[0]
    assert k.outcome == "moved" and k.unreachable and k.ik_position_mm > 50.0 and k.reach_position_mm > 50.0
    assert report.summary()["unreachable"] == 1
    # --stop_on_unreachable: reported, not moved
    before = robot.get_observation()
    strict = RolloutSettings(camera=None, max_keyframes=3, max_ee_step_m=0.6, stop_on_unreachable=True)
    report = KeyframeRollout(
        robot, Poses([_camera_pose(robot, far)]), kin, robot.camera_calibration(), strict
    ).run()
    assert report.end_reason == "unreachable" and report.keyframes[0].outcome == "unreachable"
    assert robot.get_observation() == before


def test_an_out_of_reach_orientation_still_reaches_the_contact_point(robot, kin):
    """The SO-101 has 5 joints: the tool turned 30 deg about the vertical keeps its point, not its yaw."""
    tool = kin.forward_kinematics(REACHABLE[2])
    tool[:3, :3] = Rotation.from_euler("z", 30, degrees=True).as_matrix() @ tool[:3, :3]
    settings = RolloutSettings(camera=None, max_keyframes=1)
    report = KeyframeRollout(
        robot, Poses([_camera_pose(robot, tool)]), kin, robot.camera_calibration(), settings
    ).run()
    k = report.keyframes[0]
    print(
        f"\nyawed 30 deg: IK {k.ik_position_mm:.4f} mm / {k.ik_rotation_deg:.1f} deg (up {k.ik_up_deg:.1f})"
    )
    assert not k.unreachable and k.ik_position_mm < 1.0 and k.reach_position_mm < 1.5
    assert 5.0 < k.ik_rotation_deg <= 30.0 + 1e-6


def test_safety_bounds_and_jumps(robot, kin):
    low = kin.forward_kinematics(REACHABLE[1])
    low[2, 3] = -0.05  # below the table
    calib = robot.camera_calibration()
    report = KeyframeRollout(robot, Poses([_camera_pose(robot, low)]), kin, calib,
                             RolloutSettings(camera=None, max_keyframes=1)).run()  # fmt: skip
    k = report.keyframes[0]
    assert k.clipped_mm > 35.0 and k.commanded_position[2] == pytest.approx(-0.01)
    before = robot.get_observation()
    jumpy = RolloutSettings(camera=None, max_keyframes=2, max_ee_step_m=0.02)
    far = kin.forward_kinematics(REACHABLE[0])
    report = KeyframeRollout(robot, Poses([_camera_pose(robot, far)]), kin, calib, jumpy).run()
    assert report.end_reason == "refused" and "max_ee_step_m" in report.keyframes[0].message
    assert robot.get_observation() == before


def test_clear_errors(robot, kin, tmp_path):
    calib = robot.camera_calibration()
    with pytest.raises(RolloutError, match="--camera"):
        KeyframeRollout(robot, Poses([]), kin, calib, RolloutSettings(camera="wrist"))
    with pytest.raises(RolloutError, match="--camera_calibration"):
        KeyframeRollout(robot, Poses([]), kin, None, RolloutSettings(camera=None))
    KeyframeRollout(robot, Poses([]), kin, None, RolloutSettings(camera=None, pose_frame="base"))
    wrong = PinocchioRobotKinematics(so101.urdf_path(), so101.TOOL_LINK, list(so101.ARM_JOINTS[::-1]))
    with pytest.raises(RolloutError, match="--urdf"):
        KeyframeRollout(robot, Poses([]), wrong, calib, RolloutSettings(camera=None))
    with pytest.raises(RolloutError, match="--ee_bounds_min"):
        RolloutSettings(ee_bounds_min=[0, 0, 1], ee_bounds_max=[1, 1, 0.5]).check()


def _constant_checkpoint(path, pose, image_shape=None):
    """A ``scvla_constant`` checkpoint whose MIN_MAX statistics centre on ``pose``: it answers ``pose``."""
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.baselines.configuration_constant_pose import ConstantPoseConfig
    from lerobot_scvla.baselines.modeling_constant_pose import ConstantPosePolicy

    cfg = ConstantPoseConfig(device="cpu", push_to_hub=False)
    cfg.input_features = {}
    if image_shape is not None:
        cfg.input_features["observation.images.front"] = PolicyFeature(
            type=FeatureType.VISUAL, shape=image_shape
        )
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(9,))}
    policy = ConstantPosePolicy(cfg)  # its pose parameter is 0: the middle of [min, max]
    pose = torch.as_tensor(pose, dtype=torch.float32)
    stats = {"action": {"min": pose - 0.5, "max": pose + 0.5}}
    pre, post = make_pre_post_processors(cfg, dataset_stats=stats)
    for part in (policy, pre, post):
        part.save_pretrained(path)
    return path


def _cli(argv, capsys):
    from lerobot_scvla.robot.rollout_cli import main

    with pytest.raises(SystemExit) as exit_info:
        main(argv)
    return exit_info.value.code, capsys.readouterr().err


def test_a_lerobot_checkpoint_through_the_cli(robot, kin, tmp_path, capsys):
    from lerobot_scvla.robot.rollout_cli import main

    tool = kin.forward_kinematics(REACHABLE[1])
    ckpt = _constant_checkpoint(tmp_path / "ckpt", _camera_pose(robot, tool))
    report_path = tmp_path / "report.json"
    base = ["--robot.type=scvla_sim_so101", "--robot.render=false", f"--robot.calibration_dir={tmp_path}",
            f"--robot.initial_joints={START}", f"--policy.path={ckpt}"]  # fmt: skip
    main([*base, "--camera=null", "--max_keyframes=2", f"--report_path={report_path}"])
    data = json.loads(report_path.read_text())
    assert data["summary"]["keyframes"] == 2 and data["summary"]["end_reason"] == "max_keyframes"
    assert data["info"]["camera_calibration"] == "robot" and data["robot_type"] == "scvla_sim_so101"
    first = data["keyframes"][0]
    np.testing.assert_allclose(first["action"], _camera_pose(robot, tool), atol=1e-5)
    assert first["ik_position_mm"] < 0.1 and first["reach_position_mm"] < 1.0
    np.testing.assert_allclose(first["reached_joints"][:5], REACHABLE[1], atol=0.1)
    assert data["keyframes"][1]["steps"] == 1  # the same pose again: already there
    # Clear errors, exit status 2, one line naming the flag
    code, err = _cli([*base, "--camera=wrist"], capsys)
    assert code == 2 and "--camera" in err and "wrist" in err
    planar = tmp_path / "planar.urdf"
    joint = '<joint name="j" type="revolute"><parent link="a"/><child link="b"/><limit lower="-1" upper="1"/>'
    planar.write_text(f'<robot name="p"><link name="a"/><link name="b"/>{joint}</joint></robot>')
    code, err = _cli([*base, "--camera=null", f"--urdf={planar}"], capsys)
    assert code == 2 and "--urdf" in err and "shoulder_pan" in err
    code, err = _cli([*base, "--camera=null", f"--camera_calibration={tmp_path / 'none.json'}"], capsys)
    assert code == 2 and "--camera_calibration" in err
    code, err = _cli([*base[:-1], f"--policy.path={tmp_path / 'none'}"], capsys)
    assert code == 2 and "--policy.path" in err
    code, err = _cli(
        ["--robot.type=koch_follower", "--robot.port=/dev/null", f"--policy.path={ckpt}"], capsys
    )
    assert code == 2 and "--robot.type" in err and "dynamixel" in err  # its motor SDK is not installed here
    from types import SimpleNamespace

    from lerobot_scvla.robot.rollout_cli import PolicyPath, RolloutConfig, arm_kinematics

    koch = SimpleNamespace(name="koch_follower", observation_features=robot.observation_features)
    cfg = RolloutConfig(robot=robot.config, policy=PolicyPath(str(ckpt)))
    with pytest.raises(RolloutError, match="No default URDF .*--urdf"):
        arm_kinematics(koch, cfg)


def test_a_real_so101_follower_config_is_checked_before_it_connects(tmp_path, capsys):
    """LeRobot's so101_follower (never connected here): the SO-101 URDF fits its motors; bad set-ups stop."""
    import draccus

    from lerobot_scvla.robot.rollout_cli import RolloutConfig, arm_kinematics, make_robot, register_robots

    ckpt = _constant_checkpoint(tmp_path / "ckpt", np.array([0, 0, 0.5, 0, 0, 1, 1, 0, 0]))
    cameras = "{wrist: {type: opencv, index_or_path: 0, width: 640, height: 480, fps: 30}}"
    argv = ["--robot.type=so101_follower", "--robot.port=/dev/null", f"--robot.calibration_dir={tmp_path}",
            f"--robot.cameras={cameras}", f"--policy.path={ckpt}"]  # fmt: skip
    register_robots()
    cfg = draccus.parse(RolloutConfig, args=argv)
    robot = make_robot(cfg.robot)
    assert type(robot).__name__ == "SOFollower" and not robot.is_connected
    assert arm_kinematics(robot, cfg).joint_names == list(so101.ARM_JOINTS)
    code, err = _cli([*argv, f"--camera_calibration={tmp_path / 'none.json'}"], capsys)
    assert code == 2 and "--camera_calibration" in err
    wrist = tmp_path / "wrist.json"
    wrist.write_text(json.dumps({"extrinsics": np.eye(4).tolist(), "camera_key": "observation.images.wrist"}))
    code, err = _cli([*argv, f"--camera_calibration={wrist}"], capsys)
    assert code == 2 and "images.wrist" in err and "--camera" in err  # the default --camera=front: not it
    code, err = _cli([*argv, "--camera=front", "--camera_calibration=", "--pose_frame=base"], capsys)
    assert code == 2 and "no camera 'front'" in err
    code, err = _cli(
        [*argv, "--camera=wrist", f"--camera_calibration={wrist}", "--robot.use_degrees=false"], capsys
    )
    assert code == 2 and "--robot.use_degrees=true" in err


def _tiny_scvla_checkpoint(path, centre):
    """A tiny SC-VLA (random weights, the 7-DoF action) whose contact points lie within 4 cm of ``centre``."""
    from lerobot.configs.types import FeatureType, PolicyFeature
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig, config_blocks
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    blocks = config_blocks()
    tiny = blocks["tiny"](image_grid=2, lm_hidden_size=32, lm_layers=1, lm_heads=2, lm_kv_heads=2,
                          lm_intermediate_size=64)  # fmt: skip
    cfg = SCVLAConfig(
        device="cpu", push_to_hub=False, image_size=32, tiny=tiny, adapters=blocks["adapters"](rank=2)
    )
    cfg.input_features = {
        "observation.images.front": PolicyFeature(type=FeatureType.VISUAL, shape=(3, 96, 128))
    }
    cfg.output_features = {"action": PolicyFeature(type=FeatureType.ACTION, shape=(10,))}
    torch.manual_seed(0)
    policy = SCVLAPolicy(cfg)
    low = torch.tensor([*(np.asarray(centre[:3]) - 0.04), -1, -1, -1, -1, -1, -1, 0.0], dtype=torch.float32)
    high = torch.tensor([*(np.asarray(centre[:3]) + 0.04), 1, 1, 1, 1, 1, 1, 1.0], dtype=torch.float32)
    pre, post = make_pre_post_processors(cfg, dataset_stats={"action": {"min": low, "max": high}})
    for part in (policy, pre, post):
        part.save_pretrained(path)
    return path


@pytest.mark.slow
@pytest.mark.render
def test_sc_vla_on_the_rendered_robot_with_the_cabinet(render_device, tmp_path, kin):
    """A tiny SC-VLA (random weights) sees the rendered camera and drives the arm through scvla-rollout."""
    from lerobot_scvla.robot.rollout_cli import main

    calibration = tmp_path / "camera.json"  # written on connect, as a real set-up's measured file
    cfg = SimSO101RobotConfig(
        cabinet=True, initial_joints=START, calibration_dir=tmp_path, calibration_path=str(calibration)
    )
    robot = SimSO101Robot(cfg)
    robot.connect()
    assert json.loads(calibration.read_text())["camera_key"] == "observation.images.front"
    image = robot.get_observation()["front"]
    assert image.shape == (96, 128, 3) and image.dtype == np.uint8 and image.std() > 2
    handle_in_camera = robot.camera_calibration().camera_from_base @ np.append(robot.handle_position, 1.0)
    robot.disconnect()
    ckpt = _tiny_scvla_checkpoint(tmp_path / "scvla", handle_in_camera)
    report_path = tmp_path / "report.json"
    main(["--robot.type=scvla_sim_so101", "--robot.cabinet=true", f"--robot.calibration_dir={tmp_path}",
          f"--robot.initial_joints={START}",
          f"--policy.path={ckpt}", f"--camera_calibration={calibration}", "--camera=front",
          "--task=Open the drawer", "--max_keyframes=2", "--max_ee_step_m=1.0",
          f"--report_path={report_path}"])  # fmt: skip
    data = json.loads(report_path.read_text())
    assert data["info"]["camera_calibration"] == str(calibration)
    for k in data["keyframes"]:
        assert len(k["action"]) == 10 and k["outcome"] in ("moved", "stop")
        if k["outcome"] == "moved":
            point = np.asarray(k["pose_camera"][:3])
            assert np.linalg.norm(point - handle_in_camera[:3]) < 0.08  # within the statistics' box
            assert k["gripper"] == (60.0 if k["action"][9] > 0.5 else 0.0)
            assert k["ik_position_mm"] is not None and k["reach_position_mm"] is not None
            assert k["unreachable"] == (k["ik_position_mm"] > 10.0)
    moves = [(k["outcome"], k["ik_position_mm"], k["reach_position_mm"]) for k in data["keyframes"]]
    print(f"\nSC-VLA keyframes (outcome, IK mm, reach mm): {moves}")
