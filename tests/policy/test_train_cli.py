"""The real ``lerobot-train`` on a synthetic SC-VLA dataset: it trains, the loss falls, it reloads."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest
import torch

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.policy.train import LAST_CHECKPOINT, offline_env, parse_train_log, train_tiny
from tests.conftest import REPO, venv_command
from tests.policy.conftest import REPO_ID, env_observation


def _run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, env=offline_env(), cwd=REPO, timeout=900)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]
    return log


@pytest.mark.slow
def test_lerobot_train_trains_and_the_checkpoint_reloads(synthetic_root, dataset, tmp_path):
    out = tmp_path / "run"
    log = _run(
        [
            venv_command("lerobot-train"),
            "--policy.type=scvla",
            f"--dataset.repo_id={REPO_ID}",
            f"--dataset.root={synthetic_root}",
            "--policy.push_to_hub=false",
            "--steps=30",
            "--batch_size=4",
            "--policy.device=cpu",
            "--dataset.depth_output_unit=m",
            f"--output_dir={out}",
            "--num_workers=0",
            "--wandb.enable=false",
            "--log_freq=5",
        ]
    )
    rows = parse_train_log(log)
    assert len(rows) == 6
    assert rows[-1]["loss"] < rows[0]["loss"] - 0.5, [r["loss"] for r in rows]
    ckpt = out / LAST_CHECKPOINT
    assert {"config.json", "model.safetensors", "scvla_tokenizer.json", "policy_preprocessor.json"} <= {
        p.name for p in ckpt.iterdir()
    }

    # Fine-tune from the checkpoint with --policy.path: it starts where the first run ended.
    second = train_tiny(synthetic_root, REPO_ID, tmp_path / "second", steps=5, batch_size=4, policy_path=ckpt)
    assert second.first_loss < rows[0]["loss"]

    # Resume the first run (optimizer, scheduler and step restored).
    resumed = _run(
        [
            venv_command("lerobot-train"),
            f"--config_path={ckpt / 'train_config.json'}",
            "--resume=true",
            "--steps=35",
            "--log_freq=5",
        ]
    )
    assert [r["step"] for r in parse_train_log(resumed)] == [35]

    # And from code, with LeRobot's own loaders.
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    policy = SCVLAPolicy.from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    action = post(policy.select_action(pre(env_observation(dataset, [0, 1], attempt=0))))
    assert action.shape == (2, 9) and torch.isfinite(action).all()
    assert not np.any(pose_lib.is_stop(action.numpy()))
