"""The floor under every object: placement, its own random stream, the same physics in world and labels."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.pose import world_to_camera
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.floor import FLOOR_GAP, lowest_point
from lerobot_scvla.sim.geometry import NO_LINK
from lerobot_scvla.sim.spec import make_scene_spec

from .conftest import CATEGORIES


@pytest.mark.parametrize("category", CATEGORIES)
def test_floor_lies_just_below_the_object_over_its_whole_motion(category):
    spec = make_scene_spec(SceneKey(category, "test", 0, 0))
    assert spec.floor.height == pytest.approx(lowest_point(spec.obj) - FLOOR_GAP)
    lowest = np.inf
    for i, part in enumerate(spec.obj.parts):
        for q in (0.0, part.joint.limit / 2, part.joint.limit):
            rot, t = spec.part_pose_world(i, q)
            for prim in part.shapes:
                lo, hi = prim.aabb()
                corners = np.array(
                    [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
                )
                lowest = min(lowest, float((corners @ rot.T + t)[:, 2].min()))
    lowest = min(lowest, spec.obj.bounds()[0][2])
    assert spec.floor.height < lowest


def test_floor_has_its_own_stream_so_the_view_draws_are_unchanged():
    """The floor's tone comes from ``action_rng("floor")``: camera, yaw and lighting are the view stream's."""
    key = SceneKey("StorageFurniture", "test", 0, 3)
    spec = make_scene_spec(key)
    rng = key.view_rng()
    assert spec.yaw == pytest.approx(float(rng.uniform(-np.pi, np.pi)))
    tones = {make_scene_spec(SceneKey("StorageFurniture", "test", 0, i)).floor.colour for i in range(8)}
    assert len(tones) == 8 and all(0.0 <= c <= 1.0 for t in tones for c in t)


def test_a_pose_on_the_floor_touches_nothing_in_world_and_labels(physics_world):
    spec = physics_world.load(SceneKey("StorageFurniture", "test", 0, 0))
    p_world = np.array([2.5, 0.0, spec.floor.height])  # beside the object, on the floor
    pose_world = np.concatenate([p_world, [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])  # pressing down onto it
    pose_cam = world_to_camera(pose_world, spec.camera.extrinsics)
    result = physics_world.execute(pose_cam)
    label = labels.label_pose(spec, pose_cam)
    assert result.touched == NO_LINK and not result.sealed and not result.success
    np.testing.assert_allclose(result.contact_world, p_world, atol=1e-3)
    assert label.position_error and label.touched == NO_LINK and not label.sealed
    np.testing.assert_allclose(label.contact_world, p_world, atol=1e-6)


def test_scene_raycast_meets_the_slab_from_above_and_below():
    spec = make_scene_spec(SceneKey("Microwave", "test", 0, 0))
    h = spec.floor.height
    origins = np.array([[5.0, 5.0, h + 2.0], [5.0, 5.0, h - 2.0], [5.0, 5.0, h + 2.0], [500.0, 0.0, h + 1.0]])
    dirs = np.array([[0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]])
    hits = labels.scene_raycast(spec, origins, dirs)
    assert hits.distance[0] == pytest.approx(2.0) and hits.normal[0, 2] == 1.0
    assert 1.9 < hits.distance[1] < 2.0 and hits.normal[1, 2] == -1.0  # the slab's underside
    assert np.isinf(hits.distance[2]) and np.isinf(hits.distance[3])  # away from it, and past its edge
    assert (hits.link == NO_LINK).all()
