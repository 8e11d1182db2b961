"""SAPIEN renders RGB-D on the CPU, and the camera geometry follows the OpenCV contract."""

import numpy as np
import pytest

from lerobot_scvla.pose import project_point

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def view(render_device):
    from lerobot_scvla.render.snapshot import render_demo_scene

    return render_demo_scene(224, seed=0)


def test_rgbd_224_is_not_blank(view):
    assert view.rgb.shape == (224, 224, 3) and view.rgb.dtype == np.uint8
    assert view.depth.shape == (224, 224, 1) and view.depth.dtype == np.float32
    assert view.rgb.std() > 10
    hit = view.depth[..., 0] > 0
    assert 0.2 < hit.mean() <= 1.0
    assert 1.0 < view.depth[hit].min() < view.depth[hit].max() < 20.0


def test_depth_back_projects_onto_the_scene(view):
    """A pixel's depth, back-projected with intrinsics and extrinsics, lands on the object or floor."""
    k, ext = view.intrinsics.astype(np.float64), view.extrinsics.astype(np.float64)
    rot, t = ext[:, :3], ext[:, 3]
    rng = np.random.default_rng(0)
    vs, us = np.nonzero(view.depth[..., 0] > 0)
    for i in rng.choice(len(us), 50, replace=False):
        u, v, z = us[i] + 0.5, vs[i] + 0.5, float(view.depth[vs[i], us[i], 0])
        p_cam = z * np.linalg.solve(k, [u, v, 1.0])
        np.testing.assert_allclose(project_point(p_cam, k), [u, v], atol=1e-6)
        p_world = rot.T @ (p_cam - t)
        on_floor = abs(p_world[2]) < 0.03
        in_body = np.all(np.abs(p_world - [0.0, 0.0, 0.5]) <= [0.65, 0.62, 0.52])
        assert on_floor or in_body, p_world


def test_extrinsics_are_a_rigid_world_to_camera_map(view):
    rot = view.extrinsics[:, :3].astype(np.float64)
    np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-5)
    assert np.linalg.det(rot) == pytest.approx(1.0, abs=1e-5)
    centre_cam = view.extrinsics[:, :3] @ np.array([0.0, 0.0, 0.5]) + view.extrinsics[:, 3]
    assert centre_cam[2] > 0  # the object is in front of the camera (OpenCV z forward)
    assert np.allclose(project_point(centre_cam, view.intrinsics), [112, 112], atol=2)
