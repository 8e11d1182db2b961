"""The real CLIs from the installed venv, with no extra flags."""

import subprocess

import pytest

from tests.conftest import venv_command

pytestmark = pytest.mark.slow


def run(cmd: list[str], timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def test_lerobot_train_help_lists_scvla_options():
    out = run([venv_command("lerobot-train"), "--policy.type=scvla", "--help"])
    assert out.returncode == 0, out.stderr[-2000:]
    assert "SCVLAConfig" in out.stdout
    for flag in ("--policy.slow.max_corrections", "--policy.image_size", "--policy.front_key"):
        assert flag in out.stdout


def test_lerobot_eval_help_lists_env_options():
    out = run([venv_command("lerobot-eval"), "--env.type=sapien_articulated", "--help"])
    assert out.returncode == 0, out.stderr[-2000:]
    for flag in ("--env.task", "--env.split", "--env.assets", "--env.seed", "--env.max_attempts"):
        assert flag in out.stdout


def test_doctor_reports_render_device_and_plugin(render_device):
    out = run([venv_command("scvla-doctor")])
    assert out.returncode == 0, out.stdout + out.stderr[-2000:]
    assert "[ok  ] plugin       lerobot_policy_scvla discovered" in out.stdout
    assert "[ok  ] render" in out.stdout
    assert "[ok  ] video        " in out.stdout and "AV1 ok, H.264 ok, HEVC ok" in out.stdout
    assert "all required checks passed" in out.stdout


def test_doctor_fails_with_fix_lines_when_rendering_is_impossible(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HOME": str(tmp_path), "VK_ICD_FILENAMES": str(tmp_path / "none.json")}
    out = subprocess.run([venv_command("scvla-doctor")], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 1
    assert "[FAIL] render" in out.stdout and "fix: Install the software Vulkan driver" in out.stdout
