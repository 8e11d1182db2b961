"""The main job's stage machinery, and its render stage end to end."""

import json
import subprocess

import pytest

from lerobot_scvla.pipeline.stage import RunContext, registered_stages, run_stages
from tests.conftest import venv_command


def test_stages_are_registered_in_order():
    names = [s.name for s in registered_stages()]
    assert names[:2] == ["doctor", "render"]


def test_unknown_stage_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="Unknown stage"):
        run_stages(object(), ["nope"], RunContext(tmp_path))


@pytest.mark.slow
def test_demo_runs_doctor_and_render(tmp_path, render_device):
    out = subprocess.run(
        [venv_command("scvla-demo"), f"--output_dir={tmp_path}", "--render.image_size=96"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) >= {"doctor", "render"}
    png = tmp_path / "render" / "scene.png"
    from PIL import Image

    assert Image.open(png).size == (192, 96)
    assert summary["render"]["rgb_std"] > 5
