"""CPL end to end: ``scvla-cpl`` with lerobot-eval rollouts; a run SIGKILLed mid-round that resumes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from lerobot_scvla.cpl.checkpoints import checkpoint_ema, normalizer_stats, same_stats
from lerobot_scvla.policy.train import offline_env
from tests.conftest import REPO, venv_command
from tests.cpl.scripted import IMAGE_SIZE


def _flags(base: Path, out: Path) -> list[str]:
    return [
        f"--policy.path={base}", f"--output_dir={out}", "--rounds=2", "--samples_per_update=3",
        "--steps_per_update=3", "--batch_size=2", "--warmup_steps=1", "--scenes.task=Box",
        "--scenes.per_category=2", "--scenes.test_b=false", f"--scenes.image_size={IMAGE_SIZE}",
    ]  # fmt: skip


def _buffer(out: Path) -> list[tuple]:
    rows = []
    for shard in sorted((out / "buffer" / "shards").iterdir()):
        for s in json.loads((shard / "cpl_samples.json").read_text()):
            rows.append((s["round"], s["category"], s["scene_index"], s["attempt"], tuple(s["pose"])))
    return rows


@pytest.mark.slow
def test_scvla_cpl_runs_lerobot_eval_rollouts(cpl_base, tmp_path, render_device):
    out = tmp_path / "cli"
    cmd = [venv_command("scvla-cpl"), *_flags(cpl_base, out), "--rounds=1", "--scenes.per_category=1",
           "--max_corrections=1", "--expert=depth", "--correct_with=candidate",
           f"--plot={tmp_path / 'rounds.png'}"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=offline_env(), cwd=REPO, timeout=900)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-4000:]
    results = json.loads((out / "rounds.json").read_text())
    assert [r["round"] for r in results["rounds"]] == [0, 1]
    r1 = results["rounds"][1]
    assert r1["rollout"]["episodes"] == 1 and r1["eval"]["test"]["n_episodes"] == 1
    assert len(r1["eval"]["test"]["episodes"]) == 1  # kept for paired comparisons of rounds
    assert (tmp_path / "rounds.png").stat().st_size > 1000
    assert "expert_calls_per_episode" in r1["rollout"] and "carried" in results["table"]
    env_log = out / "rounds" / "round_001" / "rollout_env.jsonl"
    assert env_log.is_file() and (out / "rounds" / "round_001" / "rollout_policy.jsonl").is_file()


def _running(fragment: str) -> bool:
    """Whether a process whose command line contains ``fragment`` runs (read from /proc)."""
    for cmdline in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if fragment in cmdline.read_bytes().replace(b"\0", b" ").decode(errors="replace"):
                return True
        except OSError:
            continue
    return False


def _run_scripted(
    base: Path, out: Path, kill_when: str | None = None, extra: tuple[str, ...] = ()
) -> subprocess.CompletedProcess | None:
    cmd = [sys.executable, "-m", "tests.cpl.scripted", *_flags(base, out), *extra]
    proc = subprocess.Popen(
        cmd, cwd=REPO, env=offline_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        start_new_session=True,
    )  # fmt: skip
    if kill_when is None:
        stdout, _ = proc.communicate(timeout=900)
        assert proc.returncode == 0, stdout.decode()[-4000:]
        return None
    deadline = time.monotonic() + 900
    while not _running(str(out / kill_when)):
        assert proc.poll() is None, proc.stdout.read().decode()[-4000:]  # type: ignore[union-attr]
        assert time.monotonic() < deadline
        time.sleep(0.1)
    time.sleep(1.0)  # lerobot-train is still importing torch and LeRobot: well inside it
    os.killpg(proc.pid, signal.SIGKILL)  # the whole job: CPL and its lerobot-train child
    proc.wait()
    return None


@pytest.mark.slow
def test_sigkill_mid_round_then_rerun_matches_an_uninterrupted_run(cpl_base, tmp_path, render_device):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    _run_scripted(cpl_base, whole)
    _run_scripted(cpl_base, killed, kill_when="rounds/round_002/train-")  # a lerobot-train of round 2
    assert not (killed / "rounds" / "round_002" / "round.json").exists()
    assert not (killed / "checkpoints" / "round_002").exists()
    _run_scripted(cpl_base, killed)  # the same command again

    for out in (whole, killed):
        results = json.loads((out / "rounds.json").read_text())
        rows = results["rounds"]
        assert [r["round"] for r in rows] == [0, 1, 2]
        # 2 samples < K = 3 in round 1: carried over; round 2 fine-tunes on all 4.
        assert (rows[1]["updated"], rows[1]["carried_over"], rows[1]["samples_gained"]) == (False, 2, 2)
        assert (rows[2]["updated"], rows[2]["train_samples"], rows[2]["buffer_samples"]) == (True, 4, 4)
        assert rows[1]["checkpoint"] == str(out / "checkpoints" / "round_000")
        ckpt = out / "checkpoints" / "round_002"
        # The base's statistics survive lerobot-train (which would take the buffer's own)...
        assert same_stats(normalizer_stats(ckpt), normalizer_stats(cpl_base), "action")
        own = json.loads(
            (out / "buffer" / "shards" / "shard-00001" / "data" / "meta" / "stats.json").read_text()
        )
        assert own["action"]["max"] != normalizer_stats(cpl_base)["action"]["max"]
        # ... and the EMA started at the base and took one step per optimizer step of the fine-tune.
        assert checkpoint_ema(out / "checkpoints" / "round_000")["num_updates"] == 0
        assert checkpoint_ema(ckpt) == {"decay": 0.999, "initialized": True, "num_updates": 3}
        assert not list((out / "rounds" / "round_002").glob("train-*"))
    assert _buffer(killed) == _buffer(whole) and len(_buffer(whole)) == 4


@pytest.mark.slow
def test_per_update_ema_blends_each_fine_tune_with_the_weights_before_it(cpl_base, tmp_path, render_device):
    """``--ema_granularity=update``: round 2's weights are the halfway blend of round 0's and the fine-tune's.

    The same run with ``--method=finetune`` gives the fine-tune's own weights (lerobot-train is deterministic
    on the CPU with its seed).
    """
    import torch
    from safetensors.torch import load_file

    plain, blended = tmp_path / "finetune", tmp_path / "update"
    _run_scripted(cpl_base, plain, extra=("--method=finetune",))
    _run_scripted(cpl_base, blended, extra=("--ema_granularity=update", "--ema_update_decay=0.5"))
    before = load_file(str(plain / "checkpoints" / "round_000" / "model.safetensors"))
    tuned = load_file(str(plain / "checkpoints" / "round_002" / "model.safetensors"))
    mixed = load_file(str(blended / "checkpoints" / "round_002" / "model.safetensors"))
    assert checkpoint_ema(blended / "checkpoints" / "round_002")["decay"] == 0.0
    changed = [k for k in tuned if tuned[k].is_floating_point() and not torch.equal(tuned[k], before[k])]
    assert changed, "the fine-tune changed no weight"
    for name in tuned:
        expected = tuned[name]
        if name in changed:
            expected = torch.lerp(tuned[name].float(), before[name].float(), 0.5)
        torch.testing.assert_close(mixed[name].float(), expected.float(), rtol=0, atol=1e-6)


@pytest.mark.slow
def test_lwf_fine_tunes_with_the_round_0_model_as_its_reference(cpl_base, tmp_path, render_device):
    out = tmp_path / "lwf"
    _run_scripted(cpl_base, out, extra=("--method=lwf", "--lwf_weight=0.5"))
    ckpt = out / "checkpoints" / "round_002"
    config = json.loads((ckpt / "config.json").read_text())["cofinetune"]
    assert config["lwf_weight"] == 0.5 and config["lwf_reference"] == str(out / "checkpoints" / "round_000")
    assert checkpoint_ema(ckpt)["decay"] == 0.0
    rows = json.loads((out / "rounds.json").read_text())["rounds"]
    assert rows[2]["updated"] and rows[2]["train"]["last_loss"] is not None


@pytest.mark.slow
def test_ewc_estimates_the_fisher_once_and_fine_tunes_with_it(cpl_base, tmp_path, render_device):
    out = tmp_path / "ewc"
    original = cpl_base.with_name(cpl_base.name + "_data")  # the base's training data (tests/cpl/scripted.py)
    _run_scripted(cpl_base, out, extra=("--method=ewc", f"--replay_dataset={original}", "--ewc_batches=2"))
    state = out / "ewc_state.safetensors"
    assert state.is_file()
    config = json.loads((out / "checkpoints" / "round_002" / "config.json").read_text())["cofinetune"]
    assert config["ewc_weight"] == 1000.0 and config["ewc_state"] == str(state)
    rows = json.loads((out / "rounds.json").read_text())["rounds"]
    assert rows[2]["updated"] and rows[2]["train"]["last_loss"] is not None
