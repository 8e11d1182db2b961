"""The keyframe rule (PerAct / ARM): where a demonstration's gripper acts and where its arm pauses.

A keyframe is a frame whose end-effector pose is a sub-goal of the task:

* **gripper events**: the gripper starts to close (a grasp) or to open (a release); the pose at that frame is
  where the gripper acts;
* **pauses**: the arm comes to rest (every joint moves less than ``still_tolerance_deg`` over
  ``still_window`` frames) after moving; the frame where it arrives;
* **the last frame** of the episode.

Teleoperated recordings are noisy: the servos report quantized positions, often the same value for several
frames while the arm moves, so stillness is judged over a window, never from one frame's velocity. Keyframes
closer than ``min_gap`` frames merge into the earlier one, keeping every reason. The same rule serves the
teleoperation keyframe builder and the closed-loop keyframe tasks.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

GRASP = "gripper_close"
RELEASE = "gripper_open"
PAUSE = "pause"
LAST = "last"


@dataclass
class KeyframeRule:
    """The thresholds of the keyframe rule (``--keyframes.*``).

    Attributes:
        still_window: frames over which the arm must stay still to count as a pause (12 at 30 fps = 0.4 s).
        still_tolerance_deg: the most any arm joint may travel over ``still_window`` frames in a pause.
        gripper_delta: the least change of the gripper (its recorded units, 0..100 for LeRobot's arms) that is
            a close or open event.
        gripper_still: the most the gripper may move over ``still_window`` frames to count as at rest.
        gripper_closed_below: in an episode with no gripper event, the gripper reads closed below this value.
        min_gap: keyframes fewer frames apart than this merge into the earlier one.
        include_last: whether the last frame is a keyframe.
    """

    still_window: int = 12
    still_tolerance_deg: float = 1.5
    gripper_delta: float = 10.0
    gripper_still: float = 1.5
    gripper_closed_below: float = 10.0
    min_gap: int = 15
    include_last: bool = True

    def __post_init__(self) -> None:
        if self.still_window < 2:
            raise ValueError(f"keyframes.still_window must be at least 2 frames, got {self.still_window}.")
        if self.min_gap < 0 or self.gripper_delta <= 0 or self.still_tolerance_deg <= 0:
            raise ValueError(
                "keyframes.min_gap must be >= 0 and keyframes.gripper_delta and "
                "keyframes.still_tolerance_deg > 0."
            )


@dataclass(frozen=True)
class Keyframe:
    """One keyframe of an episode.

    Attributes:
        frame_index: the frame, counted from the episode's start.
        reasons: why it is a keyframe (``gripper_close``, ``gripper_open``, ``pause``, ``last``).
        gripper_open: the gripper state this keyframe commands (False at a grasp, True at a release, otherwise
            the state the gripper is in).
    """

    frame_index: int
    reasons: tuple[str, ...]
    gripper_open: bool


def window_range(values: NDArray[np.float64], window: int) -> NDArray[np.float64]:
    """Per frame ``t``, the largest ``max - min`` of any column over frames ``t .. t + window - 1``.

    The last ``window - 1`` frames have no full window: they take the last full window's value (so a tail
    shorter than the window is not a pause on its own); an episode shorter than the window is one window.
    """
    values = values.reshape(len(values), -1)
    count = len(values)
    out = np.empty(count)
    full = max(count - window + 1, 1)
    for t in range(full):
        chunk = values[t : t + window]
        out[t] = float((chunk.max(axis=0) - chunk.min(axis=0)).max()) if len(chunk) else 0.0
    out[full:] = out[full - 1] if count else 0.0
    return out


def _runs(mask: NDArray[np.bool_]) -> list[tuple[int, int]]:
    """``[start, end)`` of every run of True."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return [(int(a), int(b)) for a, b in zip(edges[::2], edges[1::2], strict=True)]


def gripper_events(gripper: ArrayLike, rule: KeyframeRule) -> list[tuple[int, bool]]:
    """``(frame, opens)`` per gripper move of at least ``gripper_delta``: the frame where the move starts.

    A rest run ``[start, end)`` of :func:`window_range` marks windows that start there; its last still frame
    is ``end + window - 2``, the frame before the gripper moves.
    """
    gripper = np.asarray(gripper, dtype=np.float64)
    if len(gripper) < 2:
        return []
    rests = _runs(window_range(gripper, rule.still_window) <= rule.gripper_still)
    events: list[tuple[int, bool]] = []
    for (_, end_a), (start_b, end_b) in zip(rests, rests[1:], strict=False):
        before = float(np.median(gripper[max(0, end_a - 1) : end_a + rule.still_window - 1]))
        after = float(np.median(gripper[start_b : min(end_b, start_b + rule.still_window)]))
        if abs(after - before) >= rule.gripper_delta:
            events.append((min(end_a + rule.still_window - 2, start_b), after > before))
    return events


def arm_pauses(arm_radians: ArrayLike, rule: KeyframeRule) -> list[int]:
    """Frames where the arm arrives at rest after moving (not the rest it starts in)."""
    arm = np.asarray(arm_radians, dtype=np.float64)
    if len(arm) < 2:
        return []
    still = window_range(arm, rule.still_window) < np.deg2rad(rule.still_tolerance_deg)
    return [start for start, _ in _runs(still) if start > 0]


def find_keyframes(
    arm_radians: ArrayLike, gripper: ArrayLike, rule: KeyframeRule | None = None
) -> list[Keyframe]:
    """The keyframes of one episode.

    Args:
        arm_radians: ``(T, J)`` arm joints in radians (the gripper excluded).
        gripper: ``(T,)`` the gripper in its recorded units.
        rule: the thresholds (defaults: :class:`KeyframeRule`).

    Returns:
        The keyframes in frame order; empty for an empty episode.
    """
    rule = rule or KeyframeRule()
    arm = np.asarray(arm_radians, dtype=np.float64)
    gripper = np.asarray(gripper, dtype=np.float64)
    if len(arm) != len(gripper):
        raise ValueError(f"{len(arm)} arm frames but {len(gripper)} gripper frames.")
    if len(arm) == 0:
        return []
    events = gripper_events(gripper, rule)
    # The gripper's state per frame: from the events where there are some, else from the threshold.
    state = np.empty(len(gripper), dtype=bool)
    if events:
        state[:] = not events[0][1]
        for frame, opens in events:
            state[frame + 1 :] = opens
    else:
        state[:] = gripper >= rule.gripper_closed_below
    found: dict[int, list[str]] = {}
    commands: dict[int, bool] = {}
    for frame, opens in events:
        found.setdefault(frame, []).append(RELEASE if opens else GRASP)
        commands[frame] = opens
    for frame in arm_pauses(arm, rule):
        found.setdefault(frame, []).append(PAUSE)
    if rule.include_last:
        found.setdefault(len(arm) - 1, []).append(LAST)
    keyframes: list[Keyframe] = []
    for frame in sorted(found):
        opens = commands.get(frame, bool(state[frame]))
        if keyframes and frame - keyframes[-1].frame_index < rule.min_gap:
            previous = keyframes[-1]
            reasons = previous.reasons + tuple(r for r in found[frame] if r not in previous.reasons)
            # A gripper event wins the command of a merged keyframe.
            command = previous.gripper_open if previous.frame_index in commands else opens
            keyframes[-1] = Keyframe(previous.frame_index, reasons, command)
            continue
        keyframes.append(Keyframe(frame, tuple(found[frame]), opens))
    return keyframes
