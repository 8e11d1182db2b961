"""The replay policy: poses from a file, looked up by the env's scene and attempt indices."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_scvla import keys
from lerobot_scvla.baselines.configuration_replay_pose import ReplayPoseConfig
from lerobot_scvla.baselines.untrained import UntrainedPose
from lerobot_scvla.pose import POSE_DIM, STOP_POSE


def load_poses_file(path: str | Path) -> dict[int, list[list[float]]]:
    """Reads ``{"<scene index>": [[9 floats], ...]}``.

    Raises:
        FileNotFoundError / ValueError: naming the file and what is wrong with it.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"scvla_replay: poses file {str(path)!r} does not exist (--policy.poses_file)."
        )
    data = json.loads(path.read_text())
    out: dict[int, list[list[float]]] = {}
    for scene, poses in data.items():
        rows = [list(map(float, p)) for p in poses]
        if any(len(r) != POSE_DIM for r in rows):
            raise ValueError(f"scvla_replay: scene {scene} in {path} has a pose that is not 9 floats.")
        out[int(scene)] = rows
    return out


class ReplayPosePolicy(UntrainedPose, PreTrainedPolicy):
    """Replays externally computed poses through ``lerobot-eval``."""

    config_class = ReplayPoseConfig
    name = "scvla_replay"
    not_trainable = "scvla_replay replays poses; it is not trained."

    def __init__(self, config: ReplayPoseConfig, dataset_stats: Any = None, **kwargs: Any) -> None:
        super().__init__(config)
        self.poses = load_poses_file(config.poses_file) if config.poses_file else {}

    def reset(self) -> None:
        """Stateless: the env's observation carries the scene and attempt."""

    def _lookup(self, scene: int, attempt: int) -> list[float]:
        if scene not in self.poses:
            raise KeyError(f"scvla_replay: scene {scene} is not in {self.config.poses_file!r}.")
        rows = self.poses[scene]
        return rows[attempt] if attempt < len(rows) else STOP_POSE.tolist()

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """``(B, 1, 9)`` poses for the batch's scenes and attempts."""
        for key in (keys.OBS_SCENE_INDEX, keys.OBS_ATTEMPT_INDEX):
            if key not in batch:
                raise KeyError(f"scvla_replay needs {key!r} in the observation (the sapien_articulated env).")
        scenes = batch[keys.OBS_SCENE_INDEX].reshape(-1).long().tolist()
        attempts = batch[keys.OBS_ATTEMPT_INDEX].reshape(-1).long().tolist()
        rows = [self._lookup(s, a) for s, a in zip(scenes, attempts, strict=True)]
        return torch.tensor(rows, dtype=torch.float32, device=self._dummy.device).unsqueeze(1)
