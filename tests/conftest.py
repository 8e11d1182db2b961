"""Shared fixtures. Tests build their own small data; none needs the Hub or a GPU."""

from __future__ import annotations

import importlib.util
import os
import shutil
import sys
from pathlib import Path
from types import ModuleType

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


def load_example(name: str) -> ModuleType:
    """Imports ``examples/<name>.py`` as a module (the examples are scripts, not a package)."""
    spec = importlib.util.spec_from_file_location(name, REPO / "examples" / f"{name}.py")
    assert spec is not None and spec.loader is not None, f"examples/{name}.py is missing"
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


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


_EXIT_STATUS: list[int] = []


def pytest_sessionfinish(session: pytest.Session, exitstatus: int) -> None:
    _EXIT_STATUS.append(int(exitstatus))


@pytest.hookimpl(trylast=True)
def pytest_unconfigure(config: pytest.Config) -> None:
    """Ends the test process without the interpreter's teardown, with pytest's own exit status.

    SAPIEN's render objects (PartNet-Mobility textures loaded in this process by the builder tests) can be
    garbage-collected after its Vulkan context during interpreter shutdown, which segfaults *after* every
    test passed and turns ``make test``'s status into 139. Nothing is left to run at this point: pytest has
    printed its summary and written its reports.
    """
    if _EXIT_STATUS:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(_EXIT_STATUS[-1])
