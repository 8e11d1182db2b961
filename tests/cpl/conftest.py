"""Fixtures of the CPL tests: a small untrained SC-VLA checkpoint (32 px)."""

from __future__ import annotations

from pathlib import Path

import pytest


@pytest.fixture(scope="session")
def cpl_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A small SC-VLA checkpoint with its processors (untrained: the scripted rollouts make the samples)."""
    from tests.cpl.scripted import make_base_checkpoint

    return make_base_checkpoint(tmp_path_factory.mktemp("cpl_base") / "base")
