"""Feeds an executed trajectory to the library's keyframe rule (:mod:`lerobot_scvla.robot.keyframes`).

The rule reads ``(T, J)`` arm joints in radians (a pause: every column moves less than
``still_tolerance_deg`` over ``still_window`` frames) and a gripper in 0..100 units. The floating gripper has
no arm joints, so the tool pose stands in for them: its position scaled by :data:`POSITION_SCALE` (1.5 degrees
then reads as 2.6 mm) and its rotation as the 6D representation (the first two columns of the rotation
matrix, whose entries move about one unit per radian). The gripper is the finger gap as a percentage of the
full opening. The rule itself is unchanged.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from lerobot_scvla.robot.keyframes import Keyframe, KeyframeRule, find_keyframes
from lerobot_scvla.sim.keyframe_tasks.executor import Trajectory
from lerobot_scvla.sim.keyframe_tasks.gripper import MAX_HALF_GAP

POSITION_SCALE = 10.0
"""Radians the rule sees per metre of tool travel."""


def rule_inputs(trajectory: Trajectory) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``(arm, gripper)`` for :func:`~lerobot_scvla.robot.keyframes.find_keyframes`.

    Returns:
        ``arm``: ``(T, 9)`` scaled tool position and 6D rotation; ``gripper``: ``(T,)`` 0 (shut) .. 100
        (fully open).
    """
    arrays = trajectory.arrays()
    quats = arrays["quaternions"]
    rot = Rotation.from_quat(quats[:, [1, 2, 3, 0]]).as_matrix()  # SciPy wants (x, y, z, w)
    six_d = rot[:, :, :2].transpose(0, 2, 1).reshape(len(quats), 6)
    arm = np.concatenate([POSITION_SCALE * arrays["positions"], six_d], axis=1)
    gripper = 100.0 * arrays["gaps"] / (2.0 * MAX_HALF_GAP)
    return arm, gripper


def recover_keyframes(trajectory: Trajectory, rule: KeyframeRule | None = None) -> list[Keyframe]:
    """The keyframes the library's rule finds in ``trajectory``."""
    arm, gripper = rule_inputs(trajectory)
    return find_keyframes(arm, gripper, rule)


__all__ = ["POSITION_SCALE", "recover_keyframes", "rule_inputs"]
