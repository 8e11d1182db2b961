"""The physics-only world: loading, determinism, restore, the stop pose and the oracle's success."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.pose import STOP_POSE
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.oracle import oracle_pose

from .conftest import CATEGORIES

ORACLE_SCENES = 8


@pytest.mark.parametrize("category", CATEGORIES)
def test_oracle_succeeds_on_test_scenes(physics_world, category):
    """A small CI sample of examples/benchmark_sim.py's oracle measure (>= 90% per category)."""
    wins = 0
    for i in range(ORACLE_SCENES):
        spec = physics_world.load(SceneKey(category, "test", 0, i))
        result = physics_world.execute(oracle_pose(spec))
        wins += result.success
        if result.success:
            assert result.touched == spec.target and result.sealed
            assert result.displacement > 0.1
    assert wins >= 0.9 * ORACLE_SCENES


def test_load_sets_the_initial_state(physics_world):
    for i in range(3):
        spec = physics_world.load(SceneKey("StorageFurniture", "test", 0, i))
        np.testing.assert_allclose(physics_world.qpos, spec.qpos, atol=1e-6)
        for k, link in enumerate(physics_world.links[1:]):  # links sit at their joint pose, not at the root
            rot, t = spec.part_pose_world(k)
            np.testing.assert_allclose(link.entity_pose.p, t, atol=1e-5)


def test_deterministic_load_and_execute(physics_world):
    key = SceneKey("Refrigerator", "test", 0, 5)
    spec = physics_world.load(key)
    pose = oracle_pose(spec)
    first = physics_world.execute(pose)
    physics_world.load(SceneKey("Box", "test", 0, 0))  # something else in between
    again_spec = physics_world.load(key)
    assert again_spec.qpos == spec.qpos and again_spec.obj.shape_id == spec.obj.shape_id
    second = physics_world.execute(pose)
    third = physics_world.execute(pose)  # restores first
    assert first.success == second.success == third.success
    assert second.displacement == pytest.approx(first.displacement, abs=1e-4)
    assert third.displacement == pytest.approx(first.displacement, abs=1e-4)


def test_restore_and_stop(physics_world):
    spec = physics_world.load(SceneKey("Microwave", "test", 0, 2))
    result = physics_world.execute(oracle_pose(spec))
    assert result.success and not np.allclose(physics_world.qpos, spec.qpos)
    physics_world.restore()
    np.testing.assert_allclose(physics_world.qpos, spec.qpos, atol=1e-6)
    stop = physics_world.execute(STOP_POSE)
    assert stop.stopped and not stop.success and stop.displacement == 0.0
    np.testing.assert_allclose(physics_world.qpos, spec.qpos, atol=1e-6)


def test_test_b_has_same_object_and_start(physics_world):
    a = physics_world.load(SceneKey("Laptop", "test", 0, 4))
    qa = physics_world.qpos.copy()
    b = physics_world.load(SceneKey("Laptop", "test_b", 0, 4))
    np.testing.assert_allclose(physics_world.qpos, qa, atol=1e-6)
    assert a.obj.shape_id == b.obj.shape_id and a.target == b.target
    assert not np.allclose(a.camera.extrinsics, b.camera.extrinsics)


def test_physics_only_world_cannot_render(physics_world):
    with pytest.raises(RuntimeError, match="physics-only"):
        physics_world.render()
