"""One scripted demonstration through the ``sapien_keyframes`` env, as the frames of a keyframe dataset.

Frame ``k`` holds what the policy sees before keyframe ``k`` (the env's observation: the front image, the
state = the tool pose and finger opening, the camera) and, as ``action``, the demonstrator's keyframe ``k``
in the env's 10-float layout. Recording through the env itself means the training frames and what
``lerobot-eval`` gives the policy are the same thing by construction.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dataset_builders.keyframes.write import ACTION_NAMES
from lerobot_scvla import keys
from lerobot_scvla.envs.keyframes_env import SapienKeyframesEnv
from lerobot_scvla.sim.keyframe_tasks.codec import KEYFRAME_ACTION_DIM, encode_keyframe
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import demonstrator_keyframes

STATE_NAMES = ["px", "py", "pz", "ux", "uy", "uz", "fx", "fy", "fz", "gripper_opening"]
"""The state's columns: the tool pose now and the finger opening (0 shut .. 1 fully open)."""

KEYFRAME_INDEX = keys.OBS_KEYFRAME_INDEX
"""The keyframes run before the frame: the env's observation of that name (the fast prompt's step)."""
KEYFRAME_TASK_SEED = "keyframe.task_seed"
KEYFRAME_ARRIVED = "keyframe.arrived"


def demo_features(image_size: int) -> dict[str, dict[str, Any]]:
    """The dataset's features (``docs/contracts.md``, "Keyframe datasets")."""
    one = {"dtype": "int64", "shape": (1,), "names": None}
    return {
        keys.FRONT: {
            "dtype": "image",
            "shape": (image_size, image_size, 3),
            "names": ["height", "width", "channels"],
        },
        keys.OBS_STATE: {"dtype": "float32", "shape": (len(STATE_NAMES),), "names": STATE_NAMES},
        keys.INTRINSICS: {"dtype": "float32", "shape": (9,), "names": None},
        keys.EXTRINSICS: {"dtype": "float32", "shape": (12,), "names": None},
        keys.ACTION: {"dtype": "float32", "shape": (KEYFRAME_ACTION_DIM,), "names": ACTION_NAMES},
        KEYFRAME_INDEX: dict(one),
        KEYFRAME_TASK_SEED: dict(one),
        KEYFRAME_ARRIVED: dict(one),
    }


@dataclass
class DemoEpisode:
    """One recorded demonstration.

    Attributes:
        task: the task's name.
        episode: the env's episode seed.
        task_seed: the task's seed (the split's base + ``episode``).
        frames: the dataset frames, one per keyframe (without ``task``).
        description: the plain task (the frames' ``task``).
        success: whether the task succeeded after the last keyframe.
        arrived: per keyframe, whether the move arrived.
    """

    task: str
    episode: int
    task_seed: int
    frames: list[dict[str, Any]] = field(default_factory=list)
    description: str = ""
    success: bool = False
    arrived: list[bool] = field(default_factory=list)


def _flat(obs: dict[str, Any], key: str) -> NDArray[np.float32]:
    return np.asarray(obs[key], dtype=np.float32).reshape(-1)


def record_episode(env: SapienKeyframesEnv, episode: int) -> DemoEpisode:
    """Plays the demonstrator on episode seed ``episode`` of ``env`` and records one frame per keyframe."""
    obs, _ = env.reset(seed=episode)
    plan = demonstrator_keyframes(env.task_name, env.task_seed)
    extrinsics = _flat(obs, keys.RAW_EXTRINSICS).reshape(3, 4)
    out = DemoEpisode(env.task_name, episode, env.task_seed, description=env.task_description())
    for k, keyframe in enumerate(plan):
        action = encode_keyframe(keyframe, env.pose_frame, extrinsics)
        frame = {
            keys.FRONT: np.asarray(obs[keys.PIXELS][keys.PIXELS_FRONT], dtype=np.uint8),
            keys.OBS_STATE: _flat(obs, keys.RAW_STATE_PLACEHOLDER),
            keys.INTRINSICS: _flat(obs, keys.RAW_INTRINSICS),
            keys.EXTRINSICS: _flat(obs, keys.RAW_EXTRINSICS),
            keys.ACTION: action,
            KEYFRAME_INDEX: np.array([k], dtype=np.int64),
            KEYFRAME_TASK_SEED: np.array([env.task_seed], dtype=np.int64),
        }
        obs, _, terminated, truncated, info = env.step(action)
        frame[KEYFRAME_ARRIVED] = np.array([int(info["arrived"])], dtype=np.int64)
        out.frames.append(frame)
        out.arrived.append(bool(info["arrived"]))
        out.success = bool(info[keys.INFO_SUCCESS])
        if terminated or truncated:
            break
    return out
