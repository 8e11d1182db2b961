"""The keyframe demonstrator policy: the scripted keyframes of the env's task, rebuilt from task and seed."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from numpy.typing import NDArray
from torch import Tensor

from lerobot_scvla import keys
from lerobot_scvla.baselines.configuration_demonstrator import KeyframeDemonstratorConfig
from lerobot_scvla.baselines.untrained import UntrainedPose
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.sim.keyframe_tasks.codec import KEYFRAME_ACTION_DIM, encode_keyframe
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES

STOP_ACTION = np.concatenate([np.zeros(POSE_DIM), [1.0]]).astype(np.float32)
"""The stop action of the 7-DoF layout: the pose's up direction zero, the gripper column open."""


class KeyframeDemonstratorPolicy(UntrainedPose, PreTrainedPolicy):
    """Sends keyframe ``k`` of the scripted demonstration at the episode's step ``k`` (an oracle)."""

    config_class = KeyframeDemonstratorConfig
    name = "scvla_demonstrator"
    not_trainable = "scvla_demonstrator plays scripted keyframes; it is not trained."

    def __init__(self, config: KeyframeDemonstratorConfig, dataset_stats: Any = None, **kwargs: Any) -> None:
        super().__init__(config)
        self._plans: dict[tuple[int, int, bytes], NDArray[np.float32]] = {}

    def reset(self) -> None:
        """Forgets the demonstrations of the previous batch of episodes."""
        self._plans.clear()

    def plan(self, task: int, seed: int, extrinsics: NDArray[np.float32] | None) -> NDArray[np.float32]:
        """``(K, 10)``: the demonstration of task index ``task`` from ``seed`` as env actions."""
        from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes

        ext = None if extrinsics is None else np.asarray(extrinsics, np.float32).reshape(3, 4)
        key = (task, seed, b"" if ext is None else ext.tobytes())
        if key not in self._plans:
            frames = demonstrator_keyframes(TASK_NAMES[task], seed)
            frame = self.config.pose_frame
            self._plans[key] = np.stack([encode_keyframe(f, frame, ext) for f in frames])
        return self._plans[key]

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """``(B, 1, 10)``: each env's next scripted keyframe, or the stop action after the last one."""
        needed = [keys.OBS_KEYFRAME_TASK, keys.OBS_KEYFRAME_SEED, keys.OBS_KEYFRAME_INDEX]
        if self.config.pose_frame == "camera":
            needed.append(keys.EXTRINSICS)
        for key in needed:
            if key not in batch:
                raise KeyError(
                    f"scvla_demonstrator needs {key!r} in the observation (the sapien_keyframes env)."
                )
        tasks = batch[keys.OBS_KEYFRAME_TASK].reshape(-1).round().long().tolist()
        seeds = batch[keys.OBS_KEYFRAME_SEED].reshape(-1).round().long().tolist()
        steps = batch[keys.OBS_KEYFRAME_INDEX].reshape(-1).round().long().tolist()
        exts = batch[keys.EXTRINSICS].reshape(len(tasks), 12).cpu().numpy() if len(needed) == 4 else None
        rows = []
        for i, (task, seed, step) in enumerate(zip(tasks, seeds, steps, strict=True)):
            plan = self.plan(task, seed, None if exts is None else exts[i])
            rows.append(plan[step] if step < len(plan) else STOP_ACTION)
        out = torch.from_numpy(np.stack(rows).reshape(len(rows), 1, KEYFRAME_ACTION_DIM))
        return out.to(self._dummy.device)
