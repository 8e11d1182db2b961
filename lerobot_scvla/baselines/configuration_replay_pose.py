"""``--policy.type=scvla_replay``: replays poses from a file, per (scene index, attempt)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig

from lerobot_scvla.config_mixins import NothingToTrain, OneFrameOnePose, no_normalization


@PreTrainedConfig.register_subclass("scvla_replay")
@dataclass
class ReplayPoseConfig(NothingToTrain, OneFrameOnePose, PreTrainedConfig):
    """Sends, for scene ``i`` and attempt ``k``, the ``k``-th pose listed for ``i`` in ``poses_file``.

    The file is JSON: ``{"<scene index>": [[9 floats], ...], ...}`` with camera-frame poses (unnormalized).
    An all-zero up direction is the stop action. When a scene's list is exhausted, the stop action is sent.
    Scene indices are per category: evaluate one category per file (``--env.task=<category>``).

    Attributes:
        poses_file: the JSON file of poses.
    """

    poses_file: str = ""
    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=no_normalization)

    def validate_features(self) -> None:
        """Needs the env's scene and attempt indices."""
