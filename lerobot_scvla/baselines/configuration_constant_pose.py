"""``--policy.type=scvla_constant``: the constant-pose baseline."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamConfig

from lerobot_scvla.config_mixins import OneFrameOnePose
from lerobot_scvla.pose import POSE_DIM


@PreTrainedConfig.register_subclass("scvla_constant")
@dataclass
class ConstantPoseConfig(OneFrameOnePose, PreTrainedConfig):
    """One learned 9-float pose (camera frame) sent for every scene, whatever the observation.

    Trained with LeRobot's train loop (MSE to the normalized ``action``), it converges to the dataset's mean
    contact pose: the floor a learned policy must beat.

    Attributes:
        optimizer_lr: learning rate of the single pose parameter.
    """

    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )
    optimizer_lr: float = 0.05

    def validate_features(self) -> None:
        """The action must be the 9-float pose."""
        action = self.output_features.get("action")
        if action is None or action.type is not FeatureType.ACTION or tuple(action.shape) != (POSE_DIM,):
            raise ValueError(
                "scvla_constant predicts the 9-float contact pose; the dataset's action is not one."
            )

    def get_optimizer_preset(self) -> AdamConfig:
        """Adam on the pose parameter."""
        return AdamConfig(lr=self.optimizer_lr)

    def get_scheduler_preset(self) -> None:
        """No schedule."""
        return None
