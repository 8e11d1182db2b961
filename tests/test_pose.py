import numpy as np
import pytest

from lerobot_scvla import pose as P


def random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.normal(size=(n, 9))


def test_orthonormalize_gives_unit_orthogonal_directions():
    out = P.orthonormalize(random_poses(200))
    np.testing.assert_allclose(np.linalg.norm(out[:, P.UP], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(out[:, P.FORWARD], axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(out[:, P.UP] * out[:, P.FORWARD], axis=1), 0.0, atol=1e-12)


def test_orthonormalize_keeps_point_and_up_direction():
    poses = random_poses(50, 1)
    out = P.orthonormalize(poses)
    np.testing.assert_array_equal(out[:, P.POINT], poses[:, P.POINT])
    up = poses[:, P.UP] / np.linalg.norm(poses[:, P.UP], axis=1, keepdims=True)
    np.testing.assert_allclose(out[:, P.UP], up)


def test_orthonormalize_is_idempotent():
    once = P.orthonormalize(random_poses(20, 2))
    np.testing.assert_allclose(P.orthonormalize(once), once, atol=1e-12)


@pytest.mark.parametrize("forward", [[0, 0, 0], [0, 0, 2.0], [0, 0, -1.0]])
def test_degenerate_forward_gets_a_perpendicular(forward):
    out = P.orthonormalize([0, 0, 0, 0, 0, 1.0, *forward])
    assert abs(np.dot(out[3:6], out[6:9])) < 1e-12
    assert abs(np.linalg.norm(out[6:9]) - 1.0) < 1e-12


def test_stop_pose_is_detected_and_not_orthonormalized():
    assert P.is_stop(P.STOP_POSE)
    assert not P.is_stop([0, 0, 0, 0, 0, 1e-9, 1, 0, 0])
    np.testing.assert_array_equal(P.is_stop(np.stack([P.STOP_POSE, np.ones(9)])), [True, False])
    with pytest.raises(ValueError, match="stop action"):
        P.orthonormalize(P.STOP_POSE)


def test_wrong_length_is_rejected_with_layout():
    with pytest.raises(ValueError, match="px, py, pz"):
        P.orthonormalize(np.zeros(7))


def test_rotation_matrix_is_proper_and_columns_follow_the_layout():
    poses = P.orthonormalize(random_poses(30, 3))
    rot = P.rotation_matrix(poses)
    np.testing.assert_allclose(np.linalg.det(rot), 1.0, atol=1e-9)
    np.testing.assert_allclose(rot[:, :, 2], poses[:, P.UP], atol=1e-12)
    np.testing.assert_allclose(rot[:, :, 0], poses[:, P.FORWARD], atol=1e-12)


def test_rotation_error_rule_uses_minus_normal_and_30_degrees():
    normal = np.array([0.0, 0.0, -1.0])  # the plane faces the camera (-z in OpenCV)
    into_surface = [0, 0, 0, 0, 0, 1.0, 1, 0, 0]
    assert P.rotation_error_deg(into_surface, normal) == pytest.approx(0.0, abs=1e-6)
    assert not P.is_rotation_error(into_surface, normal)
    tilt = np.radians(45.0)
    off45 = [0, 0, 0, np.sin(tilt), 0, np.cos(tilt), 1, 0, 0]
    assert P.rotation_error_deg(off45, normal) == pytest.approx(45.0)
    assert P.is_rotation_error(off45, normal)
    tilt = np.radians(29.0)
    assert not P.is_rotation_error([0, 0, 0, np.sin(tilt), 0, np.cos(tilt), 1, 0, 0], normal)
    assert P.is_rotation_error([0, 0, 0, 0, 0, -1.0, 1, 0, 0], normal)  # pulling the wrong way


def test_world_camera_round_trip_and_projection():
    rng = np.random.default_rng(4)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    rot = q * np.sign(np.linalg.det(q))
    ext = np.concatenate([rot, rng.normal(size=(3, 1))], axis=1)
    poses = P.orthonormalize(random_poses(10, 5))
    np.testing.assert_allclose(P.camera_to_world(P.world_to_camera(poses, ext), ext), poses, atol=1e-9)
    k = np.array([[100.0, 0, 32], [0, 100.0, 24], [0, 0, 1]])
    np.testing.assert_allclose(P.project_point([0.0, 0.0, 2.0], k), [32, 24])
    np.testing.assert_allclose(P.project_point([0.2, -0.1, 2.0], k), [42, 19])
