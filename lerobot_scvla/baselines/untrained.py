"""What the untrained baselines (``scvla_replay``, ``scvla_experts``) share: nothing to learn."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.configs import PreTrainedConfig
from torch import Tensor, nn


class UntrainedPose:
    """A pose policy that ``lerobot-eval`` runs and ``lerobot-train`` cannot train.

    Mix it in before ``PreTrainedPolicy`` (``class P(UntrainedPose, PreTrainedPolicy)``, which checks
    ``config_class`` and ``name`` on every subclass). Subclasses set :attr:`not_trainable` (the error
    ``forward`` raises) and implement ``reset`` and ``predict_action_chunk`` (``(B, 1, 9)`` poses);
    ``select_action`` takes the chunk's only pose.
    """

    not_trainable = "this policy is not trained."

    def __init__(self, config: PreTrainedConfig, dataset_stats: Any = None, **kwargs: Any) -> None:
        super().__init__(config)  # type: ignore[call-arg]  (PreTrainedPolicy's)
        self.config = config
        self._dummy = nn.Parameter(torch.zeros(1), requires_grad=False)  # so .to(device) has a parameter

    def get_optim_params(self) -> list[nn.Parameter]:
        """Nothing to train."""
        return []

    def forward(self, batch: dict[str, Tensor]) -> tuple[Tensor, dict]:
        """Not trainable."""
        raise NotImplementedError(self.not_trainable)

    @torch.no_grad()
    def select_action(self, batch: dict[str, Tensor], **kwargs: Any) -> Tensor:
        """``(B, 9)`` poses."""
        return self.predict_action_chunk(batch)[:, 0]  # type: ignore[attr-defined]
