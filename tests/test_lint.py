"""Style is part of the tests: ruff (line length 110, Google docstrings) over the whole repository."""

import subprocess

from tests.conftest import REPO, venv_command


def test_ruff_check_passes():
    out = subprocess.run([venv_command("ruff"), "check", str(REPO)], capture_output=True, text=True, cwd=REPO)
    assert out.returncode == 0, out.stdout[-4000:]
