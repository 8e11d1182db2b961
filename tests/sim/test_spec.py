"""Scene specs follow the protocol, are pure functions of the scene key, and Test B changes only the view."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.objects import shape_ids
from lerobot_scvla.sim.spec import make_scene_spec

from .conftest import CATEGORIES


def _same(a, b) -> bool:
    return (
        a.obj.shape_id == b.obj.shape_id
        and a.target == b.target
        and a.qpos == b.qpos
        and a.yaw == b.yaw
        and np.array_equal(a.camera.extrinsics, b.camera.extrinsics)
        and a.lighting == b.lighting
    )


@pytest.mark.parametrize("category", CATEGORIES)
def test_protocol(category):
    for i in range(15):
        spec = make_scene_spec(SceneKey(category, "test", 0, i))
        assert spec.obj.shape_id in shape_ids(category, "test")
        part = spec.target_part
        assert 0.0 <= spec.qpos[spec.target] <= part.joint.limit / 2 + 1e-12
        assert all(q == 0.0 for k, q in enumerate(spec.qpos) if k != spec.target)
        cam = spec.camera
        dist = np.linalg.norm(cam.position)
        assert 4.5 <= dist <= 5.5
        rel = spec.object_rotation.T @ cam.position  # in the object frame: front is +x
        elevation = np.degrees(np.arcsin(rel[2] / dist))
        azimuth = np.degrees(np.arctan2(rel[1], rel[0]))
        assert 30 <= elevation <= 60 and -45 <= azimuth <= 45
        np.testing.assert_allclose(cam.rotation[2], -cam.position / dist, atol=1e-9)  # faces the centre
        np.testing.assert_allclose(cam.rotation @ cam.rotation.T, np.eye(3), atol=1e-9)
        assert cam.rotation[1] @ [0, 0, 1] < 0  # image y points down
        assert spec.task == part.task


def test_deterministic_and_seeded():
    key = SceneKey("StorageFurniture", "train", 3, 11)
    assert _same(make_scene_spec(key), make_scene_spec(key))
    assert not _same(make_scene_spec(key), make_scene_spec(SceneKey("StorageFurniture", "train", 4, 11)))
    assert not _same(make_scene_spec(key), make_scene_spec(SceneKey("StorageFurniture", "train", 3, 12)))


@pytest.mark.parametrize("category", CATEGORIES)
def test_test_b_shares_shape_and_start_but_not_view(category):
    for i in range(5):
        a = make_scene_spec(SceneKey(category, "test", 0, i))
        b = make_scene_spec(SceneKey(category, "test_b", 0, i))
        assert a.obj.shape_id == b.obj.shape_id and a.target == b.target and a.qpos == b.qpos
        assert a.yaw != b.yaw
        assert not np.allclose(a.camera.extrinsics, b.camera.extrinsics)
        # The relative robot-object pose changes: the camera sees the object from another place.
        rel_a = a.object_rotation.T @ a.camera.position
        rel_b = b.object_rotation.T @ b.camera.position
        assert not np.allclose(rel_a, rel_b)


def test_image_size_only_changes_intrinsics():
    key = SceneKey("Laptop", "test", 0, 2)
    a, b = make_scene_spec(key, 224), make_scene_spec(key, (320, 240))
    np.testing.assert_allclose(a.camera.extrinsics, b.camera.extrinsics)
    assert b.camera.intrinsics[0, 2] == 160 and b.camera.intrinsics[1, 2] == 120
    assert a.camera.intrinsics[0, 0] == pytest.approx(112 / np.tan(np.radians(17.5)))
