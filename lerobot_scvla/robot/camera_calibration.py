"""A camera's calibration, and the tool pose in its frame as SC-VLA's 9-float pose.

SC-VLA's pose contract (docs/contracts.md) is in the camera's OpenCV frame (x right, y down, z forward): the
contact point, then the gripper's up axis (its z axis, the approach direction out of the fingers), then its
forward axis (its x axis). LeRobot records no camera calibration, so it comes from the user: a JSON file
(:func:`read_camera_calibration`) or flags. Without one, poses stay in the robot's base frame
(:data:`BASE_FRAME`), which a model can learn too but which does not transfer between camera placements.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

CAMERA_FRAME = "camera"
BASE_FRAME = "base"


@dataclass(frozen=True)
class CameraCalibration:
    """Where a camera is and how it projects.

    Attributes:
        camera_from_base: 4x4 transform mapping a point in the robot's base frame to the camera's OpenCV
            frame.
        intrinsics: 3x3 pinhole matrix, or None when only the extrinsics are known.
        image_size: ``(height, width)`` the intrinsics are for, or None.
        camera_key: the dataset feature the calibration belongs to, or None.
    """

    camera_from_base: NDArray[np.float64]
    intrinsics: NDArray[np.float64] | None = None
    image_size: tuple[int, int] | None = None
    camera_key: str | None = None

    def __post_init__(self) -> None:
        transform = np.asarray(self.camera_from_base, dtype=np.float64)
        if transform.shape != (4, 4):
            raise ValueError(f"camera extrinsics must be a 4x4 matrix, got shape {transform.shape}.")
        rotation = transform[:3, :3]
        if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-4) or np.linalg.det(rotation) < 0:
            raise ValueError("camera extrinsics: the upper-left 3x3 block is not a rotation.")
        object.__setattr__(self, "camera_from_base", transform)
        if self.intrinsics is not None:
            intrinsics = np.asarray(self.intrinsics, dtype=np.float64)
            if intrinsics.shape != (3, 3):
                raise ValueError(f"camera intrinsics must be a 3x3 matrix, got shape {intrinsics.shape}.")
            object.__setattr__(self, "intrinsics", intrinsics)

    def to_json(self) -> dict:
        """The calibration as :func:`read_camera_calibration` reads it."""
        return {
            "camera_key": self.camera_key,
            "extrinsics": self.camera_from_base.tolist(),
            "intrinsics": None if self.intrinsics is None else self.intrinsics.tolist(),
            "image_size": None if self.image_size is None else list(self.image_size),
        }


def read_camera_calibration(path: str | Path) -> CameraCalibration:
    """Reads ``{"extrinsics": 4x4 camera_from_base, "intrinsics": 3x3, "image_size": [H, W], "camera_key"}``.

    Raises:
        FileNotFoundError: if the file does not exist.
        ValueError: if it has no ``extrinsics`` or a matrix has the wrong shape.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"Camera calibration file {path} does not exist (--camera_calibration).")
    data = json.loads(path.read_text())
    if "extrinsics" not in data:
        raise ValueError(
            f"Camera calibration file {path} has no 'extrinsics' (the 4x4 camera_from_base "
            "transform); its keys: "
            f"{sorted(data)}."
        )
    size = data.get("image_size")
    return CameraCalibration(
        camera_from_base=np.asarray(data["extrinsics"], dtype=np.float64),
        intrinsics=None
        if data.get("intrinsics") is None
        else np.asarray(data["intrinsics"], dtype=np.float64),
        image_size=None if size is None else (int(size[0]), int(size[1])),
        camera_key=data.get("camera_key"),
    )


def tool_pose_9(base_from_tool: ArrayLike, camera_from_base: ArrayLike | None = None) -> NDArray[np.float64]:
    """SC-VLA's pose ``[point, up, forward]`` of tool transform(s) ``(..., 4, 4)``.

    Args:
        base_from_tool: the tool's pose(s) in the base frame (forward kinematics).
        camera_from_base: the camera's extrinsics; None keeps the base frame.

    Returns:
        ``(..., 9)``: the tool origin, its z axis and its x axis, in the camera frame (or the base frame).
    """
    tool = np.asarray(base_from_tool, dtype=np.float64)
    if camera_from_base is not None:
        tool = np.asarray(camera_from_base, dtype=np.float64) @ tool
    return np.concatenate([tool[..., :3, 3], tool[..., :3, 2], tool[..., :3, 0]], axis=-1)
