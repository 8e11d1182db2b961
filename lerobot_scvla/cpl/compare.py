"""CPL runs side by side, round by round: a results file (``kind: cpl_comparison``), its table and a plot.

``scvla-cpl-compare --runs='[outputs/cpl/ema,outputs/cpl/finetune]'
--results_file=docs/results/cpl_methods.json --plot=docs/images/cpl_rounds.png`` reads each run's
``rounds.json`` (written by ``scvla-cpl``). Every round's fast-system evaluation keeps its episodes
(category, scene, success), so each run's last round (or ``--round``) faces its round 0 (the base) paired,
scene by scene, with a bootstrap CI (:func:`lerobot_scvla.results_file.paired_difference`), on Test, Test B
and the training scenes (forgetting). The runs must share their scenes, base checkpoint and budget, or the
comparison is refused.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot_scvla.dataset_io import write_json_atomic
from lerobot_scvla.results_file import EpisodeOutcome, RunResult, paired_difference, provenance

RESULTS_KIND = "cpl_comparison"
EVALS = ("test", "test_b", "train")
"""The fast-system evaluations of a round: the CPL scenes, Test B (new yaw and camera), the training split."""
SHARED_FLAGS = ("scenes", "samples_per_update", "steps_per_update", "batch_size", "lr", "max_corrections",
                "expert", "expert_path", "correct_with")  # fmt: skip
"""Flags every compared run must share (what the rows differ in is the method and its settings)."""
_BASE = "policy"
_NOT_ROW_FLAGS = (*SHARED_FLAGS, _BASE, "output_dir", "results_file", "overwrite", "timeout_s")


@dataclass
class CompareConfig:
    """Flags of ``scvla-cpl-compare``.

    Attributes:
        runs: the CPL run folders (each holds ``rounds.json``).
        labels: one row label per run (default: the method and what sets it apart).
        results_file: where to write the comparison (JSON).
        plot: where to write the plot (PNG); empty = none.
        title: the results file's title.
        round: the round each run's figures face round 0 at; -1 = the last round every run has (runs of
            different lengths compare at the same round; the table and plot still show every round).
    """

    runs: list[str] = field(default_factory=list)
    labels: list[str] = field(default_factory=list)
    results_file: str = ""
    plot: str = ""
    round: int = -1
    title: str = "CPL: fast-system success per round, by continual-learning method"

    def __post_init__(self) -> None:
        if not self.runs:
            raise ValueError("--runs='[<cpl run folder>,...]' is required.")
        if self.labels and len(self.labels) != len(self.runs):
            raise ValueError(f"--labels has {len(self.labels)} entries for {len(self.runs)} --runs.")


def run_label(config: dict[str, Any]) -> str:
    """A run's default label: its method and the settings that set it apart."""
    method = config.get("method", "ema")
    if method == "ema":
        granularity = config.get("ema_granularity", "step")
        return f"ema (α={config.get('ema_decay')}, per {granularity})"
    if method == "replay":
        return f"replay ({config.get('replay_fraction') or 0.5:g} of the original data)"
    if method == "lwf":
        return f"lwf (weight {config.get('lwf_weight')})"
    if method == "ewc":
        return f"ewc (λ={config.get('ewc_weight'):g})"
    return method


def _outcomes(figures: dict[str, Any] | None) -> list[EpisodeOutcome]:
    return [EpisodeOutcome(c, int(i), bool(s), 1) for c, i, s in (figures or {}).get("episodes", [])]


def _paired(last: dict[str, Any] | None, first: dict[str, Any] | None) -> list[float] | None:
    a, b = _outcomes(last), _outcomes(first)
    if not a or not b:
        return None
    diff, lo, hi, n = paired_difference(RunResult("last", {}, 0, len(a), 1, {}, episodes=a),
                                        RunResult("base", {}, 0, len(b), 1, {}, episodes=b))  # fmt: skip
    return [round(diff, 4), round(lo, 4), round(hi, 4), n]


def _round_row(row: dict[str, Any]) -> dict[str, Any]:
    rollout = row.get("rollout") or {}
    ev = row.get("eval") or {}
    return {
        "round": row["round"],
        "updated": bool(row.get("updated")),
        "samples_gained": int(row.get("samples_gained", 0)),
        "buffer_samples": int(row.get("buffer_samples", 0)),
        "rollout_fast": (rollout.get("fast") or {}).get("success"),
        "rollout_fast_slow": (rollout.get("fast_slow") or {}).get("success"),
        "expert_calls_per_episode": rollout.get("expert_calls_per_episode"),
        **{name: (ev.get(name) or {}).get("success") for name in EVALS},
        **{f"{name}_seen_unseen": [(ev.get(name) or {}).get("seen"), (ev.get(name) or {}).get("unseen")]
           for name in ("test", "test_b")},
    }  # fmt: skip


def load_run(folder: str | Path) -> dict[str, Any]:
    """A CPL run's ``rounds.json``.

    Raises:
        FileNotFoundError: if the folder has none (the run has not finished a round table yet).
    """
    path = Path(folder) / "rounds.json"
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} does not exist: run scvla-cpl --output_dir={folder} to its end first."
        )
    return json.loads(path.read_text())


def compare_runs(
    folders: list[str], labels: list[str] | None = None, title: str = "", at_round: int = -1
) -> dict[str, Any]:
    """The comparison of CPL runs: per run its rounds and round ``at_round`` against round 0, paired.

    Args:
        folders: the run folders.
        labels: row labels (default: :func:`run_label`).
        title: the results file's title.
        at_round: the round compared with round 0; -1 = the last round every run has.

    Raises:
        ValueError: if the runs differ in their scenes, base checkpoint or another shared flag, or a run
            lacks ``at_round``.
    """
    runs = [load_run(f) for f in folders]
    common = min(len(run["rounds"]) for run in runs) - 1
    at = common if at_round < 0 else at_round
    if at > common or at < 1:
        raise ValueError(f"--round={at_round}: every run has rounds 1 to {common}; pick one of those.")
    first = runs[0]["config"]
    for folder, run in zip(folders[1:], runs[1:], strict=True):
        for key in (*SHARED_FLAGS, _BASE):
            if run["config"].get(key) != first.get(key):
                raise ValueError(
                    f"{folder} differs from {folders[0]} in {key!r} ({run['config'].get(key)!r} vs "
                    f"{first.get(key)!r}): compare runs on the same scenes, base and budget."
                )
    out_runs = []
    for i, run in enumerate(runs):
        rounds = run["rounds"]
        base, last = rounds[0].get("eval") or {}, rounds[at].get("eval") or {}
        out_runs.append({
            "label": labels[i] if labels else run_label(run["config"]),
            "folder": str(folders[i]),
            "config": {k: v for k, v in run["config"].items() if k not in _NOT_ROW_FLAGS},
            "rounds": [_round_row(r) for r in rounds],
            "last_vs_base": {name: _paired(last.get(name), base.get(name)) for name in EVALS},
            "seconds": round(sum(float(r.get("seconds", 0)) for r in rounds), 1),
        })  # fmt: skip
    shared = {k: first.get(k) for k in (*SHARED_FLAGS, _BASE)}
    return {
        "kind": RESULTS_KIND,
        "title": title,
        "round": at,
        "shared": shared,
        "runs": out_runs,
        **provenance(),
    }


def _pct(value: Any) -> str:
    return "—" if value is None else f"{float(value):.1%}"


def _ci(value: list[float] | None) -> str:
    if not value:
        return "—"
    d, lo, hi, n = value
    return f"{d:+.1%} [{lo:+.1%}, {hi:+.1%}] (n={n})"


def success_with_split(row: dict[str, Any], name: str) -> str:
    """``13.9% (12% / 17%)``: a round's success on ``name`` and, where known, on seen / unseen categories."""
    split = row.get(f"{name}_seen_unseen")
    if not split or all(v is None for v in split) or row.get(name) is None:
        return _pct(row.get(name))
    parts = ["—" if v is None else f"{v:.0%}" for v in split]
    return f"{_pct(row[name])} ({' / '.join(parts)})"


def render_comparison_table(data: dict[str, Any]) -> str:
    """Markdown: a row per run and round, then each run's compared round against its base, paired."""
    lines = [
        "| method | round | fine-tuned | samples gained / in buffer | rollout fast → fast + slow | "
        "expert calls / ep | Test fast (seen / unseen) | Test B fast (seen / unseen) | train fast |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for run in data["runs"]:
        for r in run["rounds"]:
            rollout = (
                "—"
                if r["rollout_fast"] is None
                else f"{_pct(r['rollout_fast'])} → {_pct(r['rollout_fast_slow'])}"
            )
            calls = r["expert_calls_per_episode"]
            lines.append("| " + " | ".join([
                run["label"] if r["round"] == 0 else "", str(r["round"]),
                "base" if r["round"] == 0 else ("yes" if r["updated"] else "no"),
                f"{r['samples_gained']} / {r['buffer_samples']}", rollout,
                "—" if calls is None else f"{calls:.2f}",
                success_with_split(r, "test"), success_with_split(r, "test_b"), _pct(r["train"]),
            ]) + " |")  # fmt: skip
    lines += [
        "",
        f"| method | round {data.get('round')} − base: Test | Test B | train (forgetting) "
        "| minutes, all rounds |",
        "|---|---|---|---|---|",
    ]
    for run in data["runs"]:
        d = run["last_vs_base"]
        lines.append(
            f"| {run['label']} | {_ci(d['test'])} | {_ci(d['test_b'])} | {_ci(d['train'])} | "
            f"{run['seconds'] / 60:.0f} |"
        )
    s = data["shared"]
    sc = s.get("scenes") or {}
    lines += ["", (
        "Fast-system success (one attempt, `lerobot-eval`) of the checkpoint leaving each round; the "
        f"rollouts are fast + slow with up to {s.get('max_corrections')} corrections "
        f"(`correct_with={s.get('correct_with')}`, experts `{s.get('expert')}`). Scenes: "
        f"{sc.get('per_category')} test scenes of each of {sc.get('task')} (Test B: the same with a new "
        f"object yaw and camera; train: {sc.get('train_per_category')} training scenes per category). "
        f"K = {s.get('samples_per_update')} samples per fine-tune of {s.get('steps_per_update')} steps "
        f"(batch {s.get('batch_size')}, lr {s.get('lr')}). Paired 95 % bootstrap CIs over the scenes "
        f"(commit `{data['commit'][:12]}`, {data['created'][:10]})."
    )]  # fmt: skip
    return "\n".join(lines) + "\n"


def plot_comparison(data: dict[str, Any], path: str | Path) -> Path:
    """Fast success per round on Test, Test B and the training scenes, one line per run (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
    titles = {
        "test": "Test (the CPL scenes)",
        "test_b": "Test B (new yaw and camera)",
        "train": "training scenes",
    }
    for ax, name in zip(axes, EVALS, strict=True):
        for run in data["runs"]:
            pts = [(r["round"], r[name]) for r in run["rounds"] if r[name] is not None]
            if pts:
                ax.plot(*zip(*pts, strict=True), marker="o", label=run["label"])
        ax.set_title(titles[name])
        ax.set_xlabel("round")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("fast success")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def main(argv: list[str] | None = None) -> int:
    """``scvla-cpl-compare``: writes the comparison's results file (and plot) and prints its table."""
    from lerobot_scvla.cli_parsing import parse_or_exit

    cfg = parse_or_exit(CompareConfig, "scvla-cpl-compare", argv)
    try:
        data = compare_runs(cfg.runs, cfg.labels or None, cfg.title, cfg.round)
    except (FileNotFoundError, ValueError) as exc:
        print(f"scvla-cpl-compare: {exc}")
        return 2
    if cfg.results_file:
        write_json_atomic(Path(cfg.results_file), data)
    if cfg.plot:
        print(f"Wrote {plot_comparison(data, cfg.plot)}")
    print(render_comparison_table(data))
    return 0


__all__ = [
    "RESULTS_KIND",
    "CompareConfig",
    "compare_runs",
    "main",
    "plot_comparison",
    "render_comparison_table",
    "success_with_split",
]
