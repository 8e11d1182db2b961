"""LeRobot's ACT trains a few steps on a built dataset with the config we ship."""

import json
import subprocess

import pytest

from tests.conftest import REPO, venv_command

pytestmark = [pytest.mark.slow, pytest.mark.render]

CONFIG = REPO / "policy_configs" / "act_scvla.json"


def test_act_config_is_rgb_only_and_offline():
    policy = json.loads(CONFIG.read_text())["policy"]
    assert policy["type"] == "act" and policy["chunk_size"] == 1 and policy["n_action_steps"] == 1
    assert policy["pretrained_backbone_weights"] is None
    assert list(policy["input_features"]) == ["observation.images.front"]
    assert policy["output_features"]["action"]["shape"] == [9]


def test_lerobot_train_runs_act_on_a_built_dataset(tiny_act_dataset, tmp_path):
    from lerobot_scvla.render.device import render_env

    out_dir = tmp_path / "act"
    cmd = [
        venv_command("lerobot-train"),
        f"--config_path={CONFIG}",
        f"--dataset.repo_id={tiny_act_dataset.repo_id}",
        f"--dataset.root={tiny_act_dataset.root}",
        "--dataset.depth_output_unit=m",
        "--policy.device=cpu",
        "--policy.push_to_hub=false",
        "--wandb.enable=false",
        "--steps=3",
        "--batch_size=2",
        "--num_workers=0",
        "--log_freq=1",
        "--save_freq=3",
        f"--output_dir={out_dir}",
    ]
    out = subprocess.run(cmd, env=render_env(), capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, (out.stdout + out.stderr)[-4000:]
    assert "End of training" in out.stdout + out.stderr
    saved = json.loads((out_dir / "checkpoints" / "last" / "pretrained_model" / "config.json").read_text())
    assert list(saved["input_features"]) == ["observation.images.front"]
