"""The constant-pose baseline policy."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor, nn

from lerobot_scvla.baselines.configuration_constant_pose import ConstantPoseConfig
from lerobot_scvla.pose import POSE_DIM


class ConstantPosePolicy(PreTrainedPolicy):
    """Sends one learned (normalized) pose for every scene."""

    config_class = ConstantPoseConfig
    name = "scvla_constant"

    def __init__(self, config: ConstantPoseConfig, dataset_stats: Any = None, **kwargs: Any) -> None:
        super().__init__(config)
        self.config = config
        self.pose = nn.Parameter(torch.zeros(POSE_DIM))

    def get_optim_params(self) -> list[nn.Parameter]:
        """The single pose parameter."""
        return [self.pose]

    def reset(self) -> None:
        """Stateless."""

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict[str, float]]:
        """MSE between the pose and the batch's normalized actions."""
        target = batch["action"].reshape(-1, POSE_DIM)
        loss = torch.mean((self.pose.unsqueeze(0) - target) ** 2)
        return loss, {"mse": float(loss.detach())}

    def _batch_size(self, batch: dict[str, Tensor]) -> int:
        for value in batch.values():
            if isinstance(value, Tensor) and value.ndim > 0:
                return value.shape[0]
        return 1

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """``(B, 1, 9)``: the pose, for every batch element."""
        return self.pose.expand(self._batch_size(batch), 1, POSE_DIM).clone()

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """``(B, 9)``: the pose, for every batch element."""
        return self.predict_action_chunk(batch)[:, 0]
