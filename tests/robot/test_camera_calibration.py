import json

import numpy as np
import pytest

from lerobot_scvla.robot.camera_calibration import CameraCalibration, read_camera_calibration, tool_pose_9


def _camera_looking_down_x() -> np.ndarray:
    """A camera at (-0.5, 0, 0.3) in the base frame looking along +x (OpenCV: z forward, y down)."""
    rotation_base_from_camera = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)
    base_from_camera = np.eye(4)
    base_from_camera[:3, :3] = rotation_base_from_camera
    base_from_camera[:3, 3] = [-0.5, 0.0, 0.3]
    return np.linalg.inv(base_from_camera)


def test_tool_pose_9_is_point_then_z_then_x_in_the_camera_frame():
    tool = np.eye(4)
    tool[:3, 3] = [0.3, 0.1, 0.3]
    pose = tool_pose_9(tool, _camera_looking_down_x())
    np.testing.assert_allclose(pose[:3], [-0.1, 0.0, 0.8], atol=1e-12)  # right of centre is +x: y_base<0
    np.testing.assert_allclose(pose[3:6], [0.0, -1.0, 0.0], atol=1e-12)  # base z (up) is camera -y
    np.testing.assert_allclose(pose[6:9], [0.0, 0.0, 1.0], atol=1e-12)  # base x is the camera's forward
    np.testing.assert_allclose(tool_pose_9(np.stack([tool, tool]))[:, :3], [[0.3, 0.1, 0.3]] * 2)


def test_calibration_file_round_trip_and_errors(tmp_path):
    calibration = CameraCalibration(
        _camera_looking_down_x(), np.diag([100.0, 100.0, 1.0]), (96, 128), "observation.images.front"
    )
    path = tmp_path / "cam.json"
    path.write_text(json.dumps(calibration.to_json()))
    back = read_camera_calibration(path)
    np.testing.assert_allclose(back.camera_from_base, calibration.camera_from_base)
    assert back.image_size == (96, 128) and back.camera_key == "observation.images.front"
    path.write_text(json.dumps({"intrinsics": np.eye(3).tolist()}))
    with pytest.raises(ValueError, match="no 'extrinsics'"):
        read_camera_calibration(path)
    with pytest.raises(ValueError, match="not a rotation"):
        CameraCalibration(np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="4x4"):
        CameraCalibration(np.eye(3))
    with pytest.raises(FileNotFoundError, match="--camera_calibration"):
        read_camera_calibration(tmp_path / "none.json")
