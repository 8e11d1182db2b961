"""Ground-truth labels: position / rotation error and failure cause, checked against the physics."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.pose import STOP_POSE, world_to_camera
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.schema import FailureCause
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.geometry import BASE_LINK, NO_LINK, posed_geometry, raycast
from lerobot_scvla.sim.oracle import oracle_pose, random_forward
from lerobot_scvla.sim.spec import make_scene_spec

from .conftest import CATEGORIES


def _pose_world(point, up, rng):
    return np.concatenate([point, up, random_forward(np.asarray(up)[None], rng)[0]])


def _base_points(spec, rng, n):
    """Visible points of the static body with their outward normals (from camera rays)."""
    dirs, origin = spec.camera.pixel_rays()
    hits = raycast(posed_geometry(spec), origin, dirs.reshape(-1, 3))
    idx = np.flatnonzero(hits.link == BASE_LINK)
    pick = rng.choice(idx, size=min(n, len(idx)), replace=False)
    return hits.point[pick], hits.normal[pick]


@pytest.mark.parametrize("category", CATEGORIES)
def test_contact_on_static_body_never_succeeds(physics_world, category):
    rng = np.random.default_rng(1)
    for i in range(3):
        spec = physics_world.load(SceneKey(category, "test", 0, i))
        pts, nrm = _base_points(spec, rng, 12)
        poses = [
            world_to_camera(_pose_world(p, -n, rng), spec.camera.extrinsics)
            for p, n in zip(pts, nrm, strict=True)
        ]
        batch = labels.label_poses(spec, np.stack(poses))
        on_base = np.flatnonzero(batch.touched == BASE_LINK)  # a part in front can take the contact instead
        assert len(on_base) >= 3
        for k in on_base[:6]:
            label, result = batch[k], physics_world.execute(poses[k])
            assert label.position_error and label.sealed
            assert result.touched == BASE_LINK and result.sealed and not result.success
            assert abs(result.displacement) < 1e-3
            assert label.cause(result.success) in (FailureCause.POSITION, FailureCause.BOTH)


@pytest.mark.parametrize("category", CATEGORIES)
def test_pose_45_degrees_off_the_normal_is_rotation(physics_world, category):
    rng = np.random.default_rng(2)
    for i in range(3):
        spec = physics_world.load(SceneKey(category, "test", 0, i))
        good = oracle_pose(spec, rng)
        n = spec.target_normal_camera()
        tilt = random_forward(n[None], rng)[0]
        up = np.cos(np.radians(45)) * -n + np.sin(np.radians(45)) * tilt
        pose = np.concatenate([good[:3], up, random_forward(up[None], rng)[0]])
        label = labels.label_pose(spec, pose)
        assert label.rotation_error and label.rotation_error_deg == pytest.approx(45.0, abs=1e-6)
        result = physics_world.execute(pose)
        assert not result.success
        if not label.position_error:  # the tilted approach still lands on the region
            assert label.cause(result.success) is FailureCause.ROTATION


@pytest.mark.parametrize("category", CATEGORIES)
def test_oracle_pose_has_no_error(category):
    for i in range(5):
        spec = make_scene_spec(SceneKey(category, "test", 0, i))
        label = labels.label_pose(spec, oracle_pose(spec))
        assert not label.position_error and not label.rotation_error and label.sealed
        assert label.touched == spec.target
        assert label.cause(False) is FailureCause.OTHER and label.cause(True) is FailureCause.NONE


def test_nothing_touched_is_position_error():
    spec = make_scene_spec(SceneKey("Box", "test", 0, 0))
    rng = np.random.default_rng(0)
    pose = world_to_camera(_pose_world([0.0, 0.0, 3.0], [0.0, 0.0, 1.0], rng), spec.camera.extrinsics)
    label = labels.label_pose(spec, pose)
    assert label.touched == NO_LINK and label.position_error and not label.sealed
    assert np.isnan(label.contact_world).all()
    assert label.cause(False) in (FailureCause.POSITION, FailureCause.BOTH)


def test_batch_labels_and_causes():
    spec = make_scene_spec(SceneKey("Microwave", "test", 0, 3))
    rng = np.random.default_rng(0)
    good = oracle_pose(spec, rng)
    flipped = good.copy()
    flipped[3:6] *= -1.0  # pulling from the wrong side: 180 degrees off
    batch = labels.label_poses(spec, np.stack([good, flipped]))
    assert len(batch) == 2
    assert list(batch.rotation_error) == [False, True]
    causes = batch.cause([True, False])
    assert causes[0] == FailureCause.NONE and causes[1] in (FailureCause.ROTATION, FailureCause.BOTH)
    assert labels.failure_cause(spec, good, True) is FailureCause.NONE


def test_stop_pose_has_no_labels():
    spec = make_scene_spec(SceneKey("Box", "test", 0, 0))
    with pytest.raises(ValueError, match="stop"):
        labels.label_pose(spec, STOP_POSE)


@pytest.mark.parametrize("category", CATEGORIES)
def test_privileged_helpers(category):
    spec = make_scene_spec(SceneKey(category, "train", 0, 4))
    rng = np.random.default_rng(0)
    pts, nrm = labels.sample_contacts(spec, rng, 16)
    assert pts.shape == (16, 3) and nrm.shape == (16, 3)
    assert labels.in_region(spec, pts).all()
    np.testing.assert_allclose(nrm, np.repeat(spec.target_normal_world()[None], 16, 0), atol=1e-9)
    pc, nc = labels.sample_contacts_camera(spec, np.random.default_rng(0), 16)
    ext = spec.camera.extrinsics
    np.testing.assert_allclose(pc, pts @ ext[:, :3].T + ext[:, 3], atol=1e-9)
    np.testing.assert_allclose(nc[0], labels.target_normal(spec, "camera"), atol=1e-9)
    assert labels.in_region(spec, pts + 0.05 * nrm).sum() == 0  # off the surface is off the region
    assert len(labels.region_rects(spec)) == len(spec.target_part.region)
    seen = 0
    for i in range(4):  # a lid half open away from the camera can hide its whole region
        small = make_scene_spec(SceneKey(category, "train", 0, i), 48)
        mask, links = labels.affordance_mask(small), labels.link_mask(small)
        assert mask.shape == (48, 48) and links.shape == (48, 48)
        assert (links[mask] == small.target).all()
        seen += mask.sum() > 0
    assert seen >= 2
