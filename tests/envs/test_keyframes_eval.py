"""lerobot-eval runs the scripted demonstrator (``scvla_demonstrator``) on every sapien_keyframes task.

One lerobot-eval call (one process, so one shader compilation per render world) over all five tasks, batch
size 2 (two render worlds, frozen finished sub-envs); every task must succeed on >= 95 % of its test scenes.
"""

import json
import subprocess

import pytest

from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES
from tests.conftest import venv_command

pytestmark = [pytest.mark.slow, pytest.mark.render]

EPISODES_PER_TASK = 4
MIN_SUCCESS = 95.0


def test_demonstrator_solves_every_task_through_lerobot_eval(tmp_path, render_device):
    out_dir = tmp_path / "eval"
    cmd = [
        venv_command("lerobot-eval"),
        "--policy.type=scvla_demonstrator",
        "--policy.device=cpu",
        "--env.type=sapien_keyframes",
        "--env.task=all",
        "--env.image_size=64",
        f"--eval.n_episodes={EPISODES_PER_TASK}",
        "--eval.batch_size=2",
        "--eval.use_async_envs=false",
        "--seed=0",
        f"--output_dir={out_dir}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    info = json.loads((out_dir / "eval_info.json").read_text())
    groups = info["per_group"]
    assert sorted(groups) == sorted(TASK_NAMES)
    for name in TASK_NAMES:
        assert groups[name]["n_episodes"] == EPISODES_PER_TASK, name
        assert groups[name]["pc_success"] >= MIN_SUCCESS, (name, groups[name]["pc_success"])
    seeds = {row["task_group"]: len(row["metrics"]["successes"]) for row in info["per_task"]}
    assert seeds == dict.fromkeys(TASK_NAMES, EPISODES_PER_TASK)
