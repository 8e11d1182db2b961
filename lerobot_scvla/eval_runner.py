"""Running ``lerobot-eval`` on the ``sapien_articulated`` env and reading its results back.

The main job and the figure scripts evaluate every policy the same way a user does: LeRobot's own
``lerobot-eval`` in a subprocess (plugin discovery, draccus parsing, LeRobot's rollout loop and success
accounting), with our env's flags. :func:`run_lerobot_eval` returns the success rate per category from
``eval_info.json`` and the attempts the env logged (``--env.rollout_log``).
"""

from __future__ import annotations

import json
import subprocess
import time
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from lerobot_scvla.policy.train import ProgressFn, lerobot_executable, offline_env, stream_command
from lerobot_scvla.rollout_log import DETECTED_SUCCESS, PolicyAttemptRecord, read_records


def lerobot_eval_executable() -> str:
    """``lerobot-eval`` (see :func:`lerobot_scvla.policy.train.lerobot_executable`)."""
    return lerobot_executable("lerobot-eval", "pip install lerobot")


@dataclass(frozen=True)
class EnvFlags:
    """The ``--env.*`` flags of an evaluation.

    Attributes:
        task: ``seen`` | ``unseen`` | ``all`` | categories (comma-separated).
        split: the scenes' split (``test`` for held-out shapes).
        seed: the scene salt (``--env.seed``); ``lerobot-eval --seed`` picks the scene indices.
        max_attempts: attempts per episode: 1 = the fast system alone, n + 1 = n slow-system corrections.
        image_size: rendered image size.
        assets: ``procedural`` or a PartNet-Mobility folder.
        state_placeholder: add ``observation.state`` for policies that read one (LeRobot's ACT).
        oracle_labels: expose the env's labels (labelled oracle ablations only).
    """

    task: str = "seen"
    split: str = "test"
    seed: int = 0
    max_attempts: int = 1
    image_size: int = 128
    assets: str = "procedural"
    state_placeholder: bool = False
    oracle_labels: bool = False

    def args(self) -> list[str]:
        """The flags as ``lerobot-eval`` arguments."""
        return [
            "--env.type=sapien_articulated",
            f"--env.task={self.task}",
            f"--env.split={self.split}",
            f"--env.seed={self.seed}",
            f"--env.max_attempts={self.max_attempts}",
            f"--env.image_size={self.image_size}",
            f"--env.assets={self.assets}",
            f"--env.state_placeholder={str(self.state_placeholder).lower()}",
            f"--env.oracle_labels={str(self.oracle_labels).lower()}",
        ]


@dataclass
class EvalResult:
    """One ``lerobot-eval`` run.

    Attributes:
        name: a label for tables (``fast``, ``constant``, ``act`` ...).
        command: the command line.
        output_dir: LeRobot's output folder (``eval_info.json``).
        env_log: the env's rollout log.
        per_category: success rate (0–1) by category.
        n_episodes: episodes evaluated in all.
        success: overall success rate (0–1).
        attempts: attempts the env executed in all (from the rollout log).
        seconds: wall time of the run (start-up included).
        extra: anything else the caller wants in the summary.
    """

    name: str
    command: list[str]
    output_dir: Path
    env_log: Path
    per_category: dict[str, float]
    n_episodes: int
    success: float
    attempts: int
    seconds: float
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The figures, JSON-ready."""
        return {
            "success": round(self.success, 4),
            "n_episodes": self.n_episodes,
            "attempts_per_episode": round(self.attempts / max(1, self.n_episodes), 3),
            "per_category": {k: round(v, 4) for k, v in self.per_category.items()},
            "seconds": round(self.seconds, 1),
            "env_log": str(self.env_log),
            **self.extra,
        }


def eval_command(
    policy_args: Sequence[str],
    env: EnvFlags,
    n_episodes: int,
    output_dir: str | Path,
    env_log: str | Path,
    seed: int = 0,
    batch_size: int = 1,
) -> list[str]:
    """The ``lerobot-eval`` command line (synchronous envs; one SAPIEN scene per process)."""
    return [
        lerobot_eval_executable(),
        *policy_args,
        *env.args(),
        f"--env.rollout_log={env_log}",
        f"--eval.n_episodes={n_episodes}",
        f"--eval.batch_size={batch_size}",
        "--eval.use_async_envs=false",
        f"--seed={seed}",
        f"--output_dir={output_dir}",
    ]


def read_eval_info(output_dir: str | Path) -> tuple[dict[str, float], int, float]:
    """``(success by category, episodes, overall success)`` from LeRobot's ``eval_info.json``."""
    info = json.loads((Path(output_dir) / "eval_info.json").read_text())
    per_category = {g: float(v["pc_success"]) / 100.0 for g, v in info["per_group"].items()}
    overall = info["overall"]
    return per_category, int(overall["n_episodes"]), float(overall["pc_success"]) / 100.0


def run_lerobot_eval(
    name: str,
    policy_args: Sequence[str],
    env: EnvFlags,
    n_episodes: int,
    output_dir: str | Path,
    seed: int = 0,
    batch_size: int = 1,
    timeout: float | None = None,
    policy_log: bool = False,
    *,
    log_file: TextIO | None = None,
    progress: ProgressFn | None = None,
    threads: int | None = None,
) -> EvalResult:
    """Runs ``lerobot-eval`` and reads its results.

    Args:
        name: the label of this run.
        policy_args: ``--policy.*`` flags (``--policy.path=...`` or ``--policy.type=...``).
        env: the env flags.
        n_episodes: episodes per category.
        output_dir: LeRobot's output folder (must not exist); the env log goes beside it.
        seed: ``lerobot-eval --seed`` (episode ``i`` of a category is its test scene ``seed + i``).
        batch_size: parallel envs (SC-VLA's slow system wants 1).
        timeout: seconds before the run is killed.
        policy_log: also have the policy write its rollout log (``--policy.rollout_log``, beside the env
            log) and put its :func:`policy_log_figures` and path (``policy_log``) in the result's ``extra``.
        log_file: a text stream that gets ``lerobot-eval``'s output as it arrives (stdout and stderr
            interleaved; without it and ``progress`` the output is captured).
        progress: called with ``(finished episodes, episodes)`` as the env's rollout log grows (an episode
            ends at a success, a stop or its last attempt); ``episodes`` is ``n_episodes`` times the
            categories of ``env.task``.
        threads: CPU threads ``lerobot-eval`` may use (torch's and the software renderer's:
            ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS``, ``LP_NUM_THREADS``), for runs side by side; ``None``
            leaves them as they are (every core).

    Raises:
        RuntimeError: with the log's tail when ``lerobot-eval`` fails.
    """
    from lerobot_scvla.rollout_log import EnvAttemptRecord, read_records

    output_dir = Path(output_dir)
    env_log = output_dir.with_name(output_dir.name + "_env.jsonl")
    env_log.unlink(missing_ok=True)
    policy_log_path = output_dir.with_name(output_dir.name + "_policy.jsonl")
    if policy_log:
        policy_log_path.unlink(missing_ok=True)
        policy_args = [*policy_args, f"--policy.rollout_log={policy_log_path}"]
    cmd = eval_command(policy_args, env, n_episodes, output_dir, env_log, seed, batch_size)
    child_env = offline_env()
    if threads is not None:
        child_env.update({k: str(threads) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "LP_NUM_THREADS")})
    start = time.time()
    if log_file is None and progress is None:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, env=child_env, timeout=timeout, check=False
        )
        returncode, log = proc.returncode, proc.stdout + proc.stderr
    else:
        poll = episode_counter(env_log, env, n_episodes, progress) if progress is not None else None
        returncode, log = stream_command(cmd, child_env, timeout, log_file, poll=poll)
    seconds = time.time() - start
    if returncode != 0 or not (output_dir / "eval_info.json").is_file():
        raise RuntimeError(f"lerobot-eval failed (exit {returncode}): {' '.join(cmd)}\n{log[-4000:]}")
    per_category, episodes, success = read_eval_info(output_dir)
    attempts = sum(
        1 for r in read_records(env_log) if isinstance(r, EnvAttemptRecord) and not r.stopped
    ) if env_log.is_file() else 0  # fmt: skip
    result = EvalResult(name, cmd, output_dir, env_log, per_category, episodes, success, attempts, seconds)
    if policy_log:
        from lerobot_scvla.correction_figures import correction_figures

        result.extra.update(policy_log_figures(policy_log_path))
        result.extra["corrections"] = correction_figures(policy_log_path, env_log)
        result.extra["policy_log"] = str(policy_log_path)
    return result


def episode_counter(env_log: Path, env: EnvFlags, n_episodes: int, progress: ProgressFn) -> Any:
    """A poll function that counts the episodes the env's rollout log shows finished and reports them."""
    from lerobot_scvla.categories import resolve_task

    try:
        total: int | None = n_episodes * len(resolve_task(env.task))
    except ValueError:
        total = None
    state = {"offset": 0, "partial": b"", "done": 0}
    progress(0, total)

    def poll() -> None:
        try:
            with open(env_log, "rb") as f:
                f.seek(state["offset"])
                data = f.read()
        except FileNotFoundError:
            return
        state["offset"] += len(data)
        lines = (state["partial"] + data).split(b"\n")
        state["partial"] = lines.pop()
        done = state["done"]
        for line in lines:
            try:
                rec = json.loads(line)
            except ValueError:
                continue
            if rec.get("kind") != "env":
                continue
            if rec.get("success") or rec.get("stopped") or rec.get("attempt", 0) + 1 >= env.max_attempts:
                done += 1
        if done != state["done"]:
            state["done"] = done
            progress(done, total)

    return poll


def policy_log_figures(policy_log: Path) -> dict[str, Any]:
    """Figures of a policy rollout log.

    Expert calls per episode (all and by expert), decision times by system, and how often detection said
    "not done" after a failed attempt (the env ends an episode at its first success, so every later attempt
    follows a failure; a log without decisions counts its stops as detections).
    """
    calls: Counter[tuple[int, int]] = Counter()
    by_expert: Counter[str] = Counter()
    detections: list[bool] = []
    episodes: set[tuple[int, int]] = set()
    times: dict[str, list[float]] = defaultdict(list)
    episode = -1
    for r in read_records(policy_log):
        if not isinstance(r, PolicyAttemptRecord):
            continue
        if r.attempt == 0:
            episode += 1
        key = (episode, r.scene_index)
        episodes.add(key)
        calls[key] += len(r.expert_calls)
        by_expert.update(c.expert for c in r.expert_calls)
        times[r.system].append(r.seconds)
        if (
            r.attempt > 0 and "detect" in r.prompts
        ):  # the env ends an episode at success: this followed a failure
            said_done = r.decision == DETECTED_SUCCESS or (not r.decision and r.system == "stop")
            detections.append(not said_done)
    n = max(1, len(episodes))
    return {
        "detection_after_failures": {
            "asked": len(detections),
            "said_not_done": round(float(np.mean(detections)), 4) if detections else None,
        },
        "expert_calls_per_episode": round(sum(calls.values()) / n, 3),
        "expert_calls_per_episode_by_expert": {k: round(v / n, 3) for k, v in sorted(by_expert.items())},
        "ms_per_decision": {k: round(1000 * float(np.mean(v)), 1) for k, v in times.items() if v},
    }


def format_table(results: Sequence[EvalResult]) -> str:
    """A plain-text table: one row per run, success overall and per category."""
    categories = sorted({c for r in results for c in r.per_category})
    width = max([22, *(len(r.name) + 2 for r in results)])
    head = f"{'policy':<{width}}{'success':>9}{'attempts/ep':>13}  " + " ".join(
        f"{c[:10]:>10}" for c in categories
    )
    rows = [head]
    for r in results:
        per = " ".join(f"{r.per_category.get(c, float('nan')):>10.0%}" for c in categories)
        rows.append(f"{r.name:<{width}}{r.success:>9.1%}{r.attempts / max(1, r.n_episodes):>13.2f}  {per}")
    return "\n".join(rows)
