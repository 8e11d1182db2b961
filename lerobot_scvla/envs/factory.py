"""Vector envs for ``lerobot-eval`` with honest scoring: one task group per category, built lazily.

LeRobot's default ``create_envs`` uses ``AutoresetMode.SAME_STEP`` without ``freeze_after_episode_end``, and
the eval mask keeps one step after ``done``: with several envs in a batch, a failed episode would be credited
with the first step of the next auto-reset scene. Here every sub-env is wrapped in LeRobot's
``FreezeAfterEpisodeEnd`` and the vector env autoresets on the *next* step, so a finished episode replays its
terminal transition and nothing else is ever counted.

Each category is its own task group, so ``lerobot-eval``'s ``per_group`` output is per-category success.
Sub-envs build nothing at construction: the process-wide SAPIEN world is created on the first reset (one
Scene per process, shared by all sub-envs and categories of a synchronous vector env).
"""

from __future__ import annotations

import logging
from collections.abc import Callable

import gymnasium as gym
from lerobot.envs.configs import EnvConfig
from lerobot.envs.utils import _LazyAsyncVectorEnv, freeze_after_episode_end

# The configs are :class:`~lerobot_scvla.envs.configuration_sapien.SapienArticulatedEnvConfig` s; that module
# calls this one from ``create_envs``, so the annotations name LeRobot's base class (no import back).


def make_env_fn(cfg: EnvConfig, category: str) -> Callable[[], gym.Env]:
    """A picklable factory of one sub-env for ``category``."""
    from functools import partial

    from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv

    return partial(SapienArticulatedEnv, category=category, **cfg.gym_kwargs)


def available_categories(cfg: EnvConfig) -> list[str]:
    """The categories of the task flag that can be built with the chosen assets.

    A group (``seen`` / ``unseen`` / ``all``) keeps the categories that have a procedural generator (or, with
    ``--env.assets=<folder>``, PartNet-Mobility objects in that folder) and logs the others; a category named
    explicitly without one is an error.

    Raises:
        ValueError: if nothing can be built, or an explicitly named category has no generator / no objects.
    """
    from lerobot_scvla.categories import CATEGORY_GROUPS
    from lerobot_scvla.scenes import PROCEDURAL
    from lerobot_scvla.sim.sources import categories_with_assets

    available = categories_with_assets(cfg.assets, cfg.split, cfg.split_file)
    procedural = cfg.assets == PROCEDURAL
    what = "a procedural generator" if procedural else f"PartNet-Mobility objects in {cfg.assets}"
    wanted = cfg.categories
    have = [c for c in wanted if c in available]
    missing = [c for c in wanted if c not in available]
    if missing and cfg.task not in CATEGORY_GROUPS:
        if procedural:
            raise ValueError(f"No procedural generator for {missing} yet; available: {', '.join(available)}.")
        raise ValueError(
            f"No PartNet-Mobility objects of {missing} in {cfg.assets}; it has: {', '.join(available)}."
        )
    if missing:
        logging.warning(
            "--env.task=%s: evaluating the %d categories with %s (%s); %d more (%s) have none.",
            cfg.task,
            len(have),
            what,
            ", ".join(have),
            len(missing),
            ", ".join(missing),
        )
    if not have:
        raise ValueError(f"--env.task={cfg.task}: none of {wanted} has {what}.")
    return have


def create_sapien_envs(
    cfg: EnvConfig, n_envs: int, use_async_envs: bool = False
) -> dict[str, dict[int, gym.vector.VectorEnv]]:
    """``{category: {0: VectorEnv}}`` for every category the task flag names.

    Args:
        cfg: the env config.
        n_envs: sub-envs per category (``--eval.batch_size``).
        use_async_envs: one worker process per sub-env (each with its own SAPIEN Scene), created lazily, one
            category at a time.
    """
    if n_envs < 1:
        raise ValueError(f"n_envs must be >= 1, got {n_envs}.")
    envs: dict[str, dict[int, gym.vector.VectorEnv]] = {}
    for category in available_categories(cfg):
        fns = [make_env_fn(cfg, category) for _ in range(n_envs)]
        if use_async_envs and n_envs > 1:
            envs[category] = {0: _LazyAsyncVectorEnv(fns)}  # wraps in FreezeAfterEpisodeEnd + NEXT_STEP
        else:
            envs[category] = {
                0: gym.vector.SyncVectorEnv(
                    [freeze_after_episode_end(fn) for fn in fns],
                    autoreset_mode=gym.vector.AutoresetMode.NEXT_STEP,
                )
            }
    return envs
