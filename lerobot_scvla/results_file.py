"""Results files: every figure the README and the docs show, with what produced it and each episode's outcome.

A results file (JSON, written by the command that measured it, committed under ``docs/results/``) holds:

* provenance: the command line, the commit, the lock file's SHA-256, the Python / torch versions, the date;
* the scenes: categories, split, scene salt, episodes per category;
* one run per table row: its name, its settings (policy, correction mode, expert selection, attempts allowed),
  success overall and per category, attempts and expert calls per episode, and its episodes (category, scene
  index, success, attempts), so that any two rows on the same scenes can be compared pair by pair.

:func:`paired_difference` is that comparison: the mean success difference of two runs over the episodes they
share, with a paired bootstrap 95 % confidence interval. ``lerobot_scvla.results_tables`` renders the tables.
"""

from __future__ import annotations

import hashlib
import json
import platform
import subprocess
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_scvla.dataset_io import write_json_atomic
from lerobot_scvla.rollout_log import env_episodes, read_records

RESULTS_VERSION = 1
LOG_FIGURES = (
    "detection_after_failures",
    "expert_calls_per_episode_by_expert",
    "ms_per_decision",
    "corrections",
    "first_corrections_vs_candidate",
)
"""The figures of an evaluation's summary (``EvalResult.extra``) that a row of a results file keeps."""


@dataclass
class EpisodeOutcome:
    """One episode of a run: which scene, whether it succeeded, and the attempts it took."""

    category: str
    scene_index: int
    success: bool
    attempts: int


@dataclass
class RunResult:
    """One row: a policy evaluated with given settings on the file's scenes.

    Attributes:
        name: the row's label.
        settings: what distinguishes the row (``policy``, ``correction``, ``expert_selection``,
            ``max_attempts``, ...), rendered in the table's settings column.
        success: overall success rate (0–1).
        n_episodes: episodes evaluated.
        attempts_per_episode: executed attempts per episode.
        per_category: success rate by category.
        expert_calls_per_episode: expert queries per episode (``None`` when the policy logged none).
        seconds: wall time of the run.
        episodes: the per-episode outcomes (from the env's rollout log).
        figures: the row's other figures read from its rollout logs (:data:`LOG_FIGURES`: detection after
            failures, expert calls by expert, time per decision, what the corrections were).
    """

    name: str
    settings: dict[str, Any]
    success: float
    n_episodes: int
    attempts_per_episode: float
    per_category: dict[str, float]
    expert_calls_per_episode: float | None = None
    seconds: float = 0.0
    episodes: list[EpisodeOutcome] = field(default_factory=list)
    figures: dict[str, Any] = field(default_factory=dict)


@dataclass
class ResultsFile:
    """A results file (see the module docstring)."""

    title: str
    command: list[str]
    commit: str
    lock_sha256: str
    environment: dict[str, str]
    created: str
    scenes: dict[str, Any]
    runs: list[RunResult]
    reference: str = ""
    version: int = RESULTS_VERSION

    def run(self, name: str) -> RunResult:
        """The run called ``name``.

        Raises:
            KeyError: naming the runs there are.
        """
        for r in self.runs:
            if r.name == name:
                return r
        raise KeyError(f"No run {name!r} in {self.title!r}; runs: {', '.join(r.name for r in self.runs)}.")

    def save(self, path: str | Path) -> Path:
        """Writes the file (indented JSON), atomically."""
        path = Path(path)
        write_json_atomic(path, asdict(self))
        return path

    @classmethod
    def load(cls, path: str | Path) -> ResultsFile:
        """Reads a file written by :meth:`save`.

        Raises:
            ValueError: for a file of another format version.
        """
        data = json.loads(Path(path).read_text())
        if data.get("version") != RESULTS_VERSION:
            raise ValueError(
                f"{path} is a results file of version {data.get('version')}, not {RESULTS_VERSION}."
            )
        runs = [
            RunResult(**{**r, "episodes": [EpisodeOutcome(**e) for e in r.get("episodes", [])]})
            for r in data.pop("runs")
        ]
        return cls(**{**data, "runs": runs})


def episodes_from_env_log(env_log: str | Path) -> list[EpisodeOutcome]:
    """Per-episode outcomes from an env rollout log (:func:`lerobot_scvla.rollout_log.env_episodes`)."""
    return [
        EpisodeOutcome(
            ep[0].category,
            ep[0].scene_index,
            any(r.success for r in ep),
            sum(1 for r in ep if not r.stopped),
        )
        for ep in env_episodes(read_records(env_log))
    ]


def provenance(repo: str | Path | None = None) -> dict[str, Any]:
    """The command line, commit, lock hash, versions and date of this process."""
    repo = Path(repo) if repo is not None else Path(__file__).resolve().parents[1]
    try:
        commit = subprocess.run(
            ["git", "-C", str(repo), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
            timeout=10,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
        ).stdout.strip()
        commit += "+dirty" if dirty else ""
    except (OSError, subprocess.SubprocessError):
        commit = "unknown"
    lock = repo / "requirements" / "lock.txt"
    lock_sha = hashlib.sha256(lock.read_bytes()).hexdigest() if lock.is_file() else "no lock"
    env = {"python": platform.python_version(), "platform": platform.platform()}
    try:
        import torch

        env["torch"] = torch.__version__
        env["torch_threads"] = str(torch.get_num_threads())
    except ImportError:
        pass
    return {
        "command": [Path(sys.argv[0]).name, *sys.argv[1:]],
        "commit": commit,
        "lock_sha256": lock_sha,
        "environment": env,
        "created": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
    }


def paired_difference(
    a: RunResult, b: RunResult, n_boot: int = 10_000, seed: int = 0
) -> tuple[float, float, float, int]:
    """``a`` minus ``b`` in success over the episodes both ran (paired by category and scene).

    Returns:
        ``(mean difference, 2.5 % bound, 97.5 % bound, pairs)`` from a paired bootstrap of the episodes.

    Raises:
        ValueError: when the runs share no episode.
    """

    def by_scene(run: RunResult) -> dict[tuple[str, int], float]:
        return {(e.category, e.scene_index): float(e.success) for e in run.episodes}

    sa, sb = by_scene(a), by_scene(b)
    shared = sorted(set(sa) & set(sb))
    if not shared:
        raise ValueError(f"{a.name!r} and {b.name!r} share no episode: compare runs on the same scenes.")
    diff = np.array([sa[k] - sb[k] for k in shared])
    rng = np.random.default_rng(seed)
    means = diff[rng.integers(0, len(diff), size=(n_boot, len(diff)))].mean(axis=1)
    lo, hi = np.percentile(means, [2.5, 97.5])
    return float(diff.mean()), float(lo), float(hi), len(shared)


def run_result(
    name: str,
    settings: dict[str, Any],
    summary: dict[str, Any],
    env_log: str | Path,
) -> RunResult:
    """A row from an :class:`~lerobot_scvla.eval_runner.EvalResult` summary and its env log."""
    return RunResult(
        name=name,
        settings=settings,
        success=float(summary["success"]),
        n_episodes=int(summary["n_episodes"]),
        attempts_per_episode=float(summary["attempts_per_episode"]),
        per_category={k: float(v) for k, v in summary["per_category"].items()},
        expert_calls_per_episode=summary.get("expert_calls_per_episode"),
        seconds=float(summary.get("seconds", 0.0)),
        episodes=episodes_from_env_log(env_log),
        figures={k: summary[k] for k in LOG_FIGURES if k in summary},
    )


def new_results_file(
    title: str, scenes: dict[str, Any], runs: Sequence[RunResult], reference: str = ""
) -> ResultsFile:
    """A results file of ``runs`` with this process's provenance; ``reference`` names the row others face."""
    return ResultsFile(title=title, scenes=scenes, runs=list(runs), reference=reference, **provenance())


__all__ = [
    "RESULTS_VERSION",
    "EpisodeOutcome",
    "ResultsFile",
    "RunResult",
    "episodes_from_env_log",
    "new_results_file",
    "paired_difference",
    "provenance",
    "run_result",
]
