"""Fixtures of the simulation tests: one physics-only world per test session (SAPIEN Scenes are reused)."""

from __future__ import annotations

import pytest

from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES

CATEGORIES = list(PROCEDURAL_CATEGORIES)


@pytest.fixture(scope="session")
def physics_world():
    """The process-wide physics-only :class:`SapienWorld` (no render device needed)."""
    from lerobot_scvla.sim.world import get_world

    return get_world(render=False)
