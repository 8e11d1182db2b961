"""Slow: the geometric affordance region against real probing by simulation, on a few scenes per category."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.pose import world_to_camera
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.geometry import BASE_LINK, posed_geometry, raycast
from lerobot_scvla.sim.oracle import random_forward

from .conftest import CATEGORIES

pytestmark = pytest.mark.slow

SCENES = 4


def _tilted(up: np.ndarray, degrees: float, rng: np.random.Generator) -> np.ndarray:
    a = np.radians(degrees)
    return np.cos(a) * up + np.sin(a) * random_forward(up[None], rng)[0]


def _pose_cam(spec, point, up, rng):
    pw = np.concatenate([point, up, random_forward(up[None], rng)[0]])
    return world_to_camera(pw, spec.camera.extrinsics)


def _surface_hits(spec, size=320):
    dirs, origin = spec.camera.with_size(size, size).pixel_rays()
    return raycast(posed_geometry(spec), origin, dirs.reshape(-1, 3))


@pytest.mark.parametrize("category", CATEGORIES)
def test_region_points_succeed(physics_world, category):
    """Inside the region, approached within 20° of the normal: the pull opens the part."""
    wins = total = 0
    for i in range(SCENES):
        spec = physics_world.load(SceneKey(category, "train", 0, i))
        rng = np.random.default_rng(i)
        pts, nrm = labels.sample_contacts(spec, rng, 15, inset=0.02, visible_only=False)
        for p, n in zip(pts, nrm, strict=True):
            pose = _pose_cam(spec, p, _tilted(-n, rng.uniform(0, 20), rng), rng)
            if labels.label_pose(spec, pose).position_error:
                continue  # the tilted approach met something else first
            wins += physics_world.execute(pose).success
            total += 1
    assert total >= 0.8 * SCENES * 15
    assert wins >= 0.97 * total


@pytest.mark.parametrize("category", CATEGORIES)
def test_hinge_strip_fails(physics_world, category):
    """On a revolute part's movable face but within half its min_lever of the hinge: the pull fails."""
    fails = total = revolute = 0
    for i in range(SCENES * 3):
        spec = physics_world.load(SceneKey(category, "train", 0, i))
        part = spec.target_part
        if part.joint.kind != "revolute":
            continue
        revolute += 1
        rng = np.random.default_rng(i)
        hits = _surface_hits(spec)
        n_t = spec.target_normal_world()
        axis = spec.object_rotation @ np.asarray(part.joint.axis)
        origin = spec.object_rotation @ np.asarray(part.joint.origin)
        on_face = (hits.link == spec.target) & (hits.normal @ n_t > 0.999)
        rel = hits.point - origin
        lever = np.linalg.norm(rel - (rel @ axis)[:, None] * axis, axis=1)
        idx = np.flatnonzero(on_face & (lever < 0.5 * part.min_lever))
        for k in rng.choice(idx, size=min(5, len(idx)), replace=False) if len(idx) else []:
            pose = _pose_cam(spec, hits.point[k], -n_t, rng)
            label = labels.label_pose(spec, pose)
            assert label.position_error, "the hinge strip is outside the region"
            fails += not physics_world.execute(pose).success
            total += 1
    if not revolute:
        pytest.skip(f"{category}'s parts are all prismatic (no hinge strip).")
    assert total >= 5
    assert fails >= 0.9 * total


@pytest.mark.parametrize("category", CATEGORIES)
def test_labels_agree_with_probing(physics_world, category):
    """Random visible surface points, approached up to 50° off their normal: labels predict the outcome."""
    agree = total = false_positive = 0
    for i in range(SCENES):
        spec = physics_world.load(SceneKey(category, "train", 1, i))
        rng = np.random.default_rng(100 + i)
        hits = _surface_hits(spec, 160)
        idx = np.flatnonzero(hits.hit)
        tgt = idx[hits.link[idx] == spec.target]
        pick = np.concatenate([rng.choice(idx, 20), rng.choice(tgt, 20) if len(tgt) else rng.choice(idx, 20)])
        for k in pick:
            pose = _pose_cam(spec, hits.point[k], _tilted(-hits.normal[k], rng.uniform(0, 50), rng), rng)
            label = labels.label_pose(spec, pose)
            result = physics_world.execute(pose)
            assert result.touched == label.touched
            if label.touched == BASE_LINK:
                assert not result.success
            agree += label.expected_success == result.success
            false_positive += label.expected_success and not result.success
            total += 1
    assert agree >= 0.9 * total
    assert false_positive <= 0.03 * total
