import json

import numpy as np
import pytest
from lerobot.motors import Motor, MotorCalibration, MotorNormMode
from lerobot.motors.feetech import FeetechMotorsBus

from lerobot_scvla.robot.joint_units import JointUnits, MotorRange, read_calibration, to_radians


def _lerobot_normalize(raw: int, mode: MotorNormMode, drive_mode: int) -> float:
    """LeRobot's own conversion of a raw servo reading (no port opened)."""
    bus = FeetechMotorsBus(
        port="/dev/null",
        motors={"elbow_flex": Motor(1, "sts3215", mode)},
        calibration={"elbow_flex": MotorCalibration(1, drive_mode, 0, 1000, 3100)},
    )
    return bus._normalize({1: raw})[1]


@pytest.mark.parametrize("drive_mode", [0, 1])
@pytest.mark.parametrize("raw", [1000, 1500, 2050, 2900, 3100])
def test_normalized_units_convert_to_lerobots_degrees(raw, drive_mode):
    normalized = _lerobot_normalize(raw, MotorNormMode.RANGE_M100_100, drive_mode)
    degrees = _lerobot_normalize(raw, MotorNormMode.DEGREES, drive_mode)
    calibration = {"elbow_flex": MotorRange(1000, 3100, drive_mode)}
    # LeRobot's degrees ignore drive_mode while its -100..100 flips; the conversion undoes the flip.
    got = to_radians([normalized], ["elbow_flex"], JointUnits.NORMALIZED, calibration)
    np.testing.assert_allclose(np.rad2deg(got), [degrees], atol=1e-9)


def test_degrees_and_radians():
    np.testing.assert_allclose(to_radians([[90.0, -45.0]], ["a", "b"], "degrees"), [[np.pi / 2, -np.pi / 4]])
    np.testing.assert_allclose(to_radians([[1.0]], ["a"], "radians"), [[1.0]])


def test_normalized_without_calibration_names_the_flag(tmp_path):
    with pytest.raises(ValueError, match="--calibration"):
        to_radians([[0.0]], ["a"], "normalized")
    with pytest.raises(ValueError, match="'wrist_roll'"):
        to_radians([[0.0]], ["wrist_roll"], "normalized", {"a": MotorRange(0, 10)})


def test_read_calibration_reads_lerobots_file(tmp_path):
    path = tmp_path / "follower.json"
    entry = {"id": 1, "drive_mode": 0, "homing_offset": -12, "range_min": 800, "range_max": 3200}
    path.write_text(json.dumps({"shoulder_pan": entry}))
    assert read_calibration(path) == {"shoulder_pan": MotorRange(800, 3200, 0)}
    path.write_text(json.dumps({"shoulder_pan": {"id": 1}}))
    with pytest.raises(ValueError, match="range_min"):
        read_calibration(path)
    with pytest.raises(FileNotFoundError, match="--calibration"):
        read_calibration(tmp_path / "none.json")
