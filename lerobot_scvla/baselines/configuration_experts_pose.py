"""``--policy.type=scvla_experts``: the experts' own zero-shot pose (the paper's "Experts" row)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig

from lerobot_scvla.config_mixins import NothingToTrain, OneFrameOnePose, no_normalization
from lerobot_scvla.experts.reasoning import ReasoningExpertConfig
from lerobot_scvla.experts.rotation import RotationExpertConfig


@PreTrainedConfig.register_subclass("scvla_experts")
@dataclass
class ExpertsPoseConfig(NothingToTrain, OneFrameOnePose, PreTrainedConfig):
    """The learned experts without the VLA: position -> reasoning -> rotation on the front view.

    On the first attempt the position expert proposes ``top_k`` points and the reasoning expert selects one
    per attempt the env allows (``attempt.max``, at most ``top_k``); attempt ``k`` sends the ``k``-th
    candidate (the env restores the scene after a failure, so the view is the same); when the candidates
    run out it sends the stop action. With
    ``--env.max_attempts=1`` it is the paper's zero-shot "Experts" row. Nothing is trained here: the
    position expert is trained with ``scvla-train-position-expert``.

    Attributes:
        expert_path: the position expert's checkpoint folder (``config.json`` + ``model.safetensors``).
        top_k: contact points the position expert shows the reasoning expert.
        rotation: the rotation expert (``--policy.rotation.box_px``, ...).
        reasoning: the reasoning expert (``--policy.reasoning.endpoint.base_url``, ``.model``,
            ``.api_key_env``; no base URL = the offline rule).
        rollout_log: a JSON-lines file the policy appends one record per attempt to, with the expert calls
            and who answered (off if empty).
    """

    expert_path: str = ""
    top_k: int = 8
    rotation: RotationExpertConfig = field(default_factory=RotationExpertConfig)
    reasoning: ReasoningExpertConfig = field(default_factory=ReasoningExpertConfig)
    rollout_log: str = ""
    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=no_normalization)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.top_k < 1:
            raise ValueError(f"top_k must be >= 1, got {self.top_k}.")

    def validate_features(self) -> None:
        """Needs the env's front image, depth and camera (checked at the first action)."""
