"""CPL's two uses of ``lerobot-eval``: fast + slow rollouts that collect corrections, fast evaluations.

Both are functions of ``(checkpoint, env flags, episodes per category, output folder, first scene)`` so the
round loop (:mod:`lerobot_scvla.cpl.loop`) can take others (tests script the rollouts).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot_scvla.categories import SEEN_CATEGORIES
from lerobot_scvla.eval_runner import EnvFlags, run_lerobot_eval
from lerobot_scvla.results_file import episodes_from_env_log
from lerobot_scvla.rollout_log import env_episodes, read_records


@dataclass
class RolloutResult:
    """A fast + slow rollout: its logs and figures.

    Attributes:
        env_log: the env's rollout log.
        policy_log: the policy's rollout log (``None`` without one).
        figures: JSON-ready figures (:func:`rollout_figures`).
    """

    env_log: Path
    policy_log: Path | None
    figures: dict[str, Any] = field(default_factory=dict)


RolloutFn = Callable[[Path, EnvFlags, int, Path, int], RolloutResult]
"""``(checkpoint, env flags, episodes per category, output folder, first scene index) -> RolloutResult``."""
EvalFn = Callable[[Path, EnvFlags, int, Path, int], dict[str, Any]]
"""``(checkpoint, env flags, episodes per category, output folder, first scene index) -> figures``."""


def group_success(per_category: dict[str, float]) -> dict[str, float | None]:
    """Mean success of the seen and of the unseen categories (``None`` for a group without categories)."""
    seen = [v for c, v in per_category.items() if c in SEEN_CATEGORIES]
    unseen = [v for c, v in per_category.items() if c not in SEEN_CATEGORIES]
    return {
        "seen": round(sum(seen) / len(seen), 4) if seen else None,
        "unseen": round(sum(unseen) / len(unseen), 4) if unseen else None,
    }


def rollout_figures(env_log: Path) -> dict[str, Any]:
    """Fast (first attempt) and fast + slow success of a rollout's env log, overall and seen / unseen.

    An episode is one scene's run of attempts (attempt 0 starts one); it succeeded when any attempt did.
    """
    episodes: list[tuple[str, bool, bool]] = []  # (category, first attempt succeeded, any succeeded)
    if env_log.is_file():
        for ep in env_episodes(read_records(env_log)):
            if ep[0].attempt != 0:  # a log that begins mid-episode: not a whole episode
                continue
            ok = [r.success and not r.stopped for r in ep]
            episodes.append((ep[0].category, ok[0], any(ok)))
    out: dict[str, Any] = {"episodes": len(episodes)}
    for name, index in (("fast", 1), ("fast_slow", 2)):
        per: dict[str, list[bool]] = {}
        for ep in episodes:
            per.setdefault(ep[0], []).append(bool(ep[index]))
        per_category = {c: sum(v) / len(v) for c, v in sorted(per.items())}
        overall = sum(bool(ep[index]) for ep in episodes) / max(1, len(episodes))
        out[name] = {"success": round(overall, 4), **group_success(per_category)}
    return out


def lerobot_eval_rollout(
    policy_args: Sequence[str] = (), device: str = "cpu", timeout: float | None = None
) -> RolloutFn:
    """The default rollout: ``lerobot-eval`` with the checkpoint's fast + slow system and both rollout logs.

    Args:
        policy_args: more ``--policy.*`` flags (experts, ``correct_with``, ``slow.max_corrections``).
        device: ``--policy.device``.
        timeout: seconds before ``lerobot-eval`` is killed.
    """

    def rollout(checkpoint: Path, env: EnvFlags, n: int, out: Path, first: int) -> RolloutResult:
        args = [f"--policy.path={checkpoint}", f"--policy.device={device}", *policy_args]
        result = run_lerobot_eval(
            "fast+slow", args, env, n, out, seed=first, timeout=timeout, policy_log=True
        )  # fmt: skip
        figures = rollout_figures(result.env_log)
        figures["expert_calls_per_episode"] = result.extra.get("expert_calls_per_episode")
        figures["lerobot_eval_success"] = round(result.success, 4)
        figures["attempts_per_episode"] = round(result.attempts / max(1, result.n_episodes), 3)
        figures["seconds"] = round(result.seconds, 1)
        return RolloutResult(result.env_log, Path(result.extra["policy_log"]), figures)

    return rollout


def lerobot_eval_fast(device: str = "cpu", timeout: float | None = None) -> EvalFn:
    """The default evaluation: ``lerobot-eval`` of the fast system alone (one attempt per episode).

    Its figures keep every episode's ``[category, scene index, success]`` (``episodes``), so rounds compare
    paired, scene by scene (:mod:`lerobot_scvla.cpl.compare`).
    """

    def evaluate(checkpoint: Path, env: EnvFlags, n: int, out: Path, first: int) -> dict[str, Any]:
        args = [f"--policy.path={checkpoint}", f"--policy.device={device}", "--policy.slow.max_corrections=0"]
        result = run_lerobot_eval("fast", args, env, n, out, seed=first, timeout=timeout)
        return {
            "success": round(result.success, 4),
            **group_success(result.per_category),
            "n_episodes": result.n_episodes,
            "per_category": {k: round(v, 4) for k, v in result.per_category.items()},
            "seconds": round(result.seconds, 1),
            "episodes": [
                [e.category, e.scene_index, int(e.success)] for e in episodes_from_env_log(result.env_log)
            ],
        }

    return evaluate
