"""What the slow system and its experts see of one row of a pre-processed batch (:class:`SlowObservation`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from torch import Tensor

from lerobot_scvla import keys
from lerobot_scvla.experts.configuration_experts import METRES_PER_DEPTH_UNIT
from lerobot_scvla.policy.rollout_logging import batch_int, batch_normalizer, batch_row
from lerobot_scvla.policy.slow_system import SlowObservation
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.schema import FailureCause

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig


def observation_from_batch(
    config: SCVLAConfig, batch: dict[str, Any], i: int, attempt: int = 0
) -> SlowObservation:
    """Row ``i`` of ``batch`` as the slow system sees it: images, depth (metres), camera, executed pose.

    Raises:
        ValueError: for a batch the SC-VLA pre-processor did not process (no pose normalization).
    """
    task = batch.get("task")
    task = task[i] if isinstance(task, (list, tuple)) else str(task)
    normalizer = batch_normalizer(batch, i)
    if normalizer is None:
        raise ValueError("The batch lacks the pose normalization: run it through SC-VLA's pre-processor.")
    images = {}
    for role, key in (
        (prompts.FRONT_IMAGE, config.front_key),
        (prompts.END_STATE_IMAGE, config.end_state_key),
    ):
        if isinstance(batch.get(key), Tensor):
            images[role] = batch[key][i]
    depth = batch_row(batch.get(config.experts.depth_key), i)
    if depth is not None:
        depth = depth.reshape(depth.shape[-2:]) * METRES_PER_DEPTH_UNIT[config.experts.depth_unit]
    intrinsics = batch_row(batch.get(config.experts.intrinsics_key), i)
    extrinsics = batch_row(batch.get(keys.EXTRINSICS), i)
    oracle_success = batch.get(keys.OBS_ORACLE_SUCCESS)
    oracle_cause = batch.get(keys.OBS_ORACLE_CAUSE)
    gripper = batch_row(batch.get(keys.ATTEMPT_GRIPPER), i)
    return SlowObservation(
        task=task,
        images=images,
        executed_pose=batch_row(batch.get(keys.ATTEMPT_POSE), i),
        normalizer=normalizer,
        depth=depth,
        intrinsics=None if intrinsics is None else intrinsics.reshape(3, 3),
        extrinsics=None if extrinsics is None else extrinsics.reshape(3, 4),
        attempt=attempt,
        scene_index=batch_int(batch.get(keys.OBS_SCENE_INDEX), i, -1),
        oracle_success=None if oracle_success is None else bool(batch_int(oracle_success, i, 0)),
        oracle_cause=None if oracle_cause is None else FailureCause(batch_int(oracle_cause, i, 0)),
        executed_gripper_open=None if gripper is None else bool(gripper.reshape(-1)[0] > 0.5),
    )


__all__ = ["observation_from_batch"]
