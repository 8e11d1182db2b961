import numpy as np
import pytest

from lerobot_scvla.robot.keyframes import (
    GRASP,
    LAST,
    PAUSE,
    RELEASE,
    KeyframeRule,
    arm_pauses,
    find_keyframes,
    gripper_events,
    window_range,
)


def _segments(*parts: tuple[int, float, float]) -> np.ndarray:
    """Piecewise-linear 1-D signal: (frames, start, end) per part."""
    return np.concatenate([np.linspace(a, b, n, endpoint=False) for n, a, b in parts])


def _pick_demo() -> tuple[np.ndarray, np.ndarray]:
    """Rest 20, reach 40, hold 30 (grasp at its start), lift 40, hold 30 (release), rest."""
    joint = _segments((20, 0.0, 0.0), (40, 0.0, 1.0), (30, 1.0, 1.0), (40, 1.0, 0.5), (45, 0.5, 0.5))
    arm = np.stack([joint, 0.5 * joint, np.zeros_like(joint)], axis=1)
    gripper = _segments((70, 60.0, 60.0), (10, 60.0, 5.0), (80, 5.0, 5.0))
    gripper = np.concatenate([gripper[:150], _segments((5, 5.0, 60.0)), np.full(20, 60.0)])
    return arm, gripper


def test_window_range_is_the_largest_travel_ahead():
    values = np.array([[0.0], [1.0], [1.0], [5.0]])
    # The last frame has no full window: it takes the last full window's value.
    np.testing.assert_allclose(window_range(values, 2), [1.0, 0.0, 4.0, 4.0])


def test_pick_demo_keyframes_are_arrivals_gripper_events_and_the_end():
    arm, gripper = _pick_demo()
    keyframes = find_keyframes(arm, gripper, KeyframeRule(still_window=6, still_tolerance_deg=0.5, min_gap=5))
    frames = [k.frame_index for k in keyframes]
    assert frames[0] == 60  # the arm arrives at the object
    assert GRASP in keyframes[1].reasons and 69 <= frames[1] <= 71
    assert keyframes[1].gripper_open is False
    assert any(PAUSE in k.reasons and abs(k.frame_index - 130) <= 1 for k in keyframes)
    release = [k for k in keyframes if RELEASE in k.reasons]
    assert len(release) == 1 and release[0].gripper_open is True and 148 <= release[0].frame_index <= 150
    assert LAST in keyframes[-1].reasons and keyframes[-1].frame_index == len(arm) - 1
    # Before the grasp the gripper is open, between grasp and release it is closed.
    assert keyframes[0].gripper_open is True
    between = [k for k in keyframes if frames[1] < k.frame_index < release[0].frame_index]
    assert between and all(not k.gripper_open for k in between)


def test_the_rest_an_episode_starts_in_is_not_a_keyframe():
    arm = np.zeros((50, 2))
    assert arm_pauses(arm, KeyframeRule()) == []
    keyframes = find_keyframes(arm, np.full(50, 50.0))
    assert [k.reasons for k in keyframes] == [(LAST,)]


def test_quantized_servo_readings_are_not_pauses():
    # A servo that reports a new value every third frame while the arm moves steadily.
    steady = np.repeat(np.deg2rad(np.arange(0, 60, 1.5)), 3)[:, None]
    assert arm_pauses(steady, KeyframeRule(still_window=8, still_tolerance_deg=1.0)) == []


def test_small_gripper_jitter_is_no_event_and_the_threshold_reads_the_state():
    rng = np.random.default_rng(0)
    gripper = 3.0 + rng.uniform(-1.0, 1.0, 100)
    assert gripper_events(gripper, KeyframeRule()) == []
    keyframes = find_keyframes(np.zeros((100, 1)), gripper, KeyframeRule(gripper_closed_below=10.0))
    assert keyframes[-1].gripper_open is False


def test_keyframes_closer_than_min_gap_merge_keeping_every_reason():
    arm, gripper = _pick_demo()
    merged = find_keyframes(arm, gripper, KeyframeRule(still_window=6, still_tolerance_deg=0.5, min_gap=15))
    first = merged[0]
    assert first.frame_index == 60 and set(first.reasons) == {PAUSE, GRASP}
    # The grasp's command wins the merged keyframe.
    assert first.gripper_open is False


def test_rule_validation_and_mismatched_lengths():
    with pytest.raises(ValueError, match="still_window"):
        KeyframeRule(still_window=1)
    with pytest.raises(ValueError, match="gripper"):
        find_keyframes(np.zeros((5, 2)), np.zeros(4))
    assert find_keyframes(np.zeros((0, 2)), np.zeros(0)) == []
