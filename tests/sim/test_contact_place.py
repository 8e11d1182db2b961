"""Where a failed attempt touched: the place names and the signed distance to the region's edge."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.pose import world_to_camera
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim import contact_place as cp
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.geometry import BASE_LINK, posed_geometry, raycast
from lerobot_scvla.sim.oracle import oracle_pose, random_forward
from lerobot_scvla.sim.spec import make_scene_spec

SIZE = 64


def _spec_with_seen_region(category: str = "StorageFurniture"):
    for i in range(8):
        spec = make_scene_spec(SceneKey(category, "test", 0, i), SIZE)
        if labels.affordance_mask(spec).sum() >= 20:
            return spec
    raise AssertionError(f"no {category} test scene shows 20 region pixels")


def _camera_pose(spec, point_world, up_world, rng):
    pose = np.concatenate([point_world, up_world, random_forward(np.asarray(up_world)[None], rng)[0]])
    return world_to_camera(pose, spec.camera.extrinsics)


def test_region_contact_is_inside_the_seen_region():
    spec = _spec_with_seen_region()
    place = cp.contact_place(spec, oracle_pose(spec, np.random.default_rng(0)))
    assert place.place == cp.ON_REGION
    assert place.edge_px <= 0.0  # inside (or on) the seen region's pixels
    assert place.rotation_error_deg < 30.0


def test_body_contact_is_outside_the_region_and_rotation_is_measured():
    spec = _spec_with_seen_region()
    dirs, origin = spec.camera.pixel_rays()
    hits = raycast(posed_geometry(spec), origin, dirs.reshape(-1, 3))
    mask = labels.affordance_mask(spec).reshape(-1)
    body = np.flatnonzero(hits.link == BASE_LINK)
    far = body[np.argmax(np.linalg.norm(hits.point[body] - hits.point[mask].mean(0), axis=1))]
    rng = np.random.default_rng(1)
    pose = _camera_pose(spec, hits.point[far], -hits.normal[far], rng)
    place = cp.contact_place(spec, pose)
    assert place.place == cp.ON_BODY
    assert place.edge_px > 1.0
    expected = labels.label_pose(spec, pose).rotation_error_deg
    assert place.rotation_error_deg == pytest.approx(expected)


def test_nothing_touched_has_no_edge_inside_the_image_or_is_far():
    spec = _spec_with_seen_region("Box")
    rng = np.random.default_rng(0)
    pose = _camera_pose(spec, [0.0, 0.0, 3.0], [0.0, 0.0, 1.0], rng)  # above everything, pointing away
    place = cp.contact_place(spec, pose)
    assert place.place == cp.NOTHING
    assert np.isnan(place.edge_px) or place.edge_px > 0.0


def test_places_are_named_once():
    assert len(set(cp.PLACES)) == len(cp.PLACES) == 5
