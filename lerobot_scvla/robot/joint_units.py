"""LeRobot's motor units to a URDF's joint angles (radians).

LeRobot's Feetech arms (SO-100 / SO-101, Koch) report each motor in one of three normalizations
(``lerobot.motors.motors_bus.MotorNormMode``), from the arm's calibration file (``range_min`` / ``range_max``
in raw ticks, ``drive_mode``):

* ``degrees`` (``use_degrees=True``, the SO-101 follower's default): ``(raw - mid) * 360 / 4095`` with
  ``mid`` the middle of the calibrated range. That equals the URDF's angle only for a URDF whose zero is the
  middle of the range (the SO-101 "new calibration" URDF);
* ``normalized`` (``use_degrees=False``): ``-100..100`` over the calibrated range (sign flipped by
  ``drive_mode``); converting it to degrees needs the calibration file;
* ``radians``: already the URDF's unit (simulated arms, other recorders).

Grippers are ``0..100`` over their calibrated range in every mode; they are read as an open / close signal,
not converted.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from enum import StrEnum
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

# STS3215 (and every Feetech model LeRobot's arms use): 4096 ticks per turn.
TICKS_PER_TURN = 4096


class JointUnits(StrEnum):
    """How a recording stores arm joints (``--joint_units``)."""

    DEGREES = "degrees"
    RADIANS = "radians"
    NORMALIZED = "normalized"


@dataclass(frozen=True)
class MotorRange:
    """One motor's calibrated range (the fields of LeRobot's ``MotorCalibration`` that units need).

    Attributes:
        range_min: the lowest raw position, in ticks.
        range_max: the highest raw position, in ticks.
        drive_mode: 1 when the motor's direction is inverted.
    """

    range_min: int
    range_max: int
    drive_mode: int = 0


def read_calibration(path: str | Path) -> dict[str, MotorRange]:
    """Reads a LeRobot calibration file (``~/.cache/huggingface/lerobot/calibration/robots/...json``).

    Raises:
        FileNotFoundError: if the file does not exist.
        ValueError: if a motor's entry lacks ``range_min`` / ``range_max`` or has an empty range.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Calibration file {path} does not exist (--calibration).")
    data = json.loads(path.read_text())
    ranges: dict[str, MotorRange] = {}
    for motor, entry in data.items():
        try:
            ranges[motor] = MotorRange(
                int(entry["range_min"]), int(entry["range_max"]), int(entry.get("drive_mode", 0))
            )
        except (KeyError, TypeError) as exc:
            raise ValueError(
                f"Calibration file {path}: motor {motor!r} has no range_min / range_max ({exc}); is this a "
                "LeRobot calibration file?"
            ) from exc
        if ranges[motor].range_max == ranges[motor].range_min:
            raise ValueError(f"Calibration file {path}: motor {motor!r} has an empty range.")
    return ranges


def normalized_to_degrees(values: ArrayLike, motor: MotorRange) -> NDArray[np.float64]:
    """LeRobot's ``-100..100`` of one motor to its ``degrees`` (from the middle of the calibrated range)."""
    norm = np.asarray(values, dtype=np.float64)
    if motor.drive_mode:
        norm = -norm
    raw = motor.range_min + (norm + 100.0) / 200.0 * (motor.range_max - motor.range_min)
    mid = (motor.range_min + motor.range_max) / 2.0
    return (raw - mid) * 360.0 / (TICKS_PER_TURN - 1)


def to_radians(
    values: ArrayLike,
    names: list[str],
    units: JointUnits | str,
    calibration: dict[str, MotorRange] | None = None,
) -> NDArray[np.float64]:
    """Arm joints ``(..., len(names))`` in ``units`` to radians.

    Args:
        values: the joints, last axis in the order of ``names``.
        names: the motors' names (as in the calibration file: ``shoulder_pan``, not ``shoulder_pan.pos``).
        units: the recording's units.
        calibration: every motor's range; needed for ``normalized``.

    Raises:
        ValueError: for ``normalized`` units without a calibration entry for some motor, naming it and the
            ``--calibration`` flag.
    """
    units = JointUnits(units)
    values = np.asarray(values, dtype=np.float64)
    if units is JointUnits.RADIANS:
        return values.copy()
    if units is JointUnits.DEGREES:
        return np.deg2rad(values)
    if calibration is None:
        raise ValueError(
            "--joint_units=normalized (LeRobot's -100..100) needs the arm's calibration file: pass "
            "--calibration=<path to the robot's calibration JSON>, or record with use_degrees=True."
        )
    missing = [name for name in names if name not in calibration]
    if missing:
        raise ValueError(
            f"The calibration file has no entry for motor(s) {missing} (it has "
            f"{sorted(calibration)}); pass the "
            "calibration of the arm that recorded the dataset (--calibration)."
        )
    degrees = np.stack(
        [normalized_to_degrees(values[..., i], calibration[name]) for i, name in enumerate(names)], axis=-1
    )
    return np.deg2rad(degrees)
