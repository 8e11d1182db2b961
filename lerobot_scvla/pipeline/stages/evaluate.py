"""Stage ``evaluate``: lerobot-eval on held-out test scenes: constant pose, ACT, SC-VLA fast, fast + slow."""

from __future__ import annotations

import os
import re
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lerobot_scvla.categories import resolve_task
from lerobot_scvla.eval_runner import EnvFlags
from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class EvaluateStageConfig:
    """Flags of the evaluate stage.

    Every row runs on the same scenes (``build.test_scenes`` held-out shapes per category of the build's
    categories, or ``scenes_per_category`` of each of ``task``'s categories). With
    ``max_corrections = n`` the table holds, beside the single-attempt rows, every row that may use ``n + 1``
    attempts: the equal-budget baselines and SC-VLA fast + slow.

    Attributes:
        max_corrections: slow-system corrections per episode (the env then allows ``n + 1`` attempts);
            0 = single-attempt rows only.
        expert: the slow system's candidate generator (``--policy.experts.name``); ``auto`` = ``learned``
            with the experts stage's position expert when that stage ran, else ``depth`` (the stand-in).
        expert_path: the learned experts' folder (default: the experts stage's).
        correct_with: the fast + slow rows' correction modes, in order: ``model`` (the correction prompt:
            the paper's method) and ``candidate`` (the expert's candidate sent as it is, a labelled ablation).
        expert_selection: ``adaptive`` (the experts the diagnosed cause calls for) or ``both``
            (``--policy.ablations.expert_selection``).
        compare_both_experts: one more fast + slow row (the first correction mode) with
            ``--policy.ablations.expert_selection=both``: the expert calls it costs and the success it buys.
        equal_budget: the baselines with the same ``n + 1`` attempts: Experts x(n+1) (``scvla_experts``, its
            candidates one per attempt), Fast x(n+1) (``fast_resample``: the fast prompt sampled again) and
            Fast-then-Experts (the fast pose, then the candidates; no detection, no correction prompt).
        image_size: the env's image size (default: the build stage's).
        task: the categories to evaluate on (``--env.task``: ``seen``, ``unseen``, ``all`` or categories);
            default: the build's (held-out shapes of the training categories). ``unseen`` evaluates the same
            checkpoints on the ten categories none of them was trained on.
        scenes_per_category: test scenes per category (default: the build's ``test_scenes``); with
            ``lerobot-eval --seed=0`` the first ``k`` scenes are the same for every ``k``.
        results_file: where the results file goes (default ``<output_dir>/evaluate/results.json``); the
            README's demo table is generated from the committed ``docs/results/demo.json``.
        jobs: rows evaluated at once, each ``lerobot-eval`` on its share of the cores (1 = one after the
            other, each with every core). Every row's process pays its start-up (imports, the renderer's
            first shader compile) on one core while another row runs.
    """

    max_corrections: int = 3
    expert: str = "auto"
    expert_path: str = ""
    correct_with: list[str] = field(default_factory=lambda: ["model", "candidate"])
    expert_selection: str = "adaptive"
    compare_both_experts: bool = True
    equal_budget: bool = True
    image_size: int | None = None
    task: str = ""
    scenes_per_category: int = 0
    results_file: str = ""
    jobs: int = 2

    def __post_init__(self) -> None:
        if self.jobs < 1:
            raise ValueError(f"evaluate.jobs={self.jobs} must be >= 1.")
        if self.task:
            resolve_task(self.task)  # a bad category fails at parse time, naming it
        if self.scenes_per_category < 0:
            raise ValueError(f"evaluate.scenes_per_category={self.scenes_per_category} must be >= 0.")


@dataclass
class EvalRow:
    """One row to run: its label, settings, ``lerobot-eval`` policy flags and env."""

    name: str
    settings: dict[str, Any]
    policy_args: list[str]
    env: Any
    logged: bool = False


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    runs = {k: v for k, v in result.items() if isinstance(v, dict) and "success" in v}
    if not runs:
        return "no runs"
    best = max(runs, key=lambda k: runs[k]["success"])
    episodes = sum(v["n_episodes"] for v in runs.values())
    return f"{len(runs)} runs, {episodes} episodes; best {best} {runs[best]['success']:.1%}"


@stage("evaluate", order=60, headline=_headline)
def run(cfg: EvaluateStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Evaluate every trained policy with lerobot-eval on the test scenes and print success side by side."""
    from lerobot_scvla.eval_runner import format_table, run_lerobot_eval
    from lerobot_scvla.pipeline.console import child_output, echo, progress

    build, train = ctx.results.get("build"), ctx.results.get("train")
    if not build or not train:
        raise RuntimeError("The evaluate stage needs the build and train stages: run them in the same job.")
    here = ctx.stage_dir("evaluate")
    size = cfg.image_size or build["image_size"]
    categories = _categories(cfg, build, ctx)
    fast = EnvFlags(
        task=",".join(categories),
        split="test",
        seed=build["seed"],
        max_attempts=1,
        image_size=size,
        assets=ctx.assets,
        state_placeholder=True,
    )
    n = cfg.scenes_per_category or build["test_scenes"]
    expert_path = cfg.expert_path or (ctx.results.get("experts") or {}).get("expert_path", "")
    expert = cfg.expert if cfg.expert != "auto" else ("learned" if expert_path else "depth")
    rows = _rows(cfg, build, train, fast, expert, expert_path)
    jobs = min(cfg.jobs, len(rows)) or 1
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    threads = max(1, cores // jobs) if jobs > 1 else None
    per_row = n * len(categories)
    done = [0] * len(rows)
    lock = threading.Lock()
    label = f"eval {len(rows)} rows" + (f", {jobs} at a time" if jobs > 1 else "")
    with progress(per_row * len(rows), label, "episode") as bar:

        def evaluate_row(i: int) -> Any:
            def count(finished: int, _total: int | None = None) -> None:
                with lock:
                    delta, done[i] = finished - done[i], finished
                bar.update(delta)

            row = rows[i]
            slug = re.sub(r"[^a-z0-9]+", "_", row.name.lower()).strip("_")
            result = run_lerobot_eval(
                row.name, [*row.policy_args, "--policy.device=cpu"], row.env, n, here / slug,
                policy_log=row.logged, log_file=child_output(), progress=count, threads=threads,
            )  # fmt: skip
            count(per_row)
            return result

        results = _in_parallel(evaluate_row, len(rows), jobs, lambda i, r: _report_row(rows[i], r, expert))
    _pair_first_corrections(rows, results)
    table = format_table(results)
    (here / "table.txt").write_text(table + "\n")
    echo(table)
    out: dict[str, Any] = {r.name: r.summary() for r in results}
    out["results_file"] = str(_write_results(cfg, ctx, build, categories, n, rows, results, here))
    slow = [r for r in results if "policy_log" in r.extra and r.name.startswith("SC-VLA fast+slow")]
    if slow:
        out["fast_slow_env_log"] = str(slow[0].env_log)
        out["fast_slow_policy_log"] = slow[0].extra["policy_log"]
        out["image_size"] = size
    return out


def _in_parallel(
    work: Callable[[int], Any], count: int, jobs: int, on_done: Callable[[int, Any], None]
) -> list[Any]:
    """``[work(0), ..., work(count - 1)]``, ``jobs`` at a time; ``on_done(i, result)`` as each ends.

    A failure stops the rows not yet started and is raised once the running ones end.
    """
    from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait

    results: list[Any] = [None] * count
    with ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="evaluate") as pool:
        pending = {pool.submit(work, i): i for i in range(count)}
        while pending:
            finished, _ = wait(pending, return_when=FIRST_EXCEPTION)
            for future in finished:
                i = pending.pop(future)
                if future.exception() is not None:
                    for other in pending:
                        other.cancel()
                    raise future.exception()  # type: ignore[misc]
                results[i] = future.result()
                on_done(i, results[i])
    return results


def _report_row(row: EvalRow, result: Any, expert: str) -> None:
    """Prints the row's line; a logged row's result also gets its ``expert``, and its figures are printed."""
    name = row.name
    print(f"  {name:<46} {result.success:6.1%} of {result.n_episodes} episodes ({result.seconds:.0f} s)")
    if not row.logged:
        return
    result.extra["expert"] = expert
    print(f"    expert calls per episode: {result.extra['expert_calls_per_episode']} "
          f"{result.extra['expert_calls_per_episode_by_expert']}; detection after failures: "
          f"{result.extra['detection_after_failures']}; "
          f"ms per decision: {result.extra['ms_per_decision']}")  # fmt: skip
    corrections = result.extra.get("corrections", {})
    if corrections.get("tried"):
        print(f"    corrections: {corrections['tried']} tried, {corrections['succeeded']} succeeded; "
              f"contact point a candidate's in {corrections['point_is_a_candidate']:.0%}, nearer the "
              f"failed pose than every candidate in "
              f"{corrections['point_nearer_the_failed_than_every_candidate']:.0%}")  # fmt: skip


def _pair_first_corrections(rows: list[EvalRow], results: list[Any]) -> None:
    """Puts, in the first model-correction row, its first corrections paired with the candidate row's."""
    from lerobot_scvla.correction_figures import paired_first_corrections

    by_mode = {}
    for row, result in zip(rows, results, strict=True):
        by_mode.setdefault(row.settings.get("correction"), result)
    model, candidate = by_mode.get("model"), by_mode.get("candidate")
    if model is not None and candidate is not None:
        pairs = paired_first_corrections(model.env_log, candidate.env_log)
        model.extra["first_corrections_vs_candidate"] = pairs
        print(f"  first corrections, model vs candidate as it is, on the same scenes: {pairs}")


def _categories(cfg: EvaluateStageConfig, build: dict[str, Any], ctx: RunContext) -> list[str]:
    """The categories every row is evaluated on: the build's, or those of ``cfg.task`` the assets have."""
    if not cfg.task:
        return list(build["categories"])
    from lerobot_scvla.sim.sources import categories_with_assets

    available = set(categories_with_assets(ctx.assets, "test"))
    categories = [c for c in resolve_task(cfg.task) if c in available]
    if not categories:
        raise ValueError(
            f"evaluate.task={cfg.task!r}: none of its categories has test scenes in assets={ctx.assets!r}; "
            "name categories the assets have."
        )
    return categories


def _rows(
    cfg: EvaluateStageConfig,
    build: dict[str, Any],
    train: dict[str, Any],
    fast: Any,
    expert: str,
    expert_path: str,
) -> list[EvalRow]:
    """The table's rows, in order: single-attempt rows, then the rows with ``n + 1`` attempts."""
    n = cfg.max_corrections
    budget = EnvFlags(**{**fast.__dict__, "max_attempts": n + 1})
    data = {"data": _training_data(train.get("dataset_root"), build)}
    base_data = {"data": _training_data(train.get("baselines_dataset_root"), build)}
    one = {"attempts": 1}
    rows: list[EvalRow] = []
    if "constant" in train:
        rows.append(EvalRow("constant pose", {"policy": "scvla_constant", **one, **base_data},
                            [f"--policy.path={train['constant']['checkpoint']}"], fast))  # fmt: skip
    if "act" in train:
        rows.append(EvalRow("ACT (LeRobot)", {"policy": "act", **one, **base_data},
                            [f"--policy.path={train['act']['checkpoint']}"], fast))  # fmt: skip
    experts_args = ["--policy.type=scvla_experts", f"--policy.expert_path={expert_path}"]
    if expert_path:
        rows.append(EvalRow(
            "Experts (scvla_experts)", {"policy": "scvla_experts", **one}, experts_args, fast, logged=True
        ))  # fmt: skip
    ckpt = train.get("scvla", {}).get("checkpoint")
    if ckpt:
        rows.append(EvalRow("SC-VLA fast", {"policy": "scvla", **one, **data},
                            [f"--policy.path={ckpt}", "--policy.slow.max_corrections=0"], fast))  # fmt: skip
    if n <= 0:
        return rows
    attempts = {"attempts": n + 1}
    expert_args = [f"--policy.experts.name={expert}"]
    expert_args += [f"--policy.experts.path={expert_path}"] if expert == "learned" else []
    slow_base = [f"--policy.path={ckpt}", f"--policy.slow.max_corrections={n}", *expert_args]
    if cfg.equal_budget and expert_path:
        rows.append(EvalRow(
            f"Experts x{n + 1}", {"policy": "scvla_experts", **attempts}, experts_args, budget, logged=True
        ))  # fmt: skip
    if cfg.equal_budget and ckpt:
        rows.append(EvalRow(
            f"Fast x{n + 1}", {"policy": "scvla", **attempts, **data, "note": "fast prompt resampled (T=1)"},
            [*slow_base, "--policy.ablations.slow_system=fast_resample"], budget, logged=True,
        ))  # fmt: skip
        rows.append(EvalRow(
            f"Fast-then-Experts x{n + 1}", {"policy": "scvla", **attempts, **data, "experts": expert},
            [*slow_base, "--policy.ablations.slow_system=fast_then_experts"], budget, logged=True,
        ))  # fmt: skip
    if not ckpt:
        return rows
    selections = [cfg.expert_selection]
    if cfg.compare_both_experts and cfg.expert_selection != "both":
        selections.append("both")
    for mode in cfg.correct_with:
        for selection in selections if mode == cfg.correct_with[0] else selections[:1]:
            label = f"SC-VLA fast+slow x{n}, {mode} correction"
            label += "" if selection == cfg.expert_selection else f", {selection} experts"
            settings = {"policy": "scvla", **attempts, **data, "correction": mode, "experts": expert,
                        "expert_selection": selection}  # fmt: skip
            args = [*slow_base, f"--policy.ablations.correct_with={mode}",
                    f"--policy.ablations.expert_selection={selection}"]  # fmt: skip
            rows.append(EvalRow(label, settings, args, budget, logged=True))
    return rows


def _training_data(root: str | None, build: dict[str, Any]) -> str:
    """``build`` (the builder's split) or ``relabelled`` (the relabel stage's), from a train stage's root."""
    return "build" if not root or root == build["train_root"] else "relabelled"


def _write_results(
    cfg: EvaluateStageConfig,
    ctx: RunContext,
    build: dict[str, Any],
    categories: list[str],
    n: int,
    rows: list[EvalRow],
    results: list[Any],
    here: Path,
) -> Path:
    """Writes the stage's results file (every row with its settings and per-episode outcomes)."""
    from lerobot_scvla.results_file import new_results_file, run_result

    trained = set(build["categories"])
    kind = "held-out test shapes" if set(categories) <= trained else "test scenes"
    unseen = [c for c in categories if c not in trained]
    note = ""
    if len(unseen) == len(categories):
        note = " (categories no policy was trained on)"
    elif unseen:
        note = f" (not trained on: {', '.join(unseen)})"
    scenes = {
        "categories": categories,
        "split": "test",
        "seed": build["seed"],
        "episodes_per_category": n,
        "episodes": n * len(categories),
        "description": f"{n} {kind} of each of {', '.join(categories)}{note}",
    }
    runs = [
        run_result(r.name, row.settings, r.summary(), r.env_log) for row, r in zip(rows, results, strict=True)
    ]
    reference = next((r.name for r in results if r.name.startswith("Experts x")), "")
    path = Path(cfg.results_file) if cfg.results_file else here / "results.json"
    return new_results_file("make demo", scenes, runs, reference=reference).save(path)
