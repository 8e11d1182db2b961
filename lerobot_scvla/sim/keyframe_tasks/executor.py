"""Runs keyframes through the floating gripper and records the dense trajectory.

Per keyframe: a straight-line move to its pose (:meth:`FloatingGripper.move_to`); if its gripper state differs
from the current one, a short wait, the open / close command and a settling time; then a hold with the tool
still. The holds are sized for the library's keyframe rule
(:class:`~lerobot_scvla.robot.keyframes.KeyframeRule`, counted in recorded frames): every keyframe but
the last holds ``max(still_window, min_gap) + 2`` frames, so its arrival is a pause and the next keyframe is
at least ``min_gap`` frames later; the gripper acts ``ACTION_DELAY`` frames (fewer than ``min_gap``) after
arrival, so arrival and gripper event are one keyframe; the last keyframe holds ``still_window + 1`` frames,
so it is a pause and the episode's last frame merges into it. So the rule finds exactly one keyframe per
demonstrated keyframe, as long as ``still_window + 1 < min_gap`` (the defaults: 13 < 15); otherwise the last
frame is one keyframe more.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.robot.keyframes import KeyframeRule
from lerobot_scvla.sim.keyframe_tasks.base import KeyframeTask
from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7, home_pose
from lerobot_scvla.sim.keyframe_tasks.gripper import FloatingGripper

TIMESTEP = 1.0 / 250.0
"""The physics step of the keyframe tasks (s), as in the suction world."""

RECORD_EVERY = 8
"""Physics steps per recorded frame: 31.25 frames/s, close to a real arm's 30."""

ACTION_DELAY = 4
"""Recorded frames between arriving at a keyframe and acting with the gripper."""

GRIPPER_SETTLE = 0.5
"""Seconds the gripper is given to open or close."""


@dataclass
class Trajectory:
    """A dense trajectory, one row per recorded frame.

    Attributes:
        positions: ``(T, 3)`` tool positions (world, m).
        quaternions: ``(T, 4)`` tool rotations, ``(w, x, y, z)``.
        gaps: ``(T,)`` finger gaps (m).
        joint_values: ``(T,)`` the task joint (rad or m).
        segments: ``(T,)`` the keyframe each frame moves to or holds at.
        arrivals: per keyframe, the frame where its move ended (before the hold).
        arrived: per keyframe, whether the move arrived within tolerance.
    """

    positions: list[NDArray[np.float64]] = field(default_factory=list)
    quaternions: list[NDArray[np.float64]] = field(default_factory=list)
    gaps: list[float] = field(default_factory=list)
    joint_values: list[float] = field(default_factory=list)
    segments: list[int] = field(default_factory=list)
    arrivals: list[int] = field(default_factory=list)
    arrived: list[bool] = field(default_factory=list)

    def __len__(self) -> int:
        """The number of recorded frames."""
        return len(self.gaps)

    def arrays(self) -> dict[str, NDArray[np.float64]]:
        """The recorded columns as arrays."""
        return {
            "positions": np.asarray(self.positions, float).reshape(-1, 3),
            "quaternions": np.asarray(self.quaternions, float).reshape(-1, 4),
            "gaps": np.asarray(self.gaps, float),
            "joint_values": np.asarray(self.joint_values, float),
            "segments": np.asarray(self.segments, float),
        }


@dataclass(frozen=True)
class Episode:
    """One executed episode.

    Attributes:
        success: the task's success after the last keyframe.
        joint_value: the task joint's final value.
        trajectory: the dense trajectory.
        keyframes: the keyframes it ran.
        steps: physics steps taken.
    """

    success: bool
    joint_value: float
    trajectory: Trajectory
    keyframes: list[Keyframe7]
    steps: int


class KeyframeExecutor:
    """Runs keyframes through a gripper, recording every ``record_every`` physics steps.

    Args:
        gripper: the gripper (in the task's scene).
        task: the built task (its joint is recorded).
        rule: the keyframe rule the holds are sized for.
        record_every: physics steps per recorded frame.
    """

    def __init__(
        self,
        gripper: FloatingGripper,
        task: KeyframeTask,
        rule: KeyframeRule | None = None,
        record_every: int = RECORD_EVERY,
    ) -> None:
        self.gripper = gripper
        self.task = task
        self.rule = rule or KeyframeRule()
        self.record_every = record_every
        self._steps = 0
        self._segment = 0
        self.trajectory = Trajectory()

    def _on_step(self) -> None:
        self._steps += 1
        if self._steps % self.record_every == 0:
            self._record()

    def _record(self) -> None:
        pose = self.gripper.tool_pose
        t = self.trajectory
        t.positions.append(np.asarray(pose.p, float))
        t.quaternions.append(np.asarray(pose.q, float))
        t.gaps.append(self.gripper.finger_gap)
        t.joint_values.append(self.task.joint_value)
        t.segments.append(self._segment)

    def _hold(self, frames: int) -> None:
        self.gripper.step(frames * self.record_every, self._on_step)

    def run(self, keyframes: list[Keyframe7], reset: bool = True) -> Episode:
        """Runs ``keyframes`` from the home pose (when ``reset``) and returns the episode."""
        if reset:
            self.gripper.reset(home_pose(), open_gripper=keyframes[0].gripper_open)
        self._steps = 0
        self.trajectory = Trajectory()
        self._record()
        rule = self.rule
        hold = max(rule.still_window, rule.min_gap) + 2
        settle = int(np.ceil(GRIPPER_SETTLE / (self.gripper.scene.get_timestep() * self.record_every)))
        for k, frame in enumerate(keyframes):
            self._segment = k
            result = self.gripper.move_to(frame.pose, speed=frame.speed, on_step=self._on_step)
            self.trajectory.arrivals.append(len(self.trajectory) - 1)
            self.trajectory.arrived.append(result.arrived)
            last = k == len(keyframes) - 1
            if frame.gripper_open == self.gripper.is_closed:
                self._hold(ACTION_DELAY)
                self.gripper.open() if frame.gripper_open else self.gripper.close()
                self._hold(settle)
                self._hold(rule.still_window + 1 if last else hold)
            else:
                self._hold(rule.still_window + 1 if last else hold)
        return Episode(self.task.success(), self.task.joint_value, self.trajectory, keyframes, self._steps)


__all__ = [
    "ACTION_DELAY",
    "GRIPPER_SETTLE",
    "RECORD_EVERY",
    "TIMESTEP",
    "Episode",
    "KeyframeExecutor",
    "Trajectory",
]
