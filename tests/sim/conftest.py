"""Fixtures of the simulation tests: one physics-only world per test session (SAPIEN Scenes are reused)."""

from __future__ import annotations

import pytest

from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES

CATEGORIES = list(PROCEDURAL_CATEGORIES)


@pytest.fixture(autouse=True, scope="session")
def _partnet_cache(tmp_path_factory):
    """The PartNet-Mobility loader caches into a fresh folder, never the user's cache."""
    from lerobot_scvla.sim.partnet.cache import PARTNET_CACHE_ENV

    mp = pytest.MonkeyPatch()
    mp.setenv(PARTNET_CACHE_ENV, str(tmp_path_factory.mktemp("partnet_cache")))
    yield
    mp.undo()


@pytest.fixture(scope="session")
def physics_world():
    """The process-wide physics-only :class:`SapienWorld` (no render device needed)."""
    from lerobot_scvla.sim.world import get_world

    return get_world(render=False)
