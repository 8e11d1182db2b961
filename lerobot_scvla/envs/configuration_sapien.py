"""``--env.type=sapien_articulated``: the paper's open-loop articulated-object benchmark on SAPIEN 3."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.processor import PolicyProcessorPipeline

from lerobot_scvla import keys
from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.scenes import SceneFlags

ENV_TYPE = "sapien_articulated"


@EnvConfig.register_subclass(ENV_TYPE)
@dataclass
class SapienArticulatedEnvConfig(SceneFlags, EnvConfig):
    """Pull articulated parts open with a floating suction gripper (Where2Act / ManipLLM protocol).

    One episode is one scene; one step is one attempt (a 9-float contact pose in the camera's OpenCV frame).
    Success terminates; the env truncates after ``max_attempts``; after a failure the scene is restored.

    Attributes:
        task: ``seen`` | ``unseen`` | ``all`` | a category such as ``StorageFurniture`` (shared scene flag).
        split: ``train`` | ``test`` | ``test_b`` (shared scene flag).
        assets: ``procedural`` or a folder of PartNet-Mobility objects (shared scene flag).
        seed: salts the scenes (shared scene flag); ``lerobot-eval --seed`` picks the scene indices.
        max_attempts: attempts per episode (the first is the fast system's, the rest corrections).
        image_size: square size of the rendered images.
        oracle_labels: expose success and cause labels in the observation (``oracle.*``), only for
            labelled oracle ablations. Off by default: labels go to ``info``.
        rollout_log: path of a JSON-lines file the env appends one record per attempt to (off if empty).
        state_placeholder: add a constant ``observation.state = [0.0]`` for policies that read a state they
            do not use (LeRobot 0.6.1's ACT; pair with the builders' ``--state_placeholder``).
    """

    task: str = "seen"
    fps: int = 1
    max_attempts: int = 4
    image_size: int = DEFAULT_IMAGE_SIZE
    oracle_labels: bool = False
    rollout_log: str = ""
    state_placeholder: bool = False
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        SceneFlags.__post_init__(self)
        if self.max_attempts < 1:
            raise ValueError(f"max_attempts must be >= 1, got {self.max_attempts}.")
        if self.image_size < 32:
            raise ValueError(f"image_size must be >= 32, got {self.image_size}.")
        size = (self.image_size, self.image_size)
        self.features = {
            keys.ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(POSE_DIM,)),
            keys.PIXELS_FRONT: PolicyFeature(type=FeatureType.VISUAL, shape=(*size, 3)),
            keys.PIXELS_END_STATE: PolicyFeature(type=FeatureType.VISUAL, shape=(*size, 3)),
            keys.RAW_DEPTH: PolicyFeature(type=FeatureType.VISUAL, shape=(*size, 1)),
            keys.RAW_INTRINSICS: PolicyFeature(type=FeatureType.STATE, shape=(9,)),
            keys.RAW_EXTRINSICS: PolicyFeature(type=FeatureType.STATE, shape=(12,)),
            keys.RAW_ATTEMPT_POSE: PolicyFeature(type=FeatureType.STATE, shape=(POSE_DIM,)),
            keys.RAW_ATTEMPT_INDEX: PolicyFeature(type=FeatureType.STATE, shape=(1,)),
            keys.RAW_ATTEMPT_MAX: PolicyFeature(type=FeatureType.STATE, shape=(1,)),
            keys.RAW_SCENE_INDEX: PolicyFeature(type=FeatureType.STATE, shape=(1,)),
            keys.RAW_SCENE_CATEGORY: PolicyFeature(type=FeatureType.STATE, shape=(1,)),
        }
        if self.state_placeholder:
            self.features[keys.RAW_STATE_PLACEHOLDER] = PolicyFeature(type=FeatureType.STATE, shape=(1,))
        self.features_map = {
            keys.ACTION: keys.ACTION,
            keys.PIXELS_FRONT: keys.FRONT,
            keys.PIXELS_END_STATE: keys.END_STATE,
            keys.RAW_DEPTH: keys.DEPTH,
            keys.RAW_INTRINSICS: keys.INTRINSICS,
            keys.RAW_EXTRINSICS: keys.EXTRINSICS,
            keys.RAW_ATTEMPT_POSE: keys.ATTEMPT_POSE,
            keys.RAW_ATTEMPT_INDEX: keys.OBS_ATTEMPT_INDEX,
            keys.RAW_ATTEMPT_MAX: keys.OBS_ATTEMPT_MAX,
            keys.RAW_SCENE_INDEX: keys.OBS_SCENE_INDEX,
            keys.RAW_SCENE_CATEGORY: keys.OBS_SCENE_CATEGORY,
            keys.RAW_STATE_PLACEHOLDER: keys.OBS_STATE_PLACEHOLDER,
        }

    @property
    def gym_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of every sub-env."""
        return {
            "split": self.split,
            "assets": self.assets,
            "split_file": self.split_file,
            "seed": self.seed,
            "max_attempts": self.max_attempts,
            "image_size": self.image_size,
            "oracle_labels": self.oracle_labels,
            "rollout_log": self.rollout_log or None,
            "state_placeholder": self.state_placeholder,
        }

    def create_envs(self, n_envs: int, use_async_envs: bool = False) -> dict[str, dict[int, Any]]:
        """``{category: {0: VectorEnv}}`` with honest scoring; see :mod:`lerobot_scvla.envs.factory`."""
        from lerobot_scvla.envs.factory import create_sapien_envs

        return create_sapien_envs(self, n_envs, use_async_envs)

    def get_env_processors(self) -> tuple[PolicyProcessorPipeline, PolicyProcessorPipeline]:
        """Maps lerobot-eval's depth key onto the dataset's (:class:`SapienObservationStep`)."""
        from lerobot_scvla.envs.processor import SapienObservationStep

        return PolicyProcessorPipeline(steps=[SapienObservationStep()]), PolicyProcessorPipeline(steps=[])
