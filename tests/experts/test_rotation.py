"""The rotation expert recovers surface normals from the depth point cloud; the baselines do what they say."""

import numpy as np
import pytest

from tests.experts.conftest import plane_view

NORMALS = [[0.0, 0.0, -1.0], [0.5, 0.0, -1.0], [0.0, -0.8, -1.0], [-0.7, 0.6, -1.0], [1.2, 0.3, -1.0]]


@pytest.mark.parametrize("normal", NORMALS)
def test_recovers_the_normal_of_a_synthetic_plane(normal):
    from lerobot_scvla.experts.metrics import angle_errors
    from lerobot_scvla.experts.rotation import RotationExpert

    n = np.asarray(normal) / np.linalg.norm(normal)
    view, _ = plane_view(n, 5.0, size=64)
    frame = RotationExpert().best(view, 30, 35)
    assert frame is not None
    assert float(angle_errors(frame.up, n)[0]) < 0.5
    assert abs(float(frame.up @ frame.forward)) < 1e-9 and abs(np.linalg.norm(frame.forward) - 1) < 1e-9
    np.testing.assert_allclose(frame.point, view.points[35, 30])
    assert frame.score > 0.95  # a plane is perfectly flat


def test_recovers_the_normal_under_depth_noise():
    from lerobot_scvla.experts.metrics import angle_errors, pixel_normal_up
    from lerobot_scvla.experts.rotation import RotationExpert

    n = np.array([0.4, -0.3, -1.0]) / np.linalg.norm([0.4, -0.3, -1.0])
    view, _ = plane_view(n, 5.0, size=128, noise=0.002, seed=1)
    expert = RotationExpert()
    errs = [float(angle_errors(expert.best(view, u, v).up, n)[0]) for u, v in [(40, 50), (64, 64), (90, 70)]]
    assert max(errs) < 4.0
    # The 3-pixel central difference of the stand-in depth expert is much noisier.
    pixel = [
        float(angle_errors(pixel_normal_up(view, u, v), n)[0]) for u, v in [(40, 50), (64, 64), (90, 70)]
    ]
    assert np.mean(errs) < np.mean(pixel)


def test_box_scales_with_the_image_width():
    from lerobot_scvla.experts.rotation import RotationExpertConfig

    cfg = RotationExpertConfig()
    assert cfg.half_box(224) == 5 and cfg.half_box(448) == 10 and cfg.half_box(64) == 2
    assert RotationExpertConfig(reference_width=0).half_box(64) == 5


def test_a_contact_next_to_a_step_takes_its_own_surface():
    """Two parallel faces at different depths: the box straddles the step, the depth gate keeps one face."""
    from lerobot_scvla.experts.metrics import angle_errors
    from lerobot_scvla.experts.rotation import RotationExpert
    from lerobot_scvla.experts.views import RGBDView

    n = np.array([0.3, 0.0, -1.0]) / np.linalg.norm([0.3, 0.0, -1.0])
    near, _ = plane_view(n, 4.5, size=64)
    far, _ = plane_view(n, 5.0, size=64)
    depth = far.depth.copy()
    depth[:, 32:] = near.depth[:, 32:]
    view = RGBDView.create(far.rgb, depth, far.intrinsics)
    frame = RotationExpert().best(view, 31, 30)  # one pixel left of the step
    assert float(angle_errors(frame.up, n)[0]) < 1.0


def test_propose_gives_distinct_rotations_best_first():
    from lerobot_scvla.experts.rotation import RotationExpert

    view, _ = plane_view([0.2, 0.2, -1.0], 5.0, size=64)
    expert = RotationExpert()
    frames = expert.propose(view, 30, 30, 4)
    assert 2 <= len(frames) <= 4
    np.testing.assert_allclose(frames[0].up, expert.best(view, 30, 30).up)  # the whole-box fit first
    for a in range(len(frames)):
        for b in range(a + 1, len(frames)):
            same = frames[a].up @ frames[b].up > 0.999 and frames[a].forward @ frames[b].forward > 0.999
            assert not same


def test_nearest_plane_baseline_finds_the_plane():
    from lerobot_scvla.experts.metrics import NearestPlaneBaseline, angle_errors, camera_ray_up

    n = np.array([-0.5, 0.2, -1.0]) / np.linalg.norm([-0.5, 0.2, -1.0])
    view, _ = plane_view(n, 5.0, size=48)
    baseline = NearestPlaneBaseline(view, np.random.default_rng(0))
    assert float(angle_errors(baseline.up(20, 20), n)[0]) < 1.0
    ray = camera_ray_up(view, 24, 24)
    np.testing.assert_allclose(np.linalg.norm(ray), 1.0)
