"""Stage ``evaluate``: lerobot-eval on held-out test scenes: constant pose, ACT, SC-VLA fast, fast + slow."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, stage


@dataclass
class EvaluateStageConfig:
    """Flags of the evaluate stage.

    Attributes:
        max_corrections: slow-system corrections per episode in the fast + slow run (the env then allows
            ``max_corrections + 1`` attempts); 0 = skip that run.
        expert: the slow system's candidate generator (``--policy.experts.name``); ``auto`` =
            ``learned`` with the
            experts stage's position expert when that stage ran, else ``depth`` (the stand-in).
        expert_path: the learned experts' folder (default: the experts stage's).
        correct_with: ``candidate`` (the expert's candidate is sent as it is) or ``model`` (the correction
            prompt). At the demo's scale the correction prompt is undertrained and the candidate does better
            (docs/evaluation.md), hence the default.
        expert_selection: ``adaptive`` (the experts the diagnosed cause calls for) or ``both``
            (``--policy.ablations.expert_selection``).
        compare_both_experts: also run fast + slow with ``--policy.ablations.expert_selection=both``
            (always ask the
            position and the rotation experts), for the expert calls it costs and the success it buys.
        image_size: the env's image size (default: the build stage's).
    """

    max_corrections: int = 3
    expert: str = "auto"
    expert_path: str = ""
    correct_with: str = "candidate"
    expert_selection: str = "adaptive"
    compare_both_experts: bool = True
    image_size: int | None = None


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
    from lerobot_scvla.eval_runner import EnvFlags, format_table, run_lerobot_eval
    from lerobot_scvla.pipeline.console import child_output, echo, progress

    build, train = ctx.results.get("build"), ctx.results.get("train")
    if not build or not train:
        raise RuntimeError("The evaluate stage needs the build and train stages: run them in the same job.")
    here = ctx.stage_dir("evaluate")
    size = cfg.image_size or build["image_size"]
    fast = EnvFlags(
        task=",".join(build["categories"]),
        split="test",
        seed=build["seed"],
        max_attempts=1,
        image_size=size,
        state_placeholder=True,
    )
    n = build["test_scenes"]
    expert_path = cfg.expert_path or (ctx.results.get("experts") or {}).get("expert_path", "")
    expert = cfg.expert if cfg.expert != "auto" else ("learned" if expert_path else "depth")
    runs: list[tuple[str, list[str], EnvFlags, bool]] = []
    if "constant" in train:
        runs.append(("constant pose", [f"--policy.path={train['constant']['checkpoint']}"], fast, False))
    if "act" in train:
        runs.append(("ACT (LeRobot)", [f"--policy.path={train['act']['checkpoint']}"], fast, False))
    if expert_path:
        experts_args = ["--policy.type=scvla_experts", f"--policy.expert_path={expert_path}"]
        runs.append(("Experts (scvla_experts)", experts_args, fast, False))
    if "scvla" in train:
        ckpt = train["scvla"]["checkpoint"]
        runs.append(
            ("SC-VLA fast", [f"--policy.path={ckpt}", "--policy.slow.max_corrections=0"], fast, False)
        )
        if cfg.max_corrections > 0:
            slow_env = EnvFlags(**{**fast.__dict__, "max_attempts": cfg.max_corrections + 1})
            slow_args = [
                f"--policy.path={ckpt}", f"--policy.slow.max_corrections={cfg.max_corrections}",
                f"--policy.experts.name={expert}", f"--policy.ablations.correct_with={cfg.correct_with}",
                *([f"--policy.experts.path={expert_path}"] if expert == "learned" else []),
            ]  # fmt: skip
            selections = [cfg.expert_selection]
            if cfg.compare_both_experts and cfg.expert_selection != "both":
                selections.append("both")
            for selection in selections:
                suffix = "" if selection == cfg.expert_selection else f" ({selection} experts)"
                args = [*slow_args, f"--policy.ablations.expert_selection={selection}"]
                runs.append((f"SC-VLA fast+slow x{cfg.max_corrections}{suffix}", args, slow_env, True))
    results = []
    for name, policy_args, env, logged in runs:
        slug = name.lower().replace(" (", "_").replace(")", "").replace(" ", "_").replace("+", "_")
        with progress(n * len(build["categories"]), f"eval {name}", "episode") as bar:
            result = run_lerobot_eval(
                name, [*policy_args, "--policy.device=cpu"], env, n, here / slug, policy_log=logged,
                log_file=child_output(), progress=bar.set,
            )  # fmt: skip
        print(f"  {name:<36} {result.success:6.1%} of {result.n_episodes} episodes ({result.seconds:.0f} s)")
        if logged:
            result.extra["expert"] = expert
            print(f"    expert calls per episode: {result.extra['expert_calls_per_episode']} "
                  f"{result.extra['expert_calls_per_episode_by_expert']}; detection after failures: "
                  f"{result.extra['detection_after_failures']}; "
                  f"ms per decision: {result.extra['ms_per_decision']}")  # fmt: skip
        results.append(result)
    table = format_table(results)
    (here / "table.txt").write_text(table + "\n")
    echo(table)
    out: dict[str, Any] = {r.name: r.summary() for r in results}
    slow = [r for r in results if "policy_log" in r.extra]
    if slow:
        out["fast_slow_env_log"] = str(slow[0].env_log)
        out["fast_slow_policy_log"] = slow[0].extra["policy_log"]
        out["image_size"] = size
    return out
