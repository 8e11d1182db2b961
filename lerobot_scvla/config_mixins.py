"""What every SC-VLA policy config (``scvla`` and the baselines) shares, for LeRobot's ``PreTrainedConfig``.

Mix these in *before* ``PreTrainedConfig`` (``class C(OneFrameOnePose, PreTrainedConfig)``) so that their
properties and presets fill LeRobot's abstract ones.
"""

from __future__ import annotations

from lerobot.configs import NormalizationMode
from lerobot.optim import AdamConfig


def no_normalization() -> dict[str, NormalizationMode]:
    """The ``normalization_mapping`` of a policy that reads images and writes poses as they are."""
    return {
        "VISUAL": NormalizationMode.IDENTITY,
        "STATE": NormalizationMode.IDENTITY,
        "ACTION": NormalizationMode.IDENTITY,
    }


class OneFrameOnePose:
    """One frame in, one 9-float pose out: no temporal context, no action chunk, no rewards."""

    @property
    def observation_delta_indices(self) -> None:
        """One frame per sample: no temporal context."""
        return None

    @property
    def action_delta_indices(self) -> None:
        """One pose per sample: no action chunk."""
        return None

    @property
    def reward_delta_indices(self) -> None:
        """No rewards."""
        return None


class NothingToTrain:
    """A policy with no trainable parameter (presets only for LeRobot's interface)."""

    def get_optimizer_preset(self) -> AdamConfig:
        """Nothing to train; present for LeRobot's interface."""
        return AdamConfig(lr=0.0)

    def get_scheduler_preset(self) -> None:
        """No schedule."""
        return None
