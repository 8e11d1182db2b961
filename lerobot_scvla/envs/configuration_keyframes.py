"""``--env.type=sapien_keyframes``: the closed-loop keyframe tasks (SAPIEN analogs of RLBench's) on SAPIEN 3.

Its keys live in :mod:`lerobot_scvla.keys` with every other key: raw gym keys (``RAW_KEYFRAME_*``) and what
``lerobot-eval`` turns them into (``OBS_KEYFRAME_*``, ``keys.OBS_STATE``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from lerobot.configs import FeatureType, PolicyFeature
from lerobot.envs.configs import EnvConfig
from lerobot.processor import PolicyProcessorPipeline

from lerobot_scvla import keys
from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.sim.keyframe_tasks.codec import KEYFRAME_ACTION_DIM, check_frame
from lerobot_scvla.sim.keyframe_tasks.demonstrator import CONTACT_SPEED
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES

ENV_TYPE = "sapien_keyframes"
ALL_TASKS = "all"

DEMONSTRATOR_KEYFRAMES = {
    "close_box": 7,
    "take_usb_out": 5,
    "close_fridge": 7,
    "toilet_seat_down": 6,
    "unplug_charger": 5,
}
"""How many keyframes each task's scripted demonstrator takes (checked against it in the tests)."""

KEYFRAME_MARGIN = 3
"""Keyframes an episode gets beyond the demonstrator's count (the default budget)."""

SPLIT_SEED_BASE = {"train": 0, "test": 1_000_000}
"""Task seed = this + the episode's seed (``lerobot-eval --seed`` + episode index): disjoint splits."""

MAX_TASK_SEED = 2**24
"""Task seeds stay below this, so the observation's float32 ``keyframe.seed`` is exact."""


def task_budget(task: str, max_keyframes: int = 0) -> int:
    """An episode's keyframe budget: ``max_keyframes``, or (0) the demonstrator's count + the margin."""
    return max_keyframes if max_keyframes > 0 else DEMONSTRATOR_KEYFRAMES[task] + KEYFRAME_MARGIN


@EnvConfig.register_subclass(ENV_TYPE)
@dataclass
class SapienKeyframesEnvConfig(EnvConfig):
    """Closed-loop keyframe tasks with a floating two-finger gripper; one step = one keyframe.

    An episode is one seeded task scene. The action is the 7-DoF keyframe (10 floats: the 9-float tool pose
    and ``gripper_open``); the env moves the tool to it along a straight line, then sets the gripper. The
    episode terminates on success (or on the stop action) and is truncated after its keyframe budget.

    Attributes:
        task: one of ``close_box``, ``take_usb_out``, ``close_fridge``, ``toilet_seat_down``,
            ``unplug_charger``, or ``all`` (one task group each).
        split: ``train`` | ``test``: which seeds the episodes draw (:data:`SPLIT_SEED_BASE`).
        image_size: square size of the front camera's image.
        max_keyframes: keyframes per episode; 0 (default) gives each task its demonstrator's count +
            :data:`KEYFRAME_MARGIN`.
        pose_frame: ``camera`` (the camera's OpenCV frame, as ``sapien_articulated``) or ``world``: the
            frame of the action's pose and of the state.
        speed: the tool's speed along each keyframe's straight line (m/s).
        depth: also give the front camera's depth (``observation.images.depth``, metres, the gripper masked
            out) for depth experts such as the grasp expert (``--policy.experts.name=grasp``). It is observed,
            not declared in :attr:`features`: LeRobot checks that a policy's cameras and the env's declared
            ones match, and the keyframe checkpoints are trained without depth.
    """

    task: str = ALL_TASKS
    fps: int = 1
    split: str = "test"
    image_size: int = DEFAULT_IMAGE_SIZE
    max_keyframes: int = 0
    pose_frame: str = "camera"
    speed: float = CONTACT_SPEED
    depth: bool = True
    features: dict[str, PolicyFeature] = field(default_factory=dict)
    features_map: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.task != ALL_TASKS and self.task not in TASK_NAMES:
            raise ValueError(f"--env.task must be one of {', '.join(TASK_NAMES)} or all; got {self.task!r}.")
        if self.split not in SPLIT_SEED_BASE:
            raise ValueError(f"--env.split must be one of {', '.join(SPLIT_SEED_BASE)}; got {self.split!r}.")
        if self.max_keyframes < 0:
            raise ValueError(f"max_keyframes must be >= 0 (0: per task), got {self.max_keyframes}.")
        if self.image_size < 32:
            raise ValueError(f"image_size must be >= 32, got {self.image_size}.")
        if self.speed <= 0:
            raise ValueError(f"speed must be > 0, got {self.speed}.")
        if self.max_parallel_tasks != 1:
            raise ValueError(
                "sapien_keyframes evaluates its tasks one after the other (max_parallel_tasks=1)."
            )
        check_frame(self.pose_frame)
        size = (self.image_size, self.image_size)
        one = (1,)
        self.features = {
            keys.ACTION: PolicyFeature(type=FeatureType.ACTION, shape=(KEYFRAME_ACTION_DIM,)),
            keys.PIXELS_FRONT: PolicyFeature(type=FeatureType.VISUAL, shape=(*size, 3)),
            keys.RAW_STATE_PLACEHOLDER: PolicyFeature(type=FeatureType.STATE, shape=(KEYFRAME_ACTION_DIM,)),
            keys.RAW_INTRINSICS: PolicyFeature(type=FeatureType.STATE, shape=(9,)),
            keys.RAW_EXTRINSICS: PolicyFeature(type=FeatureType.STATE, shape=(12,)),
            keys.RAW_KEYFRAME_TASK: PolicyFeature(type=FeatureType.STATE, shape=one),
            keys.RAW_KEYFRAME_SEED: PolicyFeature(type=FeatureType.STATE, shape=one),
            keys.RAW_KEYFRAME_INDEX: PolicyFeature(type=FeatureType.STATE, shape=one),
            keys.RAW_KEYFRAME_MAX: PolicyFeature(type=FeatureType.STATE, shape=one),
        }
        self.features_map = {
            keys.ACTION: keys.ACTION,
            keys.PIXELS_FRONT: keys.FRONT,
            keys.RAW_STATE_PLACEHOLDER: keys.OBS_STATE,
            keys.RAW_INTRINSICS: keys.INTRINSICS,
            keys.RAW_EXTRINSICS: keys.EXTRINSICS,
            keys.RAW_KEYFRAME_TASK: keys.OBS_KEYFRAME_TASK,
            keys.RAW_KEYFRAME_SEED: keys.OBS_KEYFRAME_SEED,
            keys.RAW_KEYFRAME_INDEX: keys.OBS_KEYFRAME_INDEX,
            keys.RAW_KEYFRAME_MAX: keys.OBS_KEYFRAME_MAX,
        }

    @property
    def tasks(self) -> list[str]:
        """The task names the flag selects."""
        return list(TASK_NAMES) if self.task == ALL_TASKS else [self.task]

    def budget(self, task: str) -> int:
        """Task ``task``'s keyframe budget per episode (:func:`task_budget`)."""
        return task_budget(task, self.max_keyframes)

    @property
    def gym_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of every sub-env (the task, its budget and the slot are added per sub-env)."""
        return {
            "split": self.split,
            "image_size": self.image_size,
            "pose_frame": self.pose_frame,
            "speed": self.speed,
            "depth": self.depth,
        }

    def create_envs(self, n_envs: int, use_async_envs: bool = False) -> dict[str, dict[int, Any]]:
        """``{task: {0: VectorEnv}}`` with honest scoring (:func:`~.keyframes_env.create_keyframe_envs`)."""
        from lerobot_scvla.envs.keyframes_env import create_keyframe_envs

        return create_keyframe_envs(self, n_envs, use_async_envs)

    def get_env_processors(self) -> tuple[PolicyProcessorPipeline, PolicyProcessorPipeline]:
        """Moves lerobot-eval's depth onto the dataset's key (:class:`SapienObservationStep`)."""
        from lerobot_scvla.envs.processor import SapienObservationStep

        return PolicyProcessorPipeline(steps=[SapienObservationStep()]), PolicyProcessorPipeline(steps=[])
