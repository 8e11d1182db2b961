"""Stage ``train``: the default SC-VLA, the constant-pose baseline and LeRobot's ACT, with lerobot-train."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lerobot_scvla.pipeline.stage import RunContext, stage

ACT_CONFIG = Path(__file__).resolve().parents[3] / "policy_configs" / "act_scvla.json"
"""Our ACT config (RGB only, ``chunk_size=1``, no download), in the repository's ``policy_configs/``."""


@dataclass
class TrainStageConfig:
    """Flags of the train stage.

    Attributes:
        steps: SC-VLA optimizer steps (the default tiny backbone).
        batch_size: frames per step (all policies).
        constant_steps: steps of the constant-pose baseline (one 9-float parameter; converges fast).
        act_steps: steps of LeRobot's ACT on the same data (0 = skip ACT).
        scvla_args: more ``--policy.*`` flags for SC-VLA, e.g. ``["--policy.tiny.lm_layers=2"]``.
        baselines_on_relabelled: train the constant pose and ACT on the relabel stage's split too. Off by
            default: they read no expert feedback, and the relabelled failures' answers (the verified
            successes nearest the learned experts' candidates) are more scattered than the builder's, which
            cost ACT 13 points on the demo's scenes (docs/evaluation.md); on the build's split each
            baseline is at its strongest.
    """

    steps: int = 800
    batch_size: int = 8
    constant_steps: int = 150
    act_steps: int = 800
    scvla_args: list[str] | None = None
    baselines_on_relabelled: bool = False


def _act_command(root: str, repo_id: str, out: Path, steps: int, batch_size: int) -> list[str]:
    from lerobot_scvla.policy.train import lerobot_train_executable
    from lerobot_scvla.video_decoding import video_backend

    if not ACT_CONFIG.is_file():
        raise FileNotFoundError(
            f"{ACT_CONFIG} is missing: the ACT baseline's config ships in the repository's policy_configs/ "
            "(run the demo from a clone), or pass --train.act_steps=0."
        )
    return [
        lerobot_train_executable(), f"--config_path={ACT_CONFIG}", f"--dataset.repo_id={repo_id}",
        f"--dataset.root={root}", "--dataset.depth_output_unit=m",
        f"--dataset.video_backend={video_backend()}", "--policy.device=cpu", "--policy.push_to_hub=false",
        "--wandb.enable=false", f"--steps={steps}", f"--batch_size={batch_size}", "--num_workers=0",
        f"--log_freq={max(1, steps // 10)}", f"--save_freq={steps}", f"--output_dir={out}",
    ]  # fmt: skip


def _run(name: str, cmd: list[str], out: Path, steps: int) -> dict[str, Any]:
    import time

    from lerobot_scvla.pipeline.console import child_output, progress
    from lerobot_scvla.policy.train import run_train

    start = time.time()
    with progress(steps, f"train {name}", "step") as bar:
        result = run_train(cmd, out, check=False, log_file=child_output(), progress=bar.set)
    (out.parent / f"{name}_train.log").write_text(result.log)
    result.check()
    figures = {
        "checkpoint": str(result.checkpoint),
        "first_loss": round(result.first_loss, 4) if result.metrics else None,
        "last_loss": round(result.last_loss, 4) if result.metrics else None,
        "seconds": round(time.time() - start, 1),
    }
    print(f"  {name:<9} loss {figures['first_loss']} -> {figures['last_loss']} in {figures['seconds']} s; "
          f"{result.checkpoint}")  # fmt: skip
    return figures


def _headline(result: dict[str, Any], ctx: RunContext) -> str:
    runs = {name: r for name, r in result.items() if isinstance(r, dict)}
    if not runs:
        return "nothing trained (0 steps)"

    def g(v: float | None) -> str:
        return "?" if v is None else f"{v:.3g}"

    losses = ", ".join(f"{name} {g(r['first_loss'])} -> {g(r['last_loss'])}" for name, r in runs.items())
    return f"loss {losses}"


@stage("train", order=50, headline=_headline)
def run(cfg: TrainStageConfig, ctx: RunContext) -> dict[str, Any]:
    """Train SC-VLA (fast and slow prompts), the constant pose and ACT on the train split.

    SC-VLA's split is the relabel stage's when it ran (the test-time experts' candidates), else the build's;
    the baselines train on the build's (``baselines_on_relabelled``).
    """
    import shutil

    from lerobot_scvla.policy.train import train_command

    build = ctx.results.get("build")
    if not build:
        raise RuntimeError("The train stage needs the build stage's dataset: run --stages='[build,train]'.")
    relabelled = ctx.results.get("relabel") or {}
    data = relabelled if relabelled.get("train_root") else build
    root, repo_id = data["train_root"], data["train_repo_id"]
    base = data if cfg.baselines_on_relabelled else build
    base_root, base_repo_id = base["train_root"], base["train_repo_id"]
    note = " (relabelled by the cross-fitted experts)" if data is relabelled else ""
    print(f"  SC-VLA's data: {root}{note}; the baselines': {base_root}")
    here = ctx.stage_dir("train")
    out: dict[str, Any] = {"dataset_root": str(root), "baselines_dataset_root": str(base_root)}
    runs = [
        ("scvla", cfg.steps, lambda o: train_command(
            root, repo_id, o, cfg.steps, cfg.batch_size, extra_args=[
                f"--policy.image_size={build['image_size']}", *(cfg.scvla_args or [])])),
        ("constant", cfg.constant_steps, lambda o: train_command(
            base_root, base_repo_id, o, cfg.constant_steps, cfg.batch_size, policy_type="scvla_constant")),
        ("act", cfg.act_steps, lambda o: _act_command(
            base_root, base_repo_id, o, cfg.act_steps, cfg.batch_size)),
    ]  # fmt: skip
    for name, steps, make_cmd in runs:
        if steps <= 0:
            print(f"  {name:<9} skipped (0 steps)")
            continue
        target = here / name
        if target.exists():
            shutil.rmtree(target)
        out[name] = _run(name, make_cmd(target), target, steps)
    return out
