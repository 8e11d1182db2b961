"""The render-mode world: 224x224 RGB-D that is not blank and is geometrically consistent with the labels."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.geometry import NO_LINK
from lerobot_scvla.sim.oracle import oracle_pose

from .conftest import CATEGORIES

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def render_world(render_device):
    from lerobot_scvla.sim.world import get_world

    return get_world(render=True, image_size=224)


@pytest.mark.parametrize("category", CATEGORIES)
def test_rgbd_224_is_not_blank(render_world, category):
    render_world.load(SceneKey(category, "test", 0, 0))
    obs = render_world.render()
    assert obs.rgb.shape == (224, 224, 3) and obs.rgb.dtype == np.uint8
    assert obs.depth.shape == (224, 224, 1) and obs.depth.dtype == np.float32
    assert obs.intrinsics.shape == (3, 3) and obs.extrinsics.shape == (3, 4)
    hit = obs.segmentation >= labels.BASE_LINK  # the object's pixels; the rest is floor
    assert 0.03 < hit.mean() < 0.9
    assert (obs.depth[..., 0] > 0).all(), "the floor fills the background: every pixel has depth"
    assert 3.0 < obs.depth[hit].min() < obs.depth[hit].max() < 7.0
    assert obs.rgb[hit].std() > 3 and np.abs(obs.rgb[hit].mean(0) - obs.rgb[~hit].mean(0)).max() > 3


@pytest.mark.parametrize("category", CATEGORIES)
def test_depth_back_projects_onto_the_object(render_world, category):
    """A pixel's depth, back-projected with the intrinsics and extrinsics, lies on the object or the floor."""
    spec = render_world.load(SceneKey(category, "test", 0, 1))
    obs = render_world.render()
    k, ext = obs.intrinsics.astype(np.float64), obs.extrinsics.astype(np.float64)
    np.testing.assert_allclose(render_world.camera.get_intrinsic_matrix(), spec.camera.intrinsics, atol=1e-3)
    np.testing.assert_allclose(render_world.camera.get_extrinsic_matrix(), spec.camera.extrinsics, atol=1e-4)
    rot, t = ext[:, :3], ext[:, 3]
    vs, us = np.nonzero(obs.depth[..., 0] > 0)
    pick = np.random.default_rng(0).choice(len(us), 200, replace=False)
    z = obs.depth[vs[pick], us[pick], 0].astype(np.float64)
    pix = np.stack([us[pick] + 0.5, vs[pick] + 0.5, np.ones(200)], axis=1)
    p_world = ((z[:, None] * (pix @ np.linalg.inv(k).T)) - t) @ rot  # R^T (p_cam - t)
    ray = p_world - spec.camera.position
    dist = np.linalg.norm(ray, axis=1)
    hits = labels.scene_raycast(spec, spec.camera.position, ray / dist[:, None])
    err = np.abs(hits.distance - dist)
    assert np.median(err) < 5e-3 and np.mean(err < 2e-2) > 0.97
    # Segmentation and the NumPy link mask agree.
    assert (obs.segmentation == labels.link_mask(spec)).mean() > 0.99


def test_end_state_and_restore(render_world):
    spec = render_world.load(SceneKey("StorageFurniture", "test", 0, 2))
    front = render_world.render()
    result = render_world.execute(oracle_pose(spec), render_end_state=True)
    assert result.success and result.end_state is not None
    assert np.abs(result.end_state.rgb.astype(int) - front.rgb.astype(int)).mean() > 0.5
    render_world.restore()
    again = render_world.render()
    assert np.abs(again.rgb.astype(int) - front.rgb.astype(int)).mean() < 0.5
    assert NO_LINK in again.segmentation


def test_render_and_physics_worlds_agree(render_world, physics_world):
    key = SceneKey("Refrigerator", "test", 0, 3)
    spec = render_world.load(key)
    physics_world.load(key)
    pose = oracle_pose(spec)
    a, b = render_world.execute(pose), physics_world.execute(pose)
    assert a.success == b.success and a.displacement == pytest.approx(b.displacement, abs=1e-4)
