"""``scvla-build-keyframes`` on recordings written here, and on the real SO-101 recordings of ../shared."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset

from dataset_builders.keyframes.build import build_keyframes
from dataset_builders.keyframes.cli import main as cli_main
from dataset_builders.keyframes.config import BuildKeyframesConfig
from dataset_builders.keyframes.source import RecordingError
from dataset_builders.keyframes.write import KEYFRAME_OBSERVATION, KEYFRAME_REASONS, REASON_BITS
from lerobot_scvla.robot import so101
from lerobot_scvla.robot.camera_calibration import CameraCalibration, tool_pose_9
from lerobot_scvla.robot.keyframes import GRASP, RELEASE
from lerobot_scvla.robot.kinematics import ArmKinematics
from lerobot_scvla.testing.recordings import SO101_NAMES, so101_pick_joints, write_recording

DEV = Path(__file__).resolve().parents[3] / "shared" / "lerobot_dev"
needs_dev = pytest.mark.skipif(not DEV.is_dir(), reason=f"the real SO-101 recordings are not at {DEV}")


def _frames(episode_index: int, length: int, size: tuple[int, int] = (24, 32)) -> np.ndarray:
    """Frames whose pixels encode (episode, frame), so a test can tell which frame it got."""
    frames = np.zeros((length, *size, 3), dtype=np.uint8)
    frames[..., 0] = np.arange(length, dtype=np.uint8)[:, None, None]
    frames[..., 1] = episode_index * 40
    frames[..., 2] = 128
    return frames


@pytest.fixture(scope="module")
def pick_recording(tmp_path_factory) -> tuple[Path, list]:
    root = tmp_path_factory.mktemp("rec") / "so101_pick"
    episodes = [so101_pick_joints(seed) for seed in (0, 1)]
    write_recording(
        root,
        [e.state for e in episodes],
        SO101_NAMES,
        repo_id="local/so101_pick",
        images=[_frames(i, len(e.state)) for i, e in enumerate(episodes)],
    )
    return root, episodes


def _camera(tmp_path: Path) -> Path:
    camera_from_base = np.eye(4)
    camera_from_base[:3, :3] = np.array([[0, -1, 0], [0, 0, -1], [1, 0, 0]], dtype=float)
    camera_from_base[:3, 3] = [0.0, 0.2, 0.6]
    path = tmp_path / "camera.json"
    calibration = CameraCalibration(
        camera_from_base, np.diag([40.0, 40.0, 1.0]), (24, 32), "observation.images.front"
    )
    path.write_text(json.dumps(calibration.to_json()))
    return path


def test_keyframe_dataset_pairs_the_previous_keyframes_image_with_the_next_pose(pick_recording, tmp_path):
    root, episodes = pick_recording
    out = tmp_path / "keyframes"
    camera_path = _camera(tmp_path)
    summary = build_keyframes(
        BuildKeyframesConfig(
            repo_id="local/so101_pick",
            root=str(root),
            output_repo_id="local/so101_pick_keyframes",
            output_root=str(out),
            camera_calibration=str(camera_path),
        )
    )
    ds = LeRobotDataset("local/so101_pick_keyframes", root=out)
    assert ds.meta.total_episodes == 2
    assert ds.features["action"]["shape"] == (10,) and ds.features["action"]["names"][-1] == "gripper_open"
    camera = json.loads(camera_path.read_text())
    arm = ArmKinematics(so101.urdf_path(), list(so101.ARM_JOINTS), so101.TOOL_LINK)
    for e, (episode, ep_summary) in enumerate(zip(episodes, summary["episodes"], strict=True)):
        keyframes = ep_summary["keyframe_list"]
        frames = [k["frame_index"] for k in keyframes]
        # By construction: the grasp and the release (exact), each arrival (the rule fires within 5 frames).
        assert any(GRASP in k["reasons"] and abs(k["frame_index"] - episode.grasp) <= 1 for k in keyframes)
        assert any(
            RELEASE in k["reasons"] and abs(k["frame_index"] - episode.release) <= 1 for k in keyframes
        )
        for arrival in episode.arrivals:
            assert any(0 <= arrival - f <= 5 for f in frames), (arrival, frames)
        rows = [ds[i] for i in range(len(ds)) if int(ds[i]["episode_index"]) == e]
        assert len(rows) == len(keyframes)
        previous = 0
        for row, k in zip(rows, keyframes, strict=True):
            tool = arm.forward(np.deg2rad(episode.state[k["frame_index"], :5]))
            expected = tool_pose_9(tool, np.asarray(camera["extrinsics"]))
            np.testing.assert_allclose(row["action"][:9].numpy(), expected, atol=1e-5)
            assert float(row["action"][9]) == (1.0 if k["gripper_open"] else 0.0)
            # The image is the previous keyframe's (PNG: lossless), the state is that frame's.
            assert int(row[KEYFRAME_OBSERVATION]) == previous
            image = row["observation.images.front"].numpy()
            assert (
                round(float(image[0, 0, 0]) * 255) == previous % 256
                and round(float(image[1, 0, 0]) * 255) == e * 40
            )
            np.testing.assert_allclose(row["observation.state"].numpy(), episode.state[previous], atol=1e-4)
            bits = int(row[KEYFRAME_REASONS])
            assert {r for r, b in REASON_BITS.items() if bits & b} == set(k["reasons"])
            previous = k["frame_index"]
    saved = json.loads((out / "meta" / "keyframes_summary.json").read_text())
    assert saved["pose_frame"] == "camera" and saved["totals"]["keyframes"] == len(ds)


def test_dry_run_reads_parquet_only_and_an_existing_output_is_kept(pick_recording, tmp_path):
    root, _ = pick_recording
    summary_path = tmp_path / "summary.json"
    build_keyframes(
        BuildKeyframesConfig(
            repo_id="local/so101_pick", root=str(root), dry_run=True, summary_path=str(summary_path)
        )
    )
    saved = json.loads(summary_path.read_text())
    assert saved["dry_run"] and saved["pose_frame"] == "base" and saved["totals"]["gripper_close"] == 2
    first = saved["episodes"][0]["keyframe_list"][0]
    assert len(first["base_position_m"]) == 3 and np.asarray(first["base_rotation"]).shape == (3, 3)
    out = tmp_path / "exists"
    out.mkdir()
    cfg = BuildKeyframesConfig(
        repo_id="local/so101_pick",
        root=str(root),
        output_repo_id="local/k",
        output_root=str(out),
        pose_frame="base",
    )
    with pytest.raises(FileExistsError, match="--overwrite"):
        build_keyframes(cfg)


def test_end_effector_features_and_normalized_units(tmp_path):
    episode = so101_pick_joints(3)
    arm = ArmKinematics(so101.urdf_path(), list(so101.ARM_JOINTS), so101.TOOL_LINK)
    tools = arm.forward(np.deg2rad(episode.state[:, :5]))
    from scipy.spatial.transform import Rotation

    ee = np.concatenate(
        [tools[:, :3, 3], Rotation.from_matrix(tools[:, :3, :3]).as_rotvec(), episode.state[:, 5:]], axis=1
    )
    names = ["ee.x", "ee.y", "ee.z", "ee.wx", "ee.wy", "ee.wz", "ee.gripper_pos"]
    root = write_recording(tmp_path / "ee", [ee], names, repo_id="local/ee")
    summary = build_keyframes(
        BuildKeyframesConfig(
            repo_id="local/ee", root=str(root), dry_run=True, summary_path=str(tmp_path / "ee.json")
        )
    )
    assert summary["pose_source"] == "ee_features" and summary["urdf"] is None
    for k in summary["episodes"][0]["keyframe_list"]:
        np.testing.assert_allclose(k["base_position_m"], tools[k["frame_index"], :3, 3], atol=1e-5)
    # The same arm in LeRobot's -100..100 units with its calibration file.
    ranges = {m: (1000, 3000) for m in so101.MOTORS}
    calibration = tmp_path / "follower.json"
    calibration.write_text(
        json.dumps(
            {
                m: {"id": i, "drive_mode": 0, "homing_offset": 0, "range_min": a, "range_max": b}
                for i, (m, (a, b)) in enumerate(ranges.items())
            }
        )
    )
    normalized = episode.state.copy()
    normalized[:, :5] = (
        episode.state[:, :5] * 4095 / 360 / 1000 * 100
    )  # degrees -> ticks from the middle -> -100..100
    root = write_recording(tmp_path / "norm", [normalized], SO101_NAMES, repo_id="local/norm")
    summary = build_keyframes(
        BuildKeyframesConfig(
            repo_id="local/norm",
            root=str(root),
            dry_run=True,
            joint_units="normalized",
            calibration=str(calibration),
            summary_path=str(tmp_path / "norm.json"),
        )
    )
    for k in summary["episodes"][0]["keyframe_list"]:
        np.testing.assert_allclose(k["base_position_m"], tools[k["frame_index"], :3, 3], atol=1e-4)


def test_bad_recordings_get_errors_that_name_the_key_and_the_flag(tmp_path, capsys):
    bimanual = np.zeros((40, 34))
    names = [f"{side}_{j}.pos" for side in ("left", "right") for j in range(17)]
    root = write_recording(
        tmp_path / "bi", [bimanual], names, repo_id="local/bi", robot_type="bi_so101_follower"
    )
    cfg = BuildKeyframesConfig(repo_id="local/bi", root=str(root), dry_run=True, gripper_joint="left_16")
    with pytest.raises(RecordingError, match="--ignore_joints") as err:
        build_keyframes(cfg)
    assert (
        "34 values" in str(err.value) and "left_0.pos" in str(err.value) and "--joint_map" in str(err.value)
    )
    root = write_recording(tmp_path / "nogrip", [np.zeros((20, 5))], SO101_NAMES[:5], repo_id="local/ng")
    with pytest.raises(RecordingError, match="--gripper_joint"):
        build_keyframes(BuildKeyframesConfig(repo_id="local/ng", root=str(root), dry_run=True))
    root = write_recording(
        tmp_path / "koch",
        [so101_pick_joints().state],
        SO101_NAMES,
        repo_id="local/koch",
        robot_type="koch_follower",
    )
    with pytest.raises(RecordingError, match="--urdf"):
        build_keyframes(BuildKeyframesConfig(repo_id="local/koch", root=str(root), dry_run=True))
    with pytest.raises(RecordingError, match="--root"):
        build_keyframes(BuildKeyframesConfig(repo_id="local/x", root=str(tmp_path / "nothing"), dry_run=True))
    # The CLI prints one line and exits 2, for the config's own checks too.
    with pytest.raises(SystemExit) as exit_info:
        cli_main(["--repo_id=local/x", f"--root={tmp_path}"])
    assert exit_info.value.code == 2 and "--output_repo_id is required" in capsys.readouterr().err


@needs_dev
def test_dry_run_on_the_real_so101_recordings(tmp_path):
    summary = build_keyframes(
        BuildKeyframesConfig(
            repo_id="dev/allen",
            root=str(DEV / "so101_allen_vla"),
            dry_run=True,
            summary_path=str(tmp_path / "a.json"),
        )
    )
    totals = json.loads((tmp_path / "a.json").read_text())["totals"]
    assert totals["episodes"] == 7 and totals["frames"] == 2537
    # Each episode of "soarm_grasp" grasps at least once and opens again; keyframes stay a few per second.
    for episode in summary["episodes"]:
        assert episode["gripper_events"]["close"] >= 1 and episode["gripper_events"]["open"] >= 1
        assert 3 <= episode["keyframes"] <= episode["frames"] / 15
        heights = [k["base_position_m"][2] for k in episode["keyframe_list"]]
        assert -0.05 < min(heights) < 0.1 and max(heights) < 0.45  # the table and the arm's reach, in metres


@needs_dev
def test_real_recordings_without_their_videos_or_cameras(tmp_path):
    with pytest.raises(RecordingError, match="video file .*file-000.mp4.* is missing") as err:
        build_keyframes(
            BuildKeyframesConfig(
                repo_id="dev/allen",
                root=str(DEV / "so101_allen_vla"),
                output_repo_id="local/k",
                output_root=str(tmp_path / "k"),
                pose_frame="base",
            )
        )
    assert "--dry_run=true" in str(err.value)
    with pytest.raises(RecordingError, match="recorded without cameras"):
        build_keyframes(
            BuildKeyframesConfig(
                repo_id="dev/techin",
                root=str(DEV / "so101_techin517"),
                output_repo_id="local/k",
                output_root=str(tmp_path / "k"),
                pose_frame="base",
            )
        )
    assert not (tmp_path / "k").exists()


def test_the_camera_can_come_as_flags(pick_recording, tmp_path):
    root, episodes = pick_recording
    camera = json.loads(_camera(tmp_path).read_text())
    summary = build_keyframes(
        BuildKeyframesConfig(
            repo_id="local/so101_pick",
            root=str(root),
            dry_run=True,
            summary_path=str(tmp_path / "s.json"),
            camera_extrinsics=camera["extrinsics"],
        )
    )
    first = summary["episodes"][0]["keyframe_list"][0]
    arm = ArmKinematics(so101.urdf_path(), list(so101.ARM_JOINTS), so101.TOOL_LINK)
    tool = arm.forward(np.deg2rad(episodes[0].state[first["frame_index"], :5]))
    np.testing.assert_allclose(
        first["pose_camera"], tool_pose_9(tool, np.asarray(camera["extrinsics"])), atol=1e-4
    )
    with pytest.raises(RecordingError, match="not both"):
        build_keyframes(
            BuildKeyframesConfig(
                repo_id="local/so101_pick",
                root=str(root),
                dry_run=True,
                camera_extrinsics=camera["extrinsics"],
                camera_calibration=str(tmp_path / "camera.json"),
            )
        )
