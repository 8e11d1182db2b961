"""The CPL round loop: rollouts → corrected samples → buffer → fine-tune (LeRobot's loop) → checkpoint → eval.

``<output_dir>`` holds::

    run.json                        the run's flags (a rerun with other flags is an error unless --overwrite)
    buffer/                         the samples (lerobot_scvla.cpl.buffer)
    checkpoints/round_000/          the base, prepared for CPL (adapters train; EMA initialized at the base)
    checkpoints/round_003/          the checkpoint a fine-tune in round 3 made (installed by a rename)
    rounds/round_003/               round 3's rollouts, evaluations, training set and lerobot-train run
    rounds/round_003/round.json     the round's marker: written last, when everything of the round is done
    rounds.json                     every finished round's figures (rewritten after each round)

Round r: (1) fast + slow rollouts with the current checkpoint on the CPL scenes (skipped when round r's shard
is already in the buffer); (2) its successful corrections become a shard of the buffer; (3) when the samples
since the last fine-tune reach K, ``lerobot-train --policy.path=<current>`` on the buffer (base statistics
written into it; fast prompt only; adapters only) and the new checkpoint is installed; fewer carry over;
(4) the fast system of the (new) current checkpoint is evaluated on Test, Test B and the training scenes;
(5) the marker. A killed run resumes at the first round without a marker and reuses what of it is complete.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import Any

from lerobot_scvla.cpl.buffer import SampleBuffer
from lerobot_scvla.cpl.checkpoints import (
    blend_checkpoint,
    install_checkpoint,
    normalizer_stats,
    prepare_base_checkpoint,
    same_stats,
)
from lerobot_scvla.cpl.configuration_cpl import CPLConfig
from lerobot_scvla.cpl.ewc_state import EWC_FILE, write_ewc_state
from lerobot_scvla.cpl.report import format_rounds, write_results
from lerobot_scvla.cpl.rollouts import (
    EvalFn,
    RolloutFn,
    lerobot_eval_fast,
    lerobot_eval_rollout,
)
from lerobot_scvla.cpl.samples import corrected_from_logs
from lerobot_scvla.dataset_io import write_json_atomic
from lerobot_scvla.eval_runner import EnvFlags

RUN_FILE = "run.json"
ROUND_MARKER = "round.json"
FAST_ONLY_FAMILIES = (
    "--policy.cofinetune.fast_weight=1.0",
    "--policy.cofinetune.detect_weight=0.0",
    "--policy.cofinetune.cause_weight=0.0",
    "--policy.cofinetune.correct_weight=0.0",
)


def round_dir(output_dir: Path, r: int) -> Path:
    """``<output_dir>/rounds/round_003``."""
    return output_dir / "rounds" / f"round_{r:03d}"


def checkpoint_dir(output_dir: Path, r: int) -> Path:
    """``<output_dir>/checkpoints/round_003``."""
    return output_dir / "checkpoints" / f"round_{r:03d}"


def _open_run(cfg: CPLConfig, out: Path) -> None:
    params = cfg.run_params()
    path = out / RUN_FILE
    if path.is_file():
        old = json.loads(path.read_text())
        if old != json.loads(json.dumps(params)):
            if not cfg.overwrite:
                changed = sorted(k for k in set(old) | set(params) if old.get(k) != params.get(k))
                raise FileExistsError(
                    f"{out} holds a CPL run with other flags ({', '.join(changed)} differ). Rerun it with "
                    "the same flags to resume it (only --rounds may grow), pick another --output_dir, or "
                    "pass --overwrite=true to discard it."
                )
            shutil.rmtree(out)
    out.mkdir(parents=True, exist_ok=True)
    write_json_atomic(path, params)


def _cached(path: Path, compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The JSON at ``path``, else ``compute()`` written there atomically."""
    if path.is_file():
        return json.loads(path.read_text())
    data = compute()
    write_json_atomic(path, data)
    return data


def rollout_policy_args(cfg: CPLConfig) -> list[str]:
    """The ``--policy.*`` flags of the fast + slow rollouts."""
    args = [f"--policy.slow.max_corrections={cfg.max_corrections}"]
    if cfg.expert:
        args.append(f"--policy.experts.name={cfg.expert}")
    if cfg.expert_path:
        args.append(f"--policy.experts.path={cfg.expert_path}")
    if cfg.correct_with:
        args.append(f"--policy.ablations.correct_with={cfg.correct_with}")
    return [*args, *cfg.rollout_policy_args]


def train_args(cfg: CPLConfig, reference: Path | None = None, ewc_state: Path | None = None) -> list[str]:
    """The extra ``lerobot-train`` flags of a fine-tune: fast prompt only, adapters only, the EMA, the LR.

    ``method=lwf`` adds the distillation towards ``reference`` (the round-0 checkpoint); ``method=ewc`` the
    penalty of ``ewc_state``.
    """
    regularizer: list[str] = []
    if cfg.method == "ewc":
        if ewc_state is None:
            raise ValueError("method=ewc needs the EWC state file.")
        regularizer = [
            f"--policy.cofinetune.ewc_weight={cfg.ewc_weight}",
            f"--policy.cofinetune.ewc_state={ewc_state}",
        ]
    if cfg.method == "lwf":
        if reference is None:
            raise ValueError("method=lwf needs the reference checkpoint (round 0).")
        regularizer = [
            f"--policy.cofinetune.lwf_weight={cfg.lwf_weight}",
            f"--policy.cofinetune.lwf_reference={reference}",
        ]
    return [
        *regularizer,
        *FAST_ONLY_FAMILIES,
        "--policy.adapters.finetune_mode=adapters",
        f"--policy.adapters.ema_decay={cfg.ema_decay if cfg.use_ema else 0.0}",
        f"--policy.optimizer_lr={cfg.lr}",
        f"--policy.scheduler_warmup_steps={cfg.warmup_steps}",
        f"--policy.scheduler_decay_steps={cfg.steps_per_update}",
        f"--policy.scheduler_decay_lr={cfg.lr * 0.1}",
    ]


def run_cpl(
    cfg: CPLConfig,
    rollout: RolloutFn | None = None,
    evaluate: EvalFn | None = None,
    echo: Callable[[str], None] = print,
) -> dict[str, Any]:
    """Runs (or resumes) CPL and returns its results (also in ``<output_dir>/rounds.json``).

    Args:
        cfg: the flags.
        rollout: the fast + slow rollout (default: :func:`lerobot_scvla.cpl.rollouts.lerobot_eval_rollout`).
        evaluate: the fast evaluation (default: :func:`lerobot_scvla.cpl.rollouts.lerobot_eval_fast`).
        echo: where progress lines and the table go.

    Returns:
        ``{"config": ..., "rounds": [round 0 (the base), round 1, ...], "table": str}``.
    """
    from lerobot_scvla.policy.train import run_train, train_command
    from lerobot_scvla.sim.world import get_world

    cfg.validate_paths()
    timeout = cfg.timeout_s or None
    rollout = rollout or lerobot_eval_rollout(rollout_policy_args(cfg), cfg.policy.device, timeout)
    evaluate = evaluate or lerobot_eval_fast(cfg.policy.device, timeout)
    out = Path(cfg.output_dir).expanduser()
    _open_run(cfg, out)
    base = Path(cfg.policy.path).expanduser()
    image_size = cfg.scenes.image_size or int(json.loads((base / "config.json").read_text())["image_size"])
    buffer = SampleBuffer(out / "buffer", image_size, cfg.scenes.assets, params=cfg.run_params())
    stats = normalizer_stats(base)
    sc = cfg.scenes
    test = EnvFlags(task=sc.task, split="test", seed=sc.seed, max_attempts=1, image_size=image_size,
                    assets=sc.assets)  # fmt: skip
    slow_env = replace(test, max_attempts=cfg.max_corrections + 1)
    test_b = replace(test, split="test_b")
    train_env = replace(test, task=sc.train_task, split="train")

    def evaluate_all(ckpt: Path, rdir: Path) -> dict[str, Any]:
        figures = {
            "test": _cached(
                rdir / "eval_test.json",
                lambda: evaluate(ckpt, test, sc.per_category, rdir / "eval_test", sc.first_index),
            )
        }
        if sc.test_b:
            figures["test_b"] = _cached(
                rdir / "eval_test_b.json",
                lambda: evaluate(ckpt, test_b, sc.per_category, rdir / "eval_test_b", sc.first_index),
            )
        if sc.train_per_category > 0:
            figures["train"] = _cached(
                rdir / "eval_train.json",
                lambda: evaluate(ckpt, train_env, sc.train_per_category, rdir / "eval_train", 0),
            )
        return figures

    rows: list[dict[str, Any]] = []
    ckpt0 = checkpoint_dir(out, 0)

    def ewc_state(ckpt: Path) -> Path | None:
        """``method=ewc``: the Fisher file of the round-0 model (estimated once; a rerun reuses it)."""
        if cfg.method != "ewc":
            return None
        path = out / EWC_FILE
        if not path.is_file():
            figures = write_ewc_state(ckpt, cfg.replay_dataset, path, cfg.ewc_batches, cfg.batch_size)
            echo(f"CPL: EWC Fisher of round 0 on {figures['batches']} batches of {cfg.replay_dataset}")
        return path

    rdir0 = round_dir(out, 0)
    marker0 = rdir0 / ROUND_MARKER
    if marker0.is_file():
        rows.append(json.loads(marker0.read_text()))
    else:
        t0 = time.perf_counter()
        if not ckpt0.is_dir():
            prepare_base_checkpoint(base, ckpt0, cfg.use_ema, cfg.ema_decay)
        rdir0.mkdir(parents=True, exist_ok=True)
        ev0 = evaluate_all(ckpt0, rdir0)
        row0 = {"round": 0, "checkpoint": str(ckpt0), "updated": False, "trained_through": 0,
                "samples_gained": 0, "buffer_samples": 0, "carried_over": 0, "eval": ev0,
                "seconds": round(time.perf_counter() - t0, 1)}  # fmt: skip
        write_json_atomic(marker0, row0)
        rows.append(row0)
    echo(f"CPL round 0 (base): fast Test {_pct(rows[0]['eval']['test']['success'])}")

    for r in range(1, cfg.rounds + 1):
        rdir = round_dir(out, r)
        marker = rdir / ROUND_MARKER
        if marker.is_file():
            rows.append(json.loads(marker.read_text()))
            continue
        t0 = time.perf_counter()
        prev = rows[-1]
        current = Path(prev["checkpoint"])
        rdir.mkdir(parents=True, exist_ok=True)
        timings: dict[str, float] = {}
        # (1)-(2) rollouts and their corrected samples, as one shard of the buffer
        if not buffer.has_round(r):
            ts = time.perf_counter()
            for stale in rdir.glob("rollout*"):
                shutil.rmtree(stale, ignore_errors=True) if stale.is_dir() else stale.unlink()
            res = rollout(current, slow_env, sc.per_category, rdir / "rollout", sc.first_index)
            samples = corrected_from_logs(res.env_log, res.policy_log, r)
            timings["rollout_s"] = round(time.perf_counter() - ts, 1)
            ts = time.perf_counter()
            world = get_world(render=True, image_size=image_size)
            buffer.add_round(r, samples, world, info={**res.figures, "timings": timings})
            timings["buffer_s"] = round(time.perf_counter() - ts, 1)
        info = buffer.round_info(r)
        gained = buffer.count([r])
        through = int(prev["trained_through"])
        pending_rounds = [q for q in buffer.rounds() if through < q <= r]
        pending = buffer.count(pending_rounds)
        ckpt = checkpoint_dir(out, r)
        updated = pending >= cfg.samples_per_update
        train_figures: dict[str, Any] = {}
        if updated:
            train_rounds = [q for q in buffer.rounds() if q <= r] if cfg.train_on == "all" else pending_rounds
            if not ckpt.is_dir():
                ts = time.perf_counter()
                train_set = buffer.build_training_set(
                    rdir / "train_set", train_rounds, stats,
                    replay=Path(cfg.replay_dataset) if cfg.replay_dataset else None,
                    replay_fraction=cfg.effective_replay_fraction, seed=r,
                )  # fmt: skip
                for stale in rdir.glob("train-*"):  # a killed run's lerobot-train folder
                    shutil.rmtree(stale, ignore_errors=True)
                run_dir = rdir / f"train-{os.getpid()}"
                cmd = train_command(
                    train_set, "local/scvla_cpl_buffer", run_dir, cfg.steps_per_update, cfg.batch_size,
                    policy_path=current, device=cfg.policy.device,
                    extra_args=train_args(cfg, ckpt0, ewc_state(ckpt0)),
                )  # fmt: skip
                result = run_train(cmd, run_dir, timeout=timeout)
                if cfg.update_blend is not None:
                    blend_checkpoint(current, result.checkpoint, cfg.update_blend)
                kept = normalizer_stats(result.checkpoint)
                if not same_stats(kept, stats, "action"):
                    raise RuntimeError(
                        f"The fine-tune in {run_dir} changed the action statistics: CPL must keep the base's."
                    )
                install_checkpoint(result.checkpoint, ckpt)
                train_figures = {"first_loss": result.first_loss, "last_loss": result.last_loss,
                                 "seconds": round(time.perf_counter() - ts, 1)}  # fmt: skip
                write_json_atomic(rdir / "train.json", train_figures)
                shutil.rmtree(run_dir, ignore_errors=True)
                shutil.rmtree(rdir / "train_set", ignore_errors=True)
            else:
                train_figures = _cached(rdir / "train.json", dict)
            current, through = ckpt, r
        ts = time.perf_counter()
        ev = evaluate_all(current, rdir) if updated else prev["eval"]
        timings["eval_s"] = round(time.perf_counter() - ts, 1)
        row = {
            "round": r,
            "checkpoint": str(current),
            "updated": updated,
            "trained_through": through,
            "train_samples": buffer.count([q for q in buffer.rounds() if q <= r]) if updated else 0,
            "samples_gained": gained,
            "corrections_unverified": int(buffer.manifest.shards[r].stats.get("unverified", 0)),
            "buffer_samples": buffer.count([q for q in buffer.rounds() if q <= r]),
            "carried_over": 0 if updated else pending,
            "rollout": {k: v for k, v in info.items() if k != "timings"},
            "train": train_figures,
            "eval": ev,
            "timings": {**info.get("timings", {}), **timings},
            "seconds": round(time.perf_counter() - t0, 1),
        }
        write_json_atomic(marker, row)
        rows.append(row)
        note = "fine-tuned" if updated else f"{pending} < K={cfg.samples_per_update} samples carried over"
        echo(f"CPL round {r}: {gained} corrected samples gained, {note}; "
             f"fast Test {_pct(ev['test']['success'])}")  # fmt: skip
    results = {"config": cfg.run_params(), "rounds": rows[: cfg.rounds + 1]}
    results["table"] = format_rounds(results["rounds"])
    write_results(out / "rounds.json", results)
    if cfg.results_file:
        write_results(Path(cfg.results_file), results)
    if cfg.plot:
        from lerobot_scvla.cpl.compare import compare_runs, plot_comparison

        echo(f"CPL: plot in {plot_comparison(compare_runs([str(out)]), cfg.plot)}")
    echo(results["table"])
    return results


def _pct(value: float | None) -> str:
    return "-" if value is None else f"{value:.1%}"
