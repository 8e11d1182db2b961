"""The policy's half of the rollout log: one :class:`~lerobot_scvla.rollout_log.PolicyAttemptRecord` each.

``--policy.rollout_log=<file>`` turns it on; the env writes its half (``--env.rollout_log``) and
:func:`lerobot_scvla.rollout_log.join_records` joins them by scene and attempt.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch

from lerobot_scvla import keys
from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.policy.processor_steps import POSE_OFFSET, POSE_SCALE
from lerobot_scvla.policy.slow_system import PoseNormalizer, SlowTrace
from lerobot_scvla.rollout_log import PolicyAttemptRecord, append_record


def batch_row(value: Any, i: int) -> np.ndarray | None:
    """Row ``i`` of a batch tensor as float64 numpy, or ``None`` when ``value`` is not a tensor."""
    if not isinstance(value, torch.Tensor):
        return None
    return value[i].detach().to("cpu", torch.float64).numpy()


def batch_int(value: Any, i: int, default: int) -> int:
    """The first value of row ``i`` of a batch tensor, rounded to an int; ``default`` when absent."""
    if not isinstance(value, torch.Tensor):
        return default
    return int(round(float(value.reshape(value.shape[0], -1)[i, 0])))


def batch_normalizer(batch: dict[str, Any], i: int) -> PoseNormalizer | None:
    """The pre-processor's pose normalization of row ``i``, or ``None`` for a batch it did not process."""
    scale, offset = batch_row(batch.get(POSE_SCALE), i), batch_row(batch.get(POSE_OFFSET), i)
    if scale is None or offset is None:
        return None
    return PoseNormalizer(scale, offset)


def scene_category(batch: dict[str, Any], i: int) -> str:
    """The scene's category name from the env's ``observation.scene.category`` index, else ``""``.

    On keyframe tasks: the task's name (``observation.keyframe.task``, an index into ``TASK_NAMES``).
    """
    index = batch_int(batch.get(keys.OBS_SCENE_CATEGORY), i, -1)
    names = list(ALL_CATEGORIES)
    if 0 <= index < len(names):
        return names[index]
    task = batch_int(batch.get(keys.OBS_KEYFRAME_TASK), i, -1)
    if task >= 0:
        from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES

        return TASK_NAMES[task] if task < len(TASK_NAMES) else ""
    return ""


class PolicyRolloutLog:
    """Appends the policy's record of every attempt to a JSON-lines file.

    Args:
        path: the file (``~`` expanded); created on the first record.
    """

    def __init__(self, path: str):
        self.path = os.path.expanduser(path)

    def record(
        self,
        batch: dict[str, Any],
        i: int,
        attempt: int,
        system: str,
        trace: SlowTrace,
        pose: np.ndarray,
        seconds: float,
    ) -> None:
        """Writes attempt ``attempt`` of env ``i``: the sent pose in scene units and what was asked.

        A 7-DoF action's pose is logged (its gripper column is in the answers); on keyframe tasks, which have
        no scene index, the record's scene is the task seed (``observation.keyframe.seed``).
        """
        normalizer = batch_normalizer(batch, i)
        pose = np.asarray(pose, np.float64)[:9]
        if np.isnan(pose).any():
            raw = np.zeros(9)
        elif normalizer is not None:
            raw = normalizer.unnormalize(pose)
        else:
            raw = pose
        scene = batch_int(
            batch.get(keys.OBS_SCENE_INDEX), i, batch_int(batch.get(keys.OBS_KEYFRAME_SEED), i, -1)
        )
        record = PolicyAttemptRecord(
            scene_index=scene,
            attempt=attempt,
            system=system,  # type: ignore[arg-type]
            prompts=dict(trace.prompts),
            answers=dict(trace.answers),
            expert_calls=list(trace.expert_calls),
            scores=dict(trace.scores),
            decision=trace.decision,
            seconds=seconds,
            pose=[float(v) for v in raw],
            category=scene_category(batch, i),
        )
        append_record(self.path, record)


__all__ = ["PolicyRolloutLog", "batch_int", "batch_normalizer", "batch_row", "scene_category"]
