"""Keyframe sub-goals and faulty keyframes, read by the simulator (physics only, no render device)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7
from lerobot_scvla.sim.keyframe_tasks.faults import (
    POSITION_OFFSET,
    ROTATION_OFFSET,
    FaultSizes,
    KeyframeFault,
    faulty_keyframe,
    run_with_fault,
)
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld, demonstrator_keyframes
from lerobot_scvla.sim.keyframe_tasks.subgoals import (
    GRASP,
    MOVE,
    PULL,
    PUSH,
    check_subgoal,
    keyframe_role,
    push_target,
)
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES


@pytest.fixture(scope="module")
def world():
    """One physics-only keyframe world for the module."""
    return KeyframeWorld(render=False)


def test_roles_of_the_demonstrators_labels():
    labels = ("approach", "pre_grasp", "grasp", "pull_release", "push_3", "retreat")
    assert [keyframe_role(x) for x in labels] == [MOVE, MOVE, GRASP, PULL, PUSH, MOVE]


def test_push_targets_follow_the_arc():
    plan = demonstrator_keyframes("close_box", 0)
    pushes = [i for i, kf in enumerate(plan) if kf.label.startswith("push_")]
    targets = [push_target(plan, i, 2.0) for i in pushes]
    assert targets == pytest.approx([1.5, 1.0, 0.5, 0.0])


@pytest.mark.parametrize("name", TASK_NAMES)
def test_every_demonstrator_keyframe_reaches_its_subgoal(world, name):
    plan = demonstrator_keyframes(name, 0)
    world.load(name, 0)
    for k, keyframe in enumerate(plan):
        before = world.joint_value
        check = check_subgoal(world, plan, k, world.execute(keyframe), before)
        assert check.reached, f"{name} keyframe {k} ({keyframe.label}): {check}"
    assert world.success()


def _keyframe() -> Keyframe7:
    return Keyframe7(np.array([0.1, 0.2, 0.3]), np.eye(3), False, "grasp")


@pytest.mark.parametrize("seed", range(5))
def test_faults_stay_in_their_ranges(seed):
    kf, rng = _keyframe(), np.random.default_rng(seed)
    moved = faulty_keyframe(kf, "position", rng)
    assert POSITION_OFFSET[0] <= np.linalg.norm(moved.position - kf.position) <= POSITION_OFFSET[1]
    assert np.allclose(moved.rotation, kf.rotation) and moved.label == "grasp/position"
    turned = faulty_keyframe(kf, KeyframeFault.ROTATION, rng)
    angle = np.degrees(Rotation.from_matrix(turned.rotation).magnitude())
    assert ROTATION_OFFSET[0] <= angle <= ROTATION_OFFSET[1] and np.allclose(turned.position, kf.position)
    flipped = faulty_keyframe(kf, "gripper", rng)
    assert flipped.gripper_open and np.allclose(flipped.position, kf.position)


def test_fault_sizes_set_the_drawn_ranges_and_reject_a_reversed_one():
    sizes = FaultSizes(position=(0.1, 0.15), rotation=(5.0, 10.0))
    for seed in range(5):
        rng = np.random.default_rng(seed)
        moved = faulty_keyframe(_keyframe(), "position", rng, sizes)
        assert 0.1 <= np.linalg.norm(moved.position - _keyframe().position) <= 0.15
        turned = faulty_keyframe(_keyframe(), "rotation", rng, sizes)
        assert 5.0 <= np.degrees(Rotation.from_matrix(turned.rotation).magnitude()) <= 10.0
    with pytest.raises(ValueError, match="position"):
        FaultSizes(position=(0.05, 0.02))
    with pytest.raises(ValueError, match="rotation"):
        FaultSizes(rotation=(-1.0, 5.0))


def test_same_rng_gives_the_same_fault():
    a = faulty_keyframe(_keyframe(), "position", np.random.default_rng(3))
    b = faulty_keyframe(_keyframe(), "position", np.random.default_rng(3))
    assert np.allclose(a.position, b.position)


def test_a_grasp_that_never_closes_misses_and_costs_the_episode(world):
    s = run_with_fault(world, "take_usb_out", 0, 2, "gripper", np.random.default_rng(0), continue_demo=True)
    assert s.executed.gripper_open and not s.answer.gripper_open
    assert s.failed and not s.check.grasping and s.rest_succeeds is False


def test_a_wrong_approach_misses_its_subgoal_but_the_next_keyframes_recover(world):
    s = run_with_fault(world, "close_box", 0, 0, "position", np.random.default_rng(0), continue_demo=True)
    assert s.check.role == MOVE and s.failed and s.rest_succeeds is True


def test_without_continuation_the_rest_is_unknown(world):
    s = run_with_fault(world, "close_box", 0, 0, "rotation", np.random.default_rng(0))
    assert s.rest_succeeds is None


def test_a_keyframe_index_outside_the_demonstration_is_refused(world):
    with pytest.raises(IndexError, match="keyframes 0..4"):
        run_with_fault(world, "take_usb_out", 0, 5, "position", np.random.default_rng(0))
