"""Shared fixtures. Tests build their own small data; none needs the Hub or a GPU."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
os.environ.setdefault("WANDB_MODE", "disabled")


def venv_command(name: str) -> str:
    """The path of a console script installed beside this Python (the venv's ``bin``)."""
    path = VENV_BIN / name
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if not found:
        pytest.fail(f"{name} is not installed in {VENV_BIN}: run `make setup`.")
    return found


@pytest.fixture(scope="session")
def render_device() -> str:
    """Fails (with the fix) unless SAPIEN can render in this process's environment."""
    from lerobot_scvla.render.device import SETUP_HINT, probe_render_device

    if not os.environ.get("VK_ICD_FILENAMES") and not Path("/usr/share/vulkan/icd.d").is_dir():
        from lerobot_scvla.render.device import vulkan_env_file

        if vulkan_env_file().is_file():
            pytest.fail(f"The lavapipe exports are not applied to this process. {SETUP_HINT}")
    probe = probe_render_device()
    if not probe.ok:
        pytest.fail(f"No render device: {probe.error}. {SETUP_HINT}")
    return probe.device
