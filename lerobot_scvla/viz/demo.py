"""A demo rollout for the viewer: a real env episode (a pose on the object's body, then the oracle).

The env half is real: :class:`~lerobot_scvla.envs.sapien_env.SapienArticulatedEnv` executes both poses and
writes its rollout log. The policy half is **scripted** (no checkpoint needed): the prompts are the policy's
own templates (:mod:`lerobot_scvla.policy.text.prompts`) filled with this episode's poses, the answers are
the poses that were executed, and the expert candidates are oracle poses (``answered_by="scripted oracle"``).

Run ``python -m lerobot_scvla.viz.demo OUT_DIR`` (after ``source .venv/bin/activate``, which applies the
Vulkan exports): it writes ``env.jsonl``, ``policy.jsonl``, ``rollout.rrd`` and ``rollout.png``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.rollout_log import ExpertCall, PolicyAttemptRecord, append_record

DEMO_RANGE = (np.r_[-2.0, -2.0, 2.0, -1, -1, -1, -1, -1, -1], np.r_[2.0, 2.0, 8.0, 1, 1, 1, 1, 1, 1])
"""An illustrative MIN_MAX range for the demo's bins (a trained policy uses its dataset's statistics)."""


def _bins(pose: NDArray[np.float64]) -> NDArray[np.int64]:
    from lerobot_scvla.policy.text import pose_text

    lo, hi = DEMO_RANGE
    return pose_text.quantize(2.0 * (np.asarray(pose) - lo) / (hi - lo) - 1.0)


def body_pose(spec, obs, good: NDArray[np.float64]) -> NDArray[np.float64]:
    """A pose on the object's static body, near the target (a position error), approaching like ``good``."""
    from lerobot_scvla.sim.labels import BASE_LINK, link_mask
    from lerobot_scvla.viz.geometry import depth_to_points

    pts, valid = depth_to_points(obs.depth, obs.intrinsics)
    body = valid & (link_mask(spec) == BASE_LINK)
    if not body.any():
        out = np.asarray(good, dtype=np.float64).copy()
        out[0] += 0.45
        return out
    cand = pts[body]
    dist = np.linalg.norm(cand - good[:3], axis=1)
    far_enough = dist >= 0.25  # clearly off the target part
    pick = np.argmin(np.where(far_enough, dist, np.inf)) if far_enough.any() else np.argmax(dist)
    return np.concatenate([cand[pick], good[3:6], good[6:9]])


def write_demo_rollout(
    folder: str | Path,
    category: str = "StorageFurniture",
    scene_index: int = 0,
    image_size: int = DEFAULT_IMAGE_SIZE,
) -> tuple[Path, Path]:
    """Runs the demo episode and writes ``env.jsonl`` and ``policy.jsonl`` in ``folder``; returns both."""
    from lerobot_scvla.envs.sapien_env import SapienArticulatedEnv
    from lerobot_scvla.policy.text import prompts
    from lerobot_scvla.schema import FailureCause
    from lerobot_scvla.sim.oracle import oracle_pose, oracle_poses
    from lerobot_scvla.sim.world import get_world

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    env_log, policy_log = folder / "env.jsonl", folder / "policy.jsonl"
    for p in (env_log, policy_log):
        p.unlink(missing_ok=True)
    env = SapienArticulatedEnv(category, image_size=image_size, max_attempts=3, rollout_log=str(env_log))
    env.reset(seed=scene_index)
    world = get_world(render=True, image_size=image_size)
    spec = world.spec  # the scene the env just loaded
    obs = world.render()
    good = oracle_pose(spec)
    bad = body_pose(spec, obs, good)
    _, _, _, _, info = env.step(bad)
    cause = FailureCause(info["failure_cause"])
    task = spec.task
    append_record(
        policy_log,
        PolicyAttemptRecord(
            scene_index,
            0,
            "fast",
            {prompts.FAST: prompts.render_fast_prompt(task)},
            {prompts.FAST: prompts.render_answer(prompts.FAST, prompts.pose_answer(_bins(bad)))},
            [],
            0.0,
            [float(v) for v in bad],
        ),
    )
    cands = np.concatenate([good[None], oracle_poses(spec, spec.key.action_rng("viz-demo"), 2)])
    scores = [0.92, 0.71, 0.48]
    env.step(good)
    answered = cause if cause in (FailureCause.POSITION, FailureCause.ROTATION, FailureCause.BOTH) else None
    slow_prompts = {
        prompts.DETECT: prompts.render_detect_prompt(task, _bins(bad)),
        prompts.CAUSE: prompts.render_cause_prompt(task, _bins(bad)),
    }
    slow_answers = {
        prompts.DETECT: prompts.render_answer(prompts.DETECT, prompts.detect_answer(False)),
        prompts.CAUSE: prompts.render_answer(prompts.CAUSE, [answered.word]) if answered else "other",
    }
    if answered is not None:
        slow_prompts[prompts.CORRECT] = prompts.render_correct_prompt(
            task, _bins(bad), answered, _bins(cands[0])
        )
        slow_answers[prompts.CORRECT] = prompts.render_answer(
            prompts.CORRECT, prompts.pose_answer(_bins(good))
        )
    append_record(
        policy_log,
        PolicyAttemptRecord(
            scene_index,
            1,
            "slow",
            slow_prompts,
            slow_answers,
            [ExpertCall("position", cands.round(6).tolist(), scores, "scripted oracle", 0.0)],
            0.0,
            [float(v) for v in good],
        ),
    )
    return env_log, policy_log


def main(argv: list[str] | None = None) -> int:
    """``python -m lerobot_scvla.viz.demo OUT_DIR``: the demo logs, ``rollout.rrd`` and ``rollout.png``."""
    from lerobot_scvla.viz.exports import save_episode_recording
    from lerobot_scvla.viz.recording import how_to_open

    p = argparse.ArgumentParser(prog="python -m lerobot_scvla.viz.demo", description=__doc__.splitlines()[0])
    p.add_argument("out_dir", type=Path)
    p.add_argument("--category", default="StorageFurniture")
    p.add_argument("--scene_index", type=int, default=0)
    p.add_argument("--image_size", type=int, default=DEFAULT_IMAGE_SIZE)
    args = p.parse_args(argv)
    env_log, policy_log = write_demo_rollout(args.out_dir, args.category, args.scene_index, args.image_size)
    rrd = save_episode_recording(
        env_log,
        policy_log,
        args.scene_index,
        args.out_dir / "rollout.rrd",
        category=args.category,
        image_size=args.image_size,
        png_path=args.out_dir / "rollout.png",
    )
    print(f"Wrote {env_log}, {policy_log}, {args.out_dir / 'rollout.png'} and {rrd}.")
    print(f"Open it with: {how_to_open(rrd)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
