"""The scripted oracle opens the 24 new categories' parts on test and Test B scenes (physics only)."""

from __future__ import annotations

import pytest

from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.oracle import oracle_pose

from .test_categories_generators import NEW

SCENES = 10


@pytest.mark.parametrize("category", NEW)
def test_oracle_opens_test_scenes(physics_world, category):
    wins = 0
    for split in ("test", "test_b"):
        for i in range(SCENES):
            spec = physics_world.load(SceneKey(category, split, 0, i))
            pose = oracle_pose(spec)
            label = labels.label_pose(spec, pose)
            assert not label.position_error and not label.rotation_error and label.sealed
            result = physics_world.execute(pose)
            wins += result.success
            if result.success:
                assert result.touched == spec.target and result.displacement > 0.1
    assert wins >= 0.9 * 2 * SCENES


@pytest.mark.parametrize("category", NEW)
def test_pull_on_the_static_body_or_away_from_the_part_fails(physics_world, category):
    """The reverse of the oracle's pose (pulling from behind the part's face) never opens it."""
    for i in range(3):
        spec = physics_world.load(SceneKey(category, "test", 0, i))
        pose = oracle_pose(spec)
        pose[3:6] *= -1.0
        assert not physics_world.execute(pose).success
