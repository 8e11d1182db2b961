"""lerobot-eval on the sapien_articulated env reports the true success rate, batch size 2 included."""

import json
import subprocess

import pytest

from tests.conftest import venv_command

pytestmark = [pytest.mark.slow, pytest.mark.render]

BAD = [0.0, 0.0, 1.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0]
STOP = [0.0] * 9
# scene index -> attempts: o = oracle pose, b = a pose pulling away, s = stop. max_attempts = 2.
PLAN = {0: "o", 1: "bb", 2: "bo", 3: "s", 4: "b", 5: "o", 6: "bb", 7: "ob"}
TRUE_SUCCESS = [True, False, True, False, False, True, False, True]
# Attempts the env logs per scene: "b" alone runs out after one pose, so the replay policy then stops (2).
EXPECTED_ATTEMPTS = {0: 1, 1: 2, 2: 2, 3: 1, 4: 2, 5: 1, 6: 2, 7: 1}


@pytest.fixture(scope="module")
def poses_file(tmp_path_factory):
    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.oracle import oracle_pose
    from lerobot_scvla.sim.world import get_world

    world = get_world(render=False, image_size=64)
    out = {}
    for i, plan in PLAN.items():
        o = oracle_pose(world.load(SceneKey("Box", "test", 0, i))).tolist()
        out[i] = [{"o": o, "b": BAD, "s": STOP}[c] for c in plan]
    path = tmp_path_factory.mktemp("replay") / "poses.json"
    path.write_text(json.dumps(out))
    return path


def test_reported_success_equals_true_success_with_batch_size_2(poses_file, tmp_path, render_device):
    out_dir, log = tmp_path / "eval", tmp_path / "env.jsonl"
    cmd = [
        venv_command("lerobot-eval"),
        "--policy.type=scvla_replay",
        f"--policy.poses_file={poses_file}",
        "--policy.device=cpu",
        "--env.type=sapien_articulated",
        "--env.task=Box",
        "--env.max_attempts=2",
        "--env.image_size=64",
        f"--env.rollout_log={log}",
        f"--eval.n_episodes={len(PLAN)}",
        "--eval.batch_size=2",
        "--eval.use_async_envs=false",
        "--seed=0",
        f"--output_dir={out_dir}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-4000:]
    info = json.loads((out_dir / "eval_info.json").read_text())
    metrics = info["per_task"][0]["metrics"]
    assert info["per_task"][0]["task_group"] == "Box"
    assert metrics["successes"] == TRUE_SUCCESS
    assert info["per_group"]["Box"]["pc_success"] == pytest.approx(100 * sum(TRUE_SUCCESS) / len(PLAN))

    from lerobot_scvla.rollout_log import read_records

    got: dict[int, int] = {}
    for r in read_records(log):
        got[r.scene_index] = got.get(r.scene_index, 0) + 1
    assert got == EXPECTED_ATTEMPTS  # each attempt logged once: frozen sub-envs do no work
