"""``--policy.type=scvla_demonstrator``: the keyframe tasks' scripted demonstrator (a privileged oracle)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import NormalizationMode, PreTrainedConfig

from lerobot_scvla.config_mixins import NothingToTrain, OneFrameOnePose, no_normalization
from lerobot_scvla.sim.keyframe_tasks.codec import check_frame


@PreTrainedConfig.register_subclass("scvla_demonstrator")
@dataclass
class KeyframeDemonstratorConfig(NothingToTrain, OneFrameOnePose, PreTrainedConfig):
    """Plays the scripted keyframes on the ``sapien_keyframes`` env: keyframe ``k`` at step ``k``.

    An oracle, not a baseline that sees what a policy sees: from the env's ``observation.keyframe.task`` and
    ``observation.keyframe.seed`` it rebuilds the task in a private physics-only scene and reads its
    ground-truth geometry (:func:`~lerobot_scvla.sim.keyframe_tasks.keyframe_world.demonstrator_keyframes`).
    It ignores the image and the state. After the demonstrator's last keyframe it sends the stop action.

    Attributes:
        pose_frame: the frame of the env's action (``--env.pose_frame``; ``camera`` uses the observation's
            ``observation.camera.extrinsics``).
    """

    pose_frame: str = "camera"
    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(default_factory=no_normalization)

    def __post_init__(self) -> None:
        super().__post_init__()
        check_frame(self.pose_frame)

    def validate_features(self) -> None:
        """Needs the env's task, seed and keyframe index (checked at the first action)."""
