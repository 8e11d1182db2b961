"""Scripted stand-ins for CPL's rollouts and evaluations, and a tiny base checkpoint (no training).

The scripted rollout runs the real env in-process: on scene i of each category, attempt 0 is a pose off
the part (a fast-system failure) and attempt 1 the oracle pose (a slow-system correction that succeeds),
with the policy's half of the log written as the policy writes it. So a round has a known set of corrected
samples, independent of how good the tiny model is.

``python -m tests.cpl.scripted <flags of scvla-cpl>`` runs CPL with them (the SIGKILL test's process).
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_scvla.cpl.rollouts import RolloutResult, rollout_figures
from lerobot_scvla.eval_runner import EnvFlags
from lerobot_scvla.rollout_log import PolicyAttemptRecord, append_record

IMAGE_SIZE = 32


def off_part(good: np.ndarray) -> np.ndarray:
    """The oracle pose moved sideways far off the object (a position error: it touches nothing)."""
    bad = np.asarray(good, dtype=np.float64).copy()
    bad[0] += 3.0
    bad[1] += 3.0
    return bad


def expected_samples(env: EnvFlags, n: int, first: int, keep_every: int = 1) -> list[tuple[str, int]]:
    """The (category, scene index) pairs whose correction the scripted rollout makes succeed."""
    from lerobot_scvla.categories import resolve_task

    return [
        (c, i)
        for c in resolve_task(env.task)
        for i in range(first, first + n)
        if (i - first) % keep_every == 0
    ]


def scripted_rollout(keep_every: int = 1):
    """A :data:`lerobot_scvla.cpl.rollouts.RolloutFn` (see the module's docstring)."""

    def rollout(checkpoint: Path, env: EnvFlags, n: int, out: Path, first: int) -> RolloutResult:
        from lerobot_scvla.categories import resolve_task
        from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv
        from lerobot_scvla.sim.oracle import oracle_pose

        out.parent.mkdir(parents=True, exist_ok=True)
        env_log = out.with_name(out.name + "_env.jsonl")
        policy_log = out.with_name(out.name + "_policy.jsonl")
        for category in resolve_task(env.task):
            sim = SapienArticulatedEnv(
                category, split=env.split, seed=env.seed, max_attempts=env.max_attempts,
                image_size=env.image_size, rollout_log=str(env_log),
            )  # fmt: skip
            for i in range(first, first + n):
                sim.reset(seed=i)
                good = oracle_pose(sim.scene_spec)
                poses = [off_part(good)]
                if (i - first) % keep_every == 0:
                    poses.append(good)
                for attempt, pose in enumerate(poses):
                    _, _, terminated, truncated, _ = sim.step(pose)
                    system = "fast" if attempt == 0 else "slow"
                    append_record(policy_log, PolicyAttemptRecord(i, attempt, system, pose=list(pose),
                                                                  category=category))  # fmt: skip
                    if terminated or truncated:
                        break
        figures = rollout_figures(env_log)
        figures["expert_calls_per_episode"] = 0.0
        return RolloutResult(env_log, policy_log, figures)

    return rollout


def constant_eval(checkpoint: Path, env: EnvFlags, n: int, out: Path, first: int) -> dict[str, Any]:
    """An evaluation that runs nothing (for the crash test, whose subject is the buffer and checkpoints)."""
    return {"success": 0.0, "seen": 0.0, "unseen": None, "n_episodes": n}


def make_base_checkpoint(out: Path, image_size: int = IMAGE_SIZE) -> Path:
    """A small untrained SC-VLA checkpoint (policy + processors) on a synthetic dataset's features."""
    import torch
    from lerobot.datasets import LeRobotDataset
    from lerobot.policies.factory import make_policy, make_pre_post_processors

    from lerobot_scvla.testing import build_synthetic_dataset
    from tests.policy.conftest import small_config

    root = out.with_name(out.name + "_data")
    build_synthetic_dataset(
        root, "local/cpl_base", image_size=image_size, num_success=6, num_failure=2, seed=0
    )
    ds = LeRobotDataset("local/cpl_base", root=root, depth_output_unit="m")
    torch.manual_seed(0)
    cfg = small_config(image_size=image_size, tiny={"vision_pretrained": False})
    policy = make_policy(cfg, ds_meta=ds.meta)
    pre, post = make_pre_post_processors(cfg, dataset_stats=ds.meta.stats)
    policy.save_pretrained(out)
    pre.save_pretrained(out)
    post.save_pretrained(out)
    return out


def main(argv: list[str]) -> int:
    """``scvla-cpl`` with the scripted rollouts (``--keep_every`` is not a CPL flag: it is read here)."""
    import draccus

    from lerobot_scvla.cpl import CPLConfig, run_cpl

    eval_real = "--real_eval" in argv
    argv = [a for a in argv if a != "--real_eval"]
    cfg = draccus.parse(config_class=CPLConfig, args=argv)
    run_cpl(cfg, rollout=scripted_rollout(), evaluate=None if eval_real else constant_eval)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
