"""The main job's stage machinery, and its render stage end to end."""

import json
import subprocess

import pytest

from lerobot_scvla.pipeline.stage import RunContext, registered_stages, run_stages
from tests.conftest import venv_command


def test_stages_are_registered_in_order():
    names = [s.name for s in registered_stages()]
    assert names[:3] == ["doctor", "render", "oracle"]


def test_unknown_stage_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="Unknown stage"):
        run_stages(object(), ["nope"], RunContext(tmp_path))


@pytest.mark.slow
def test_demo_runs_its_stages(tmp_path, render_device):
    from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES

    cmd = [
        venv_command("scvla-demo"),
        f"--output_dir={tmp_path}",
        "--render.image_size=64",
        "--oracle.scenes=3",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-3000:]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) >= {"doctor", "render", "oracle"}
    from PIL import Image

    n = len(PROCEDURAL_CATEGORIES)
    cols, rows = min(n, 6), -(-n // 6)
    assert Image.open(tmp_path / "render" / "scenes.png").size == (64 * cols, rows * (14 + 128))
    assert summary["render"]["min_rgb_std"] > 5
    assert summary["oracle"]["min_success"] >= 0.9
