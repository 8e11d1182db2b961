"""The grasp expert: a two-finger grasp near the given one from depth; the pull direction of a held part."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from lerobot_scvla.experts.configuration_experts import ExpertsConfig
from lerobot_scvla.experts.factory import make_expert
from lerobot_scvla.experts.grasp import GraspExpert, GripperGeometry, pull_direction
from lerobot_scvla.schema import FailureCause

SIZE, FOCAL = 96, 200.0
K = np.array([[FOCAL, 0.0, SIZE / 2], [0.0, FOCAL, SIZE / 2], [0.0, 0.0, 1.0]])


def _depth(boxes: list[tuple[tuple[float, float, float], tuple[float, float, float]]], floor: float | None):
    """Ray-cast depth (camera frame, z forward) of boxes ``(lo, hi)`` and the plane ``z = floor``."""
    u, v = np.meshgrid(np.arange(SIZE) + 0.5, np.arange(SIZE) + 0.5)
    rays = np.stack([(u - K[0, 2]) / FOCAL, (v - K[1, 2]) / FOCAL, np.ones_like(u)], axis=-1)
    depth = np.full((SIZE, SIZE), np.inf if floor is None else floor)
    for lo, hi in boxes:
        lo, hi = np.asarray(lo), np.asarray(hi)
        with np.errstate(divide="ignore", invalid="ignore"):
            t0, t1 = lo / rays, hi / rays
        near = np.nanmax(np.minimum(t0, t1), axis=-1)
        far = np.nanmin(np.maximum(t0, t1), axis=-1)
        hit = (near <= far) & (near > 0)
        depth = np.where(hit, np.minimum(depth, near), depth)  # rays have z = 1: t is the depth
    return np.where(np.isfinite(depth), depth, 0.0)


def _obs(depth):
    return SimpleNamespace(depth=depth, intrinsics=K, extrinsics=None, task="", images={})


# A stick 2 cm wide (along y), 1 cm thick and 6 cm long (along x) on two posts, 10 cm above a floor 1 m away;
# the gripper comes down the camera's z axis, its fingers sliding along y.
STICK = ((-0.03, -0.01, 0.90), (0.03, 0.01, 0.91))
POSTS = [((-0.08, -0.01, 0.90), (-0.06, 0.01, 1.0)), ((0.06, -0.01, 0.90), (0.08, 0.01, 1.0))]
DOWN = np.array([0.0, 0.0, 1.0])
ALONG = np.array([1.0, 0.0, 0.0])


def _pose(point) -> np.ndarray:
    return np.concatenate([point, DOWN, ALONG]).astype(np.float64)


def test_the_grasp_moves_onto_the_stick_centred_between_the_fingers_and_keeps_the_orientation():
    depth = _depth([STICK, *POSTS], floor=1.0)
    meant = _pose([0.01, 0.06, 0.87])  # 6 cm to the side, 3 cm high
    feedback = GraspExpert().propose(FailureCause.POSITION, _obs(depth), meant, 2)
    assert len(feedback) >= 1 and feedback.calls[0].expert == "grasp"
    best = feedback.poses[0]
    assert abs(best[1]) < 0.004  # centred across the stick (the fingers' travel)
    assert abs(best[0]) < 0.01  # the middle of the stick, not an end by a post
    assert best[2] == pytest.approx(0.90 + 0.008, abs=0.004)  # 8 mm past the stick's top
    np.testing.assert_allclose(best[3:], meant[3:], atol=1e-9)  # the orientation the policy meant
    assert feedback.scores[0] == pytest.approx(-np.linalg.norm(best[:3] - meant[:3]))


def test_a_surface_wider_than_the_gap_or_under_the_fingers_is_no_grasp():
    slab = ((-0.1, -0.06, 0.90), (0.1, 0.06, 0.91))  # 12 cm across the fingers' travel
    expert = GraspExpert()
    assert len(expert.propose(FailureCause.POSITION, _obs(_depth([slab], 1.0)), _pose([0, 0, 0.9]), 1)) == 0
    floor_only = _depth([], floor=1.0)  # the fingers would run into the floor wherever they close
    assert len(expert.propose(FailureCause.POSITION, _obs(floor_only), _pose([0, 0, 0.99]), 1)) == 0


def test_the_stick_out_of_reach_is_not_found_and_no_depth_repeats_the_pose():
    depth = _depth([STICK, *POSTS], floor=1.0)
    far = _pose([0.0, 0.3, 0.9])  # 30 cm away, beyond the 12 cm radius
    assert len(GraspExpert().propose(FailureCause.POSITION, _obs(depth), far, 1)) == 0
    blind = SimpleNamespace(depth=None, intrinsics=K, extrinsics=None, task="", images={})
    again = GraspExpert().propose(FailureCause.POSITION, blind, far, 1)
    np.testing.assert_allclose(again.poses[0], far)


def test_pull_direction_is_the_normal_of_the_wall_the_part_sticks_out_of():
    wall = ((-0.3, -0.3, 1.0), (0.3, 0.3, 1.05))
    shelf = ((-0.3, -0.3, 0.9), (0.3, -0.03, 0.92))  # a surface above the part, facing the camera too
    plug = ((-0.01, -0.015, 0.97), (0.01, 0.015, 1.0))  # sticks 3 cm out of the wall towards the camera
    depth = _depth([wall, shelf, plug], floor=None)
    direction = pull_direction(depth, K, np.array([0.0, 0.0, 0.985]))
    assert direction is not None
    assert np.degrees(np.arccos(direction @ np.array([0.0, 0.0, -1.0]))) < 5.0  # out of the wall
    assert pull_direction(np.zeros((SIZE, SIZE)), K, np.array([0.0, 0.0, 0.985])) is None
    expert = GraspExpert(stroke=0.05)
    pulled = expert.pull(_obs(depth), _pose([0.0, 0.0, 0.985]))
    np.testing.assert_allclose(pulled[:3], [0.0, 0.0, 0.985 - 0.05], atol=0.003)
    np.testing.assert_allclose(pulled[3:], _pose([0, 0, 0])[3:])


def test_the_gripper_geometry_is_the_keyframe_envs_and_the_config_builds_the_expert():
    from lerobot_scvla.sim.keyframe_tasks import gripper

    g = GripperGeometry()
    assert (g.max_half_gap, g.pad_depth, g.finger_length, g.finger_half_width) == (
        gripper.MAX_HALF_GAP, gripper.PAD_DEPTH, gripper.FINGER_LENGTH, gripper.FINGER_HALF_WIDTH
    )  # fmt: skip
    assert g.finger_thickness == gripper._FINGER_THICKNESS
    expert = make_expert(ExpertsConfig(name="grasp", grasp_radius=0.05))
    assert isinstance(expert, GraspExpert) and expert.radius == 0.05
    with pytest.raises(ValueError, match="grasp_radius"):
        ExpertsConfig(name="grasp", grasp_radius=0.0)
    with pytest.raises(ValueError, match="radius and step"):
        GraspExpert(radius=-1.0)
