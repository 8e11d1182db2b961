"""The keyframe tasks: the floating gripper, the tasks' physics, the demonstrators and the keyframe rule.

Physics-only (``PhysxCpuSystem``, no visuals): no render device needed. One scene and one gripper serve the
whole module; every test removes the task it builds.
"""

from __future__ import annotations

import numpy as np
import pytest
import sapien

from lerobot_scvla.sim.keyframe_tasks import (
    close_box,
    close_fridge,
    take_usb_out,
    toilet_seat_down,
    unplug_charger,
)
from lerobot_scvla.sim.keyframe_tasks.demonstrator import (
    close_box_keyframes,
    close_fridge_keyframes,
    demonstrate,
    home_pose,
    take_usb_out_keyframes,
    toilet_seat_down_keyframes,
    tool_rotation,
    unplug_charger_keyframes,
)
from lerobot_scvla.sim.keyframe_tasks.executor import TIMESTEP, KeyframeExecutor
from lerobot_scvla.sim.keyframe_tasks.gripper import (
    FINGER_HALF_WIDTH,
    MAX_HALF_GAP,
    PAD_DEPTH,
    FloatingGripper,
)
from lerobot_scvla.sim.keyframe_tasks.rule_check import recover_keyframes
from lerobot_scvla.sim.keyframe_tasks.tasks import TASK_NAMES, build_task
from lerobot_scvla.sim.rotations import quat_from_matrix

SEEDS = 20
QUICK_SEEDS = 3
REST_SECONDS = 2.0
DRIFT = 1e-3  # m or rad
BUMP = 0.004  # how far a bump aims past first contact (m)
WRONG = {  # a deliberately wrong demonstration of each newer task, and a check on the joint it leaves
    "close_fridge": (lambda t: close_fridge_keyframes(t.geometry, push_keyframes=0), lambda q: q > 0.9),
    "toilet_seat_down": (
        lambda t: toilet_seat_down_keyframes(t.geometry, push_keyframes=0),
        lambda q: q > 1.3,
    ),
    "unplug_charger": (lambda t: unplug_charger_keyframes(t.geometry, grasp_offset=0.04), lambda q: q < 0.01),
}


@pytest.fixture(scope="module")
def rig():
    """One physics-only scene with the gripper at home."""
    scene = sapien.Scene([sapien.physx.PhysxCpuSystem()])
    scene.set_timestep(TIMESTEP)
    return scene, FloatingGripper.build(scene, home_pose())


def _run(rig, name: str, seed: int, keyframes=None):
    scene, gripper = rig
    task = build_task(name, scene, seed)
    try:
        frames = demonstrate(task) if keyframes is None else keyframes(task)
        return KeyframeExecutor(gripper, task).run(frames)
    finally:
        task.remove()


def _rest(rig, seconds: float = REST_SECONDS) -> None:
    scene, gripper = rig
    gripper.step(round(seconds / scene.get_timestep()))


# ------------------------------------------------------------------------------------------------- gripper
def test_gripper_moves_opens_and_closes(rig):
    scene, gripper = rig
    gripper.reset(home_pose())
    np.testing.assert_allclose(gripper.tool_pose.p, home_pose().p, atol=1e-5)
    tool_z = gripper.tool_pose.to_transformation_matrix()[:3, 2]
    np.testing.assert_allclose(tool_z, [0.0, 0.0, -1.0], atol=1e-5)
    assert gripper.finger_gap == pytest.approx(2 * MAX_HALF_GAP, abs=1e-4)
    rot = tool_rotation([1.0, 0.0, -1.0], [0.0, 1.0, 0.0])
    target = sapien.Pose([0.1, -0.1, 0.3], quat_from_matrix(rot))
    result = gripper.move_to(target)
    assert result.arrived and result.position_error < 0.005 and result.angle_error_deg < 5.0
    gripper.close()
    gripper.step(100)
    assert gripper.finger_gap < 1e-3 and gripper.is_closed
    gripper.open()
    gripper.step(100)
    assert gripper.finger_gap == pytest.approx(2 * MAX_HALF_GAP, abs=1e-3)


def test_grasp_holds_the_stick_while_moving(rig):
    scene, gripper = rig
    task = take_usb_out.build(scene, 7)
    try:
        frames = take_usb_out_keyframes(task.geometry)
        executor = KeyframeExecutor(gripper, task)
        executor.run(frames[:3])  # approach, pre-grasp, grasp (closes)
        stick = task.moving_link
        assert gripper.is_grasping(stick) and gripper.is_grasping(stick.entity)
        grasp = frames[2].position
        for travel in (0.02, 0.04, 0.06, 0.03):
            pose = sapien.Pose(grasp + travel * task.geometry.axis, quat_from_matrix(frames[2].rotation))
            assert gripper.move_to(pose, speed=0.05).arrived
            gripper.step(25)
            assert gripper.is_grasping(stick)
            assert task.joint_value == pytest.approx(travel, abs=0.005)  # the stick moves with the tool
        gripper.open()
        gripper.step(100)
        assert not gripper.is_grasping(stick)
    finally:
        task.remove()


# --------------------------------------------------------------------------------------------- task physics
@pytest.mark.parametrize("name", TASK_NAMES)
def test_tasks_are_seeded(rig, name):
    scene, _ = rig
    geoms = []
    for seed in (3, 3, 4):
        task = build_task(name, scene, seed)
        geoms.append((task.base_matrix.copy(), task.joint_value))
        task.remove()
    np.testing.assert_allclose(geoms[0][0], geoms[1][0])
    assert geoms[0][1] == geoms[1][1]
    assert not np.allclose(geoms[0][0], geoms[2][0])


@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_untouched_lid_and_stick_stay_put(rig, seed):
    scene, gripper = rig
    gripper.reset(home_pose())
    for build in (close_box.build, take_usb_out.build):
        task = build(scene, seed)
        start = task.joint_value
        try:
            _rest(rig)
            assert abs(task.joint_value - start) < DRIFT
            assert task.success() == (build is close_box.build and start < close_box.CLOSED_THRESHOLD)
        finally:
            task.remove()
    lid = close_box.build(scene, seed)
    assert close_box.START_RANGE[0] <= lid.joint_value <= close_box.START_RANGE[1] and not lid.success()
    lid.remove()


@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_untouched_door_seat_and_charger_stay_put(rig, seed):
    scene, gripper = rig
    gripper.reset(home_pose())
    for module in (close_fridge, toilet_seat_down, unplug_charger):
        task = module.build(scene, seed)
        start = task.joint_value
        try:
            if module is unplug_charger:
                assert start == 0.0
            else:
                assert module.START_RANGE[0] <= start <= module.START_RANGE[1]
            _rest(rig)
            assert abs(task.joint_value - start) < DRIFT and not task.success()
        finally:
            task.remove()


@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_tipped_toilet_seat_falls_shut(rig, seed):
    """Well up (1.25 rad) the seat's weight loses to the hinge friction; well tipped (0.65 rad) it wins."""
    scene, _ = rig
    for angle, falls in ((1.25, False), (0.65, True)):
        task = toilet_seat_down.build(scene, seed)
        try:
            task.articulation.set_qpos(np.array([angle], dtype=np.float32))
            _rest(rig)
            assert task.success() if falls else abs(task.joint_value - angle) < DRIFT
        finally:
            task.remove()


def test_grasp_holds_the_charger_while_pulling(rig):
    scene, gripper = rig
    task = unplug_charger.build(scene, 7)
    try:
        frames = unplug_charger_keyframes(task.geometry)
        KeyframeExecutor(gripper, task).run(frames[:3])  # approach, pre-grasp, grasp (closes)
        charger = task.moving_link
        assert gripper.is_grasping(charger)
        for travel in (0.02, 0.05):
            pose = sapien.Pose(frames[2].position + travel * task.geometry.axis, frames[2].pose.q)
            assert gripper.move_to(pose, speed=0.05).arrived
            gripper.step(25)
            assert gripper.is_grasping(charger)
            assert task.joint_value == pytest.approx(travel, abs=0.005)
    finally:
        task.remove()


@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_bumped_stick_stays_in(rig, seed):
    """A tap from above, a shove on its side and a push inwards (4 mm past contact) leave it in its port."""
    scene, gripper = rig
    task = take_usb_out.build(scene, seed)
    g = task.geometry
    try:
        gripper.reset(home_pose(), open_gripper=False)
        down = tool_rotation([0.0, 0.0, -1.0], g.axis)
        centre = g.stick_centre()
        top = centre + np.array([0.0, 0.0, g.stick_thickness / 2 + PAD_DEPTH - BUMP])

        touched = []

        def feel() -> None:
            touched[-1] |= any(gripper.finger_contacts(task.moving_link))

        def go(p, rot=down, speed=0.1):
            touched.append(False)
            gripper.move_to(sapien.Pose(p, quat_from_matrix(rot)), speed=speed, settle_steps=25, on_step=feel)

        go(top + [0.0, 0.0, max(0.1, g.top_height - top[2] + 0.06)], speed=0.3)
        go(top + [0.0, 0.0, 0.05])
        go(top)  # tap: press on the stick's top
        go(top + [0.0, 0.0, 0.05])
        assert abs(task.joint_value) < DRIFT
        side = (g.stick_width / 2 + FINGER_HALF_WIDTH) * g.width_axis  # the closed fingers touch its side
        away = 0.03 * g.width_axis
        go(centre + side + away + [0.0, 0.0, 0.05])
        go(centre + side + away)
        go(centre + side - BUMP * g.width_axis, speed=0.2)  # shove it sideways
        go(centre + side + away)
        go(centre + side + away + [0.0, 0.0, 0.1])
        assert abs(task.joint_value) < DRIFT
        end = g.port_point + (g.stick_length + 0.05) * g.axis
        inward = tool_rotation(-g.axis, g.width_axis)
        go(end + [0.0, 0.0, 0.1], inward, speed=0.3)
        go(end, inward)
        go(g.port_point + (g.stick_length + PAD_DEPTH - BUMP) * g.axis, inward)  # push it in, at its stop
        go(end, inward)
        _rest(rig)
        assert abs(task.joint_value) < DRIFT and not task.success()
        assert [touched[i] for i in (2, 6, 11)] == [True] * 3  # each bump touched the stick
        assert not any(touched[i] for i in (0, 1, 4, 5, 9, 10))  # the moves up to them did not
    finally:
        task.remove()


# ------------------------------------------------------------------------------------------- demonstrators
@pytest.mark.parametrize("name", TASK_NAMES)
@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_demonstration_succeeds_and_the_rule_recovers_its_keyframes(rig, name, seed):
    episode = _run(rig, name, seed)
    assert episode.success and all(episode.trajectory.arrived)
    found = recover_keyframes(episode.trajectory)
    assert len(found) == len(episode.keyframes)
    for kf, demo, arrival in zip(found, episode.keyframes, episode.trajectory.arrivals, strict=True):
        assert abs(kf.frame_index - arrival) <= 3  # the arrival frame, within the PD's settling
        assert kf.gripper_open == demo.gripper_open
    assert found[-1].reasons[-1] == "last"


@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_wrong_demonstrations_fail(rig, seed):
    missed = _run(rig, "take_usb_out", seed, lambda t: take_usb_out_keyframes(t.geometry, grasp_offset=0.03))
    assert not missed.success and missed.joint_value < 0.01
    no_push = _run(rig, "close_box", seed, lambda t: close_box_keyframes(t.geometry, push_keyframes=0))
    assert not no_push.success and no_push.joint_value > 1.0


@pytest.mark.parametrize("name", sorted(WRONG))
@pytest.mark.parametrize("seed", range(QUICK_SEEDS))
def test_wrong_demonstrations_of_fridge_toilet_and_charger_fail(rig, name, seed):
    keyframes, left = WRONG[name]
    episode = _run(rig, name, seed, keyframes)
    assert not episode.success and left(episode.joint_value)


@pytest.mark.slow
@pytest.mark.parametrize("name", TASK_NAMES)
def test_demonstrator_success_rate(rig, name):
    """>= 95 % of SEEDS seeds succeed (about 1-2 s of wall time per episode on a busy 2-core CPU)."""
    wins = sum(_run(rig, name, seed).success for seed in range(SEEDS))
    assert wins >= 0.95 * SEEDS
