"""``SapienKeyframesEnv``: one episode = one seeded keyframe task, one step = one 7-DoF keyframe.

* ``reset(seed=i)`` builds the task from seed ``SPLIT_SEED_BASE[split] + i``, puts the gripper home (open, at
  rest) and renders the front view.
* ``step(action)`` decodes the 10-float keyframe (:mod:`lerobot_scvla.sim.keyframe_tasks.codec`), moves the
  tool to it along a straight line, then sets the gripper (:meth:`KeyframeWorld.execute`). Nothing is
  restored: whatever the keyframe left (a move that did not arrive, a part half-way) is where the next one
  starts. Success (read from the task's joint after the keyframe) terminates; the stop action (up exactly
  zero) ends the episode as it stands; after the budget the episode is truncated.

Sub-envs build nothing at construction: sub-env slot ``i`` shares the process-wide render world of slot ``i``
with the other task groups (evaluated one after the other). :func:`create_keyframe_envs` wraps every
sub-env in LeRobot's ``FreezeAfterEpisodeEnd`` with ``AutoresetMode.NEXT_STEP``, so only real transitions
are scored.
"""

from __future__ import annotations

from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import _LazyAsyncVectorEnv, freeze_after_episode_end
from numpy.typing import NDArray

from lerobot_scvla import keys
from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.envs.configuration_keyframes import (
    MAX_TASK_SEED,
    SPLIT_SEED_BASE,
    task_budget,
)
from lerobot_scvla.sim.keyframe_tasks.codec import (
    KEYFRAME_ACTION_DIM,
    check_frame,
    decode_action,
    is_stop_action,
)
from lerobot_scvla.sim.keyframe_tasks.demonstrator import CONTACT_SPEED
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import TASK_DESCRIPTIONS, KeyframeWorld, task_index
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES


class SapienKeyframesEnv(gym.Env):
    """A keyframe task with the floating two-finger gripper, one keyframe per step.

    Args:
        task: one of :data:`~lerobot_scvla.sim.keyframe_tasks.tasks.TASK_NAMES`.
        split: ``train`` | ``test`` (the seed base).
        image_size: the front image's square size.
        max_keyframes: keyframes per episode (0: the demonstrator's count + the margin).
        pose_frame: ``camera`` | ``world``: the frame of the action's pose and the state.
        speed: the tool's speed along each straight line (m/s).
        depth: also observe the front camera's depth (``depth``, ``(H, W, 1)`` metres, the gripper masked).
        slot: which process-wide render world to use (the sub-env's index in its vector env).
        world: a world to use instead (tests pass a physics-only one; its images are black).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        task: str,
        split: str = "test",
        image_size: int = DEFAULT_IMAGE_SIZE,
        max_keyframes: int = 0,
        pose_frame: str = "camera",
        speed: float = CONTACT_SPEED,
        depth: bool = True,
        slot: int = 0,
        world: KeyframeWorld | None = None,
    ) -> None:
        super().__init__()
        if task not in TASK_NAMES:
            raise ValueError(f"Unknown keyframe task {task!r}; known: {', '.join(TASK_NAMES)}.")
        self.task_name, self.split, self.image_size = task, split, image_size
        self.seed_base = SPLIT_SEED_BASE[split]
        self.max_keyframes = task_budget(task, max_keyframes)
        self.pose_frame, self.speed, self.slot = check_frame(pose_frame), speed, slot
        self.depth = depth
        self._max_episode_steps = self.max_keyframes  # read by lerobot-eval through env.call
        self.render_mode = "rgb_array"
        h = w = image_size
        vec = lambda *shape: spaces.Box(-np.inf, np.inf, shape, np.float32)  # noqa: E731
        space = {
            keys.PIXELS: spaces.Dict({keys.PIXELS_FRONT: spaces.Box(0, 255, (h, w, 3), np.uint8)}),
            keys.RAW_STATE_PLACEHOLDER: vec(KEYFRAME_ACTION_DIM),
            keys.RAW_INTRINSICS: vec(9),
            keys.RAW_EXTRINSICS: vec(12),
            keys.RAW_KEYFRAME_TASK: vec(1),
            keys.RAW_KEYFRAME_SEED: vec(1),
            keys.RAW_KEYFRAME_INDEX: vec(1),
            keys.RAW_KEYFRAME_MAX: vec(1),
        }
        if depth:
            space[keys.RAW_DEPTH] = spaces.Box(0.0, np.inf, (h, w, 1), np.float32)
        self.observation_space = spaces.Dict(space)
        self.action_space = spaces.Box(-np.inf, np.inf, (KEYFRAME_ACTION_DIM,), np.float32)
        self._world = world
        self._task_seed = -1
        self._next_index = 0
        self._keyframe = 0
        self._rgb: NDArray[np.uint8] | None = None
        self._depth: NDArray[np.float32] | None = None
        self._success = False

    # ---------------------------------------------------------------------------------------------- world
    def world(self) -> KeyframeWorld:
        """This sub-env's world (the slot's process-wide render world unless one was given)."""
        if self._world is None:
            from lerobot_scvla.sim.keyframe_tasks.keyframe_world import get_keyframe_world

            self._world = get_keyframe_world(self.slot, self.image_size)
        return self._world

    @property
    def task_seed(self) -> int:
        """The current task's seed (-1 before the first reset)."""
        return self._task_seed

    def task_description(self) -> str:
        """The plain task (lerobot-eval reads it with ``env.call``)."""
        return TASK_DESCRIPTIONS[self.task_name]

    @property
    def task(self) -> str:
        """Same as :meth:`task_description`."""
        return self.task_description()

    # ---------------------------------------------------------------------------------------------- gym
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Builds the task of episode seed ``seed`` (or the next one when no seed is given)."""
        super().reset(seed=seed)
        index = int(seed) if seed is not None else self._next_index
        self._next_index = index + 1
        task_seed = self.seed_base + index
        if not 0 <= task_seed < MAX_TASK_SEED:
            raise ValueError(f"Task seed {task_seed} is outside [0, {MAX_TASK_SEED}) (episode seed {index}).")
        self._task_seed = task_seed
        world = self.world()
        world.load(self.task_name, task_seed, owner=self)
        self._keyframe, self._success = 0, False
        self._rgb, self._depth = world.render_views()
        return self._observation(), self._info(arrived=True, stopped=False)

    def step(self, action: NDArray[np.floating]) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Executes one keyframe (or the stop action) from the current state."""
        world = self.world()
        if self._task_seed < 0 or world.owner is not self:
            raise RuntimeError("Call reset() before step() (another sub-env has loaded this slot's world).")
        stopped = is_stop_action(action)
        arrived = True
        if not stopped:
            keyframe = decode_action(
                action, self.pose_frame, world.extrinsics, self.speed, f"step_{self._keyframe}"
            )
            arrived = world.execute(keyframe)
            self._keyframe += 1
            self._success = world.success()
            self._rgb, self._depth = world.render_views()
        terminated = self._success or stopped
        truncated = not terminated and self._keyframe >= self.max_keyframes
        return self._observation(), float(self._success), terminated, truncated, self._info(arrived, stopped)

    def render(self) -> NDArray[np.uint8]:
        """The latest front view."""
        if self._rgb is None:
            return np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        return self._rgb

    def close(self) -> None:
        """Leaves the process-wide world to the other sub-envs."""
        self._task_seed = -1

    # ------------------------------------------------------------------------------------------ helpers
    def _observation(self) -> dict[str, Any]:
        world = self.world()
        scalar = lambda v: np.array([v], dtype=np.float32)  # noqa: E731
        obs = {
            keys.PIXELS: {keys.PIXELS_FRONT: self.render()},
            keys.RAW_STATE_PLACEHOLDER: world.state(self.pose_frame),
            keys.RAW_INTRINSICS: world.intrinsics.reshape(-1).astype(np.float32),
            keys.RAW_EXTRINSICS: world.extrinsics.reshape(-1).astype(np.float32),
            keys.RAW_KEYFRAME_TASK: scalar(task_index(self.task_name)),
            keys.RAW_KEYFRAME_SEED: scalar(self._task_seed),
            keys.RAW_KEYFRAME_INDEX: scalar(self._keyframe),
            keys.RAW_KEYFRAME_MAX: scalar(self.max_keyframes),
        }
        if self.depth:
            size = (self.image_size, self.image_size, 1)
            obs[keys.RAW_DEPTH] = self._depth if self._depth is not None else np.zeros(size, np.float32)
        return obs

    def _info(self, arrived: bool, stopped: bool) -> dict[str, Any]:
        return {
            keys.INFO_SUCCESS: bool(self._success),
            keys.INFO_STOPPED: bool(stopped),
            "arrived": bool(arrived),
            "keyframe_index": int(self._keyframe),
            "joint_value": float(self.world().joint_value),
            "task_seed": int(self._task_seed),
            "task_name": self.task_name,
        }


def create_keyframe_envs(
    cfg: EnvConfig, n_envs: int, use_async_envs: bool = False
) -> dict[str, dict[int, gym.vector.VectorEnv]]:
    """``{task: {0: VectorEnv}}`` for every task the flag names (each its own ``per_group`` row).

    Args:
        cfg: a :class:`~lerobot_scvla.envs.configuration_keyframes.SapienKeyframesEnvConfig`.
        n_envs: sub-envs per task (``--eval.batch_size``); sub-env ``i`` uses render world slot ``i``.
        use_async_envs: one worker process per sub-env (each with its own Scenes), created lazily.
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}.")
    envs: dict[str, dict[int, gym.vector.VectorEnv]] = {}
    for task in cfg.tasks:
        fns = [
            partial(SapienKeyframesEnv, task=task, max_keyframes=cfg.max_keyframes, slot=i, **cfg.gym_kwargs)
            for i in range(n_envs)
        ]
        if use_async_envs and n_envs > 1:
            envs[task] = {0: _LazyAsyncVectorEnv(fns)}  # wraps in FreezeAfterEpisodeEnd + NEXT_STEP
        else:
            envs[task] = {
                0: gym.vector.SyncVectorEnv(
                    [freeze_after_episode_end(fn) for fn in fns],
                    autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
                )
            }
    return envs
