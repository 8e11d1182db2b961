"""``SapienArticulatedEnv``: one episode = one scene, one step = one attempt at pulling the target part open.

Episodes follow the contract in ``docs/contracts.md``:

* ``reset(seed=i)`` loads scene ``i`` of the category (``SceneKey(category, split, seed, i)``) and renders the
  initial view; ``end_state`` shows the same view until the first attempt.
* ``step(pose)`` executes a 9-float camera-frame pose from the scene's initial state (every attempt restores
  it). Success terminates; the stop action (up exactly zero) ends the episode as it stands; after
  ``max_attempts`` attempts the episode is truncated.
* Labels (success, failure cause, displacement) go to ``info``; the observation carries them only under
  ``oracle_labels`` (labelled oracle ablations).

All sub-envs of a process share one SAPIEN world (:func:`lerobot_scvla.sim.world.get_world`); each step makes
sure its own scene is the one loaded, so a synchronous vector env of several scenes needs one Scene.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from numpy.typing import NDArray

from lerobot_scvla import keys
from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.categories import ALL_CATEGORIES, check_category
from lerobot_scvla.pose import POSE_DIM, is_stop, orthonormalize
from lerobot_scvla.rollout_log import EnvAttemptRecord, append_record
from lerobot_scvla.scenes import PROCEDURAL, SceneKey
from lerobot_scvla.schema import FailureCause


class SapienArticulatedEnv(gym.Env):
    """Pull a part of an articulated object open with a floating suction gripper.

    Args:
        category: PartNet category of the scenes.
        split: ``train`` | ``test`` | ``test_b``.
        assets: ``procedural`` or a folder of PartNet-Mobility objects (:mod:`lerobot_scvla.sim.partnet`).
        seed: salts the scenes.
        split_file: with a PartNet-Mobility folder, the file listing each split's objects
            (``--env.split_file``).
        max_attempts: attempts per episode.
        image_size: square image size.
        oracle_labels: add ``oracle.success`` / ``oracle.cause`` of the last attempt to the observation.
        rollout_log: append one :class:`~lerobot_scvla.rollout_log.EnvAttemptRecord` per attempt to this file.
        state_placeholder: add a constant ``agent_pos = [0.0]`` (``observation.state`` after lerobot-eval's
            renaming) for policies that read a state they do not use (LeRobot 0.6.1's ACT); no information.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 1}

    def __init__(
        self,
        category: str,
        split: str = "test",
        assets: str = PROCEDURAL,
        seed: int = 0,
        max_attempts: int = 4,
        image_size: int = DEFAULT_IMAGE_SIZE,
        oracle_labels: bool = False,
        rollout_log: str | None = None,
        state_placeholder: bool = False,
        split_file: str = "",
    ) -> None:
        super().__init__()
        self.category = check_category(category)
        self.assets = assets if assets == PROCEDURAL else str(Path(assets).expanduser())
        self.split, self.scene_seed, self.split_file = split, seed, split_file
        self.max_attempts, self.image_size = max_attempts, image_size
        self.oracle_labels, self.rollout_log = oracle_labels, rollout_log
        self.state_placeholder = state_placeholder
        self._max_episode_steps = max_attempts  # read by lerobot-eval through env.call
        self.render_mode = "rgb_array"
        self.observation_space = self._make_observation_space()
        self.action_space = spaces.Box(-np.inf, np.inf, (POSE_DIM,), np.float32)
        self._spec: Any = None
        self._scene_index = -1
        self._next_index = 0
        self._initial: Any = None
        self._end_rgb: NDArray[np.uint8] | None = None
        self._attempt = 0
        self._last_pose = np.zeros(POSE_DIM, dtype=np.float32)
        self._last_success = False
        self._last_cause = FailureCause.NONE

    # --------------------------------------------------------------------------------------------- spaces
    def _make_observation_space(self) -> spaces.Dict:
        h = w = self.image_size
        vec = lambda *shape: spaces.Box(-np.inf, np.inf, shape, np.float32)  # noqa: E731
        obs: dict[str, spaces.Space] = {
            keys.PIXELS: spaces.Dict(
                {
                    keys.PIXELS_FRONT: spaces.Box(0, 255, (h, w, 3), np.uint8),
                    keys.PIXELS_END_STATE: spaces.Box(0, 255, (h, w, 3), np.uint8),
                }
            ),
            keys.RAW_DEPTH: spaces.Box(0.0, np.inf, (h, w, 1), np.float32),
            keys.RAW_INTRINSICS: vec(9),
            keys.RAW_EXTRINSICS: vec(12),
            keys.RAW_ATTEMPT_INDEX: vec(1),
            keys.RAW_ATTEMPT_MAX: vec(1),
            keys.RAW_ATTEMPT_POSE: vec(POSE_DIM),
            keys.RAW_SCENE_INDEX: vec(1),
            keys.RAW_SCENE_CATEGORY: vec(1),
        }
        if self.state_placeholder:
            obs[keys.RAW_STATE_PLACEHOLDER] = vec(1)
        if self.oracle_labels:
            obs[keys.RAW_ORACLE_SUCCESS] = vec(1)
            obs[keys.RAW_ORACLE_CAUSE] = vec(1)
        return spaces.Dict(obs)

    # ---------------------------------------------------------------------------------------------- world
    def _world(self) -> Any:
        from lerobot_scvla.sim.world import get_world

        world = get_world(render=True, image_size=self.image_size)
        if self._spec is not None and world.loaded_spec is not self._spec:  # another sub-env loaded its scene
            world.load_spec(self._spec)
            self._spec = world.spec
        return world

    @property
    def scene_key(self) -> SceneKey:
        """The current scene's key."""
        return SceneKey(self.category, self.split, self.scene_seed, self._scene_index)

    @property
    def scene_spec(self) -> Any:
        """The current :class:`~lerobot_scvla.sim.spec.SceneSpec` (``None`` before the first reset)."""
        return self._spec

    def task_description(self) -> str:
        """The plain task of the current scene (lerobot-eval reads it with ``env.call``)."""
        return self._spec.task if self._spec is not None else f"open the {self.category}"

    @property
    def task(self) -> str:
        """Same as :meth:`task_description`."""
        return self.task_description()

    # ---------------------------------------------------------------------------------------------- gym
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        """Loads scene ``seed`` (or the next index when no seed is given) in its initial state."""
        super().reset(seed=seed)
        self._scene_index = int(seed) if seed is not None else self._next_index
        self._next_index = self._scene_index + 1
        from lerobot_scvla.sim.world import get_world

        world = get_world(render=True, image_size=self.image_size)
        self._spec = world.load(self.scene_key, assets=self.assets, split_file=self.split_file)
        self._initial = world.render()
        self._end_rgb = self._initial.rgb
        self._attempt = 0
        self._last_pose = np.zeros(POSE_DIM, dtype=np.float32)
        self._last_success, self._last_cause = False, FailureCause.NONE
        return self._observation(), self._info(displacement=0.0, stopped=False)

    def step(self, action: NDArray[np.floating]) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        """Executes one attempt (or the stop action) and reports what happened."""
        if self._spec is None:
            raise RuntimeError("Call reset() before step().")
        pose = np.asarray(action, dtype=np.float64).reshape(-1)
        if pose.shape != (POSE_DIM,) or not np.all(np.isfinite(pose)):
            raise ValueError(f"The action is a finite 9-float pose [px..fz]; got {pose!r}.")
        start = time.perf_counter()
        if is_stop(pose):
            displacement, stopped, success, cause = 0.0, True, False, FailureCause.NONE
            executed = np.zeros(POSE_DIM)
        else:
            world = self._world()
            executed = orthonormalize(pose)
            result = world.execute(executed, render_end_state=True)
            self._end_rgb = result.end_state.rgb
            displacement, stopped, success = result.displacement, False, result.success
            if success:
                cause = FailureCause.NONE
            else:
                from lerobot_scvla.sim.labels import failure_cause

                cause = failure_cause(self._spec, executed, False)
            self._attempt += 1
            self._last_pose = executed.astype(np.float32)
            self._last_success, self._last_cause = success, cause
        terminated = success or stopped
        truncated = not terminated and self._attempt >= self.max_attempts
        if self.rollout_log:
            self._log(executed, success, cause, displacement, stopped, time.perf_counter() - start)
        info = self._info(displacement, stopped, success, cause)
        return self._observation(), float(success), terminated, truncated, info

    def render(self) -> NDArray[np.uint8]:
        """The latest view: the end state of the last attempt (the initial view before any)."""
        if self._end_rgb is None:
            return np.zeros((self.image_size, self.image_size, 3), dtype=np.uint8)
        return self._end_rgb

    def close(self) -> None:
        """Releases this env's scene reference; the process-wide SAPIEN world stays for other envs."""
        self._spec = None

    # ------------------------------------------------------------------------------------------ helpers
    def _observation(self) -> dict[str, Any]:
        init = self._initial
        obs: dict[str, Any] = {
            keys.PIXELS: {keys.PIXELS_FRONT: init.rgb, keys.PIXELS_END_STATE: self._end_rgb},
            keys.RAW_DEPTH: init.depth,
            keys.RAW_INTRINSICS: init.intrinsics.reshape(-1),
            keys.RAW_EXTRINSICS: init.extrinsics.reshape(-1),
            keys.RAW_ATTEMPT_INDEX: np.array([self._attempt], dtype=np.float32),
            keys.RAW_ATTEMPT_MAX: np.array([self.max_attempts], dtype=np.float32),
            keys.RAW_ATTEMPT_POSE: self._last_pose.copy(),
            keys.RAW_SCENE_INDEX: np.array([self._scene_index], dtype=np.float32),
            keys.RAW_SCENE_CATEGORY: np.array([list(ALL_CATEGORIES).index(self.category)], dtype=np.float32),
        }
        if self.state_placeholder:
            obs[keys.RAW_STATE_PLACEHOLDER] = np.zeros(1, dtype=np.float32)
        if self.oracle_labels:
            obs[keys.RAW_ORACLE_SUCCESS] = np.array([float(self._last_success)], dtype=np.float32)
            obs[keys.RAW_ORACLE_CAUSE] = np.array([float(self._last_cause)], dtype=np.float32)
        return obs

    def _info(
        self,
        displacement: float,
        stopped: bool,
        success: bool = False,
        cause: FailureCause = FailureCause.NONE,
    ) -> dict[str, Any]:
        return {
            keys.INFO_SUCCESS: bool(success),
            keys.INFO_CAUSE: int(cause),
            keys.INFO_DISPLACEMENT: float(displacement),
            keys.INFO_ATTEMPT: int(self._attempt),
            keys.INFO_STOPPED: bool(stopped),
            "scene_index": int(self._scene_index),
            "category": self.category,
        }

    def _log(
        self,
        pose: NDArray[np.float64],
        success: bool,
        cause: FailureCause,
        displacement: float,
        stopped: bool,
        seconds: float,
    ) -> None:
        attempt = self._attempt - (0 if stopped else 1)
        append_record(
            self.rollout_log,
            EnvAttemptRecord(
                scene_index=self._scene_index,
                attempt=attempt,
                category=self.category,
                split=self.split,
                seed=self.scene_seed,
                pose=[float(v) for v in pose],
                success=bool(success),
                cause=cause.word,
                displacement=float(displacement),
                stopped=stopped,
                task=self.task_description(),
            ),
        )
