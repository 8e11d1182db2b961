"""The experts' zero-shot pose policy: the learned experts on the env's front view, no VLA."""

from __future__ import annotations

import os
import time
from typing import Any

import numpy as np
import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_scvla import keys
from lerobot_scvla.baselines.configuration_experts_pose import ExpertsPoseConfig
from lerobot_scvla.baselines.untrained import UntrainedPose
from lerobot_scvla.experts.base import ExpertFeedback
from lerobot_scvla.experts.learned import LearnedExpert, LearnedExpertConfig
from lerobot_scvla.experts.views import RGBDView
from lerobot_scvla.pose import POSE_DIM, STOP_POSE
from lerobot_scvla.rollout_log import PolicyAttemptRecord, append_record


def _row(batch: dict[str, Any], key: str, i: int) -> Tensor:
    if key not in batch or not isinstance(batch[key], Tensor):
        raise KeyError(
            f"scvla_experts needs {key!r} in the observation (the sapien_articulated env provides it); the "
            f"batch has {sorted(k for k in batch if isinstance(batch[k], Tensor))}."
        )
    return batch[key][i]


def _int(batch: dict[str, Any], key: str, i: int, default: int) -> int:
    value = batch.get(key)
    if not isinstance(value, Tensor):
        return default
    return int(value.reshape(value.shape[0], -1)[i, 0])


class ExpertsPosePolicy(UntrainedPose, PreTrainedPolicy):
    """Sends the learned experts' candidates, one per attempt (see :class:`ExpertsPoseConfig`)."""

    config_class = ExpertsPoseConfig
    name = "scvla_experts"
    not_trainable = "scvla_experts is zero-shot; train its position expert with scvla-train-position-expert."

    def __init__(self, config: ExpertsPoseConfig, dataset_stats: Any = None, **kwargs: Any) -> None:
        super().__init__(config)
        experts_cfg = LearnedExpertConfig(config.top_k, config.rotation, config.reasoning)
        self.experts = LearnedExpert.from_path(config.expert_path, config.device or "cpu", experts_cfg)
        self._episodes: dict[int, tuple[int, ExpertFeedback]] = {}

    def reset(self) -> None:
        """Forgets the candidates of the previous episodes."""
        self._episodes = {}

    def _view(self, batch: dict[str, Any], i: int) -> RGBDView:
        task = batch.get("task", "")
        task = task[i] if isinstance(task, (list, tuple)) else str(task)
        extrinsics = batch.get(keys.EXTRINSICS)
        return RGBDView.create(
            _row(batch, keys.FRONT, i),
            _row(batch, keys.DEPTH, i),
            _row(batch, keys.INTRINSICS, i),
            None if not isinstance(extrinsics, Tensor) else extrinsics[i],
            task,
        )

    def _decide(self, batch: dict[str, Any], i: int) -> np.ndarray:
        start = time.perf_counter()
        attempt = _int(batch, keys.OBS_ATTEMPT_INDEX, i, 0)
        scene = _int(batch, keys.OBS_SCENE_INDEX, i, -1)
        cached = self._episodes.get(i)
        calls, asked = [], {}
        if attempt <= 0 or cached is None or cached[0] != scene:
            # One candidate per attempt the env allows (attempt.max), out of the top_k shown to reasoning.
            budget = _int(batch, keys.OBS_ATTEMPT_MAX, i, self.config.top_k)
            feedback = self.experts.zero_shot(self._view(batch, i), max(1, min(budget, self.config.top_k)))
            self._episodes[i] = (scene, feedback)
            calls = list(feedback.calls)
            sel = self.experts.last_selection
            if sel is not None:
                asked = {"prompts": {"reasoning": sel.question}, "answers": {"reasoning": sel.answer}}
        feedback = self._episodes[i][1]
        pose = feedback.poses[attempt] if 0 <= attempt < len(feedback) else STOP_POSE.astype(np.float64)
        if self.config.rollout_log:
            record = PolicyAttemptRecord(
                scene_index=scene,
                attempt=attempt,
                system="other" if np.any(pose[3:6]) else "stop",
                prompts=asked.get("prompts", {}),
                answers=asked.get("answers", {}),
                expert_calls=calls,
                seconds=time.perf_counter() - start,
                pose=[float(v) for v in pose],
            )
            append_record(os.path.expanduser(self.config.rollout_log), record)
        return pose

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """``(B, 1, 9)`` poses (camera frame, unnormalized)."""
        front = _row(batch, keys.FRONT, 0)
        n = batch[keys.FRONT].shape[0] if batch[keys.FRONT].ndim == 4 else 1
        rows = [self._decide(batch, i) for i in range(n)]
        out = torch.as_tensor(np.asarray(rows).reshape(n, POSE_DIM), dtype=torch.float32, device=front.device)
        return out.unsqueeze(1)
