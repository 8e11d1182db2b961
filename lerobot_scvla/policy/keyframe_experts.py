"""The keyframe tasks' "Fast-then-Experts" row: the fast system's keyframes, each grasp placed by the expert.

``--policy.ablations.slow_system=fast_then_experts`` on ``sapien_keyframes`` (a 7-DoF action), with a grasp
expert (``--policy.experts.name=grasp``, the env's ``--env.depth=true``). No detection and no cause: every
keyframe the fast system answers that **closes the gripper its previous keyframe left open** (a grasp; the
first keyframe of an episode never is one: the push tasks close the gripper on their way from home) is handed
to the expert as the grasp it meant, and the expert's best grasp near it is sent instead, after a pre-grasp
:data:`PRE_GRASP_DISTANCE` back along its approach with the fingers open (so the fingers arrive along the
approach, not sideways through the part; it spends one keyframe of the episode's budget). While the part is
held, the first keyframe after the grasp is the expert's pull (:meth:`GraspExpert.pull`, aimed from the view
the grasp was placed in, before the fingers hide the surface around the part: its stroke along the outward
normal of the surface the part sticks out of, the grasp's orientation, the fast keyframe's gripper command);
where depth gives no direction, and for later keyframes while the part is held, the fast system's
keyframes move by the grasp's offset (it meant them for the part where it thought it was), until one opens
the gripper (the release). Where the expert finds no grasp, the fast keyframe is sent as it is. What the
model adds to the expert is every keyframe but the grasp's point and the pull's direction: the row to beat
for the slow system's own correction.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import override

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.grasp import GraspExpert
from lerobot_scvla.policy.configuration_blocks import FAST_THEN_EXPERTS
from lerobot_scvla.policy.keyframe_slow_system import KeyframeMemory
from lerobot_scvla.policy.slow_system import (
    EpisodeState,
    FastThenExpertsSlowSystem,
    SlowDecision,
    SlowObservation,
)
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.schema import FailureCause

PRE_GRASP_DISTANCE = 0.06
"""How far back along its approach the expert's pre-grasp is from its grasp (m)."""

FAST = "fast"

EXPERT_PRE_GRASP, EXPERT_GRASP, EXPERT_PULL = (
    "the expert's pre-grasp",
    "the expert's grasp",
    "the expert's pull",
)
NO_GRASP = "fast grasp (the expert found none)"
MOVED_WITH_PART = "fast keyframe, moved with the held part"
"""The rollout log's decisions of the row (the trace's ``decision``)."""

GRASP_MOVE = "grasp.moved_m"
"""The trace's score key of how far the expert moved the fast system's grasp (m)."""

PULL_AIMED = "pull.aimed"
"""The trace's score key (1 or 0) of whether depth gave the pull's direction when the grasp was placed."""


def is_open(action: NDArray[np.float64]) -> bool:
    """Whether a normalized keyframe's gripper command is open (+1 open, -1 closed)."""
    return bool(action[POSE_DIM] > 0)


class KeyframeFastThenExperts(FastThenExpertsSlowSystem):
    """The fast system's keyframes with the expert's grasps (see the module docstring).

    ``--policy.slow.max_corrections`` caps the grasps the expert places per episode.
    """

    name = FAST_THEN_EXPERTS

    def next_keyframe(
        self, obs: SlowObservation, memory: KeyframeMemory, fast: Callable[[], NDArray[np.float64]]
    ) -> tuple[NDArray[np.float64], str]:
        """The next keyframe (normalized, with the gripper) and which system gave it.

        Args:
            obs: what the robot sees now (depth and intrinsics for the expert).
            memory: the episode's memory (the pending grasp and the held part's offset are kept there).
            fast: asks the fast system for its next keyframe.
        """
        if memory.pending is not None:
            action, memory.pending = memory.pending, None
            self.trace.decision = EXPERT_GRASP
            return action, self.name
        action = np.asarray(fast(), np.float64)
        if memory.offset is not None:
            return self._holding(action, obs, memory), self.name
        grasp = not is_open(action) and memory.action is not None and is_open(memory.action)
        if not grasp or memory.corrections >= self.settings.max_corrections:
            return action, FAST
        meant = obs.normalizer.unnormalize(action[:POSE_DIM])
        if pose_lib.is_stop(meant):  # no direction to grasp along
            return action, FAST
        feedback = self.expert.propose(FailureCause.POSITION, obs, meant, 1)
        self.trace.expert_calls.extend(feedback.calls)
        if not len(feedback) or np.allclose(feedback.poses[0], meant):
            self.trace.decision = NO_GRASP
            return action, FAST
        placed = feedback.poses[0]
        memory.offset = placed[pose_lib.POINT] - meant[pose_lib.POINT]
        # the pull is aimed now, while the fingers hide nothing of the surface around the part
        memory.held = self.expert.pull(obs, placed) if isinstance(self.expert, GraspExpert) else None
        self.trace.scores[GRASP_MOVE] = float(np.linalg.norm(memory.offset))
        self.trace.scores[PULL_AIMED] = float(memory.held is not None)
        memory.pending = np.append(obs.normalizer.normalize(placed), action[POSE_DIM])
        memory.corrections += 1
        pre = placed.copy()
        pre[pose_lib.POINT] -= PRE_GRASP_DISTANCE * pose_lib.orthonormalize(placed)[pose_lib.UP]
        self.trace.answers[prompts.CORRECT] = "candidate"
        self.trace.decision = EXPERT_PRE_GRASP
        return np.append(obs.normalizer.normalize(pre), 1.0), self.name

    def _holding(
        self, action: NDArray[np.float64], obs: SlowObservation, memory: KeyframeMemory
    ) -> NDArray[np.float64]:
        """The fast keyframe after the expert's grasp: the expert's pull first, then moved with the part."""
        pull, offset, memory.held = memory.held, memory.offset, None
        if is_open(action):  # the release: later keyframes are the fast system's own
            memory.offset = None
        if pull is not None:
            self.trace.decision = EXPERT_PULL
            return np.append(obs.normalizer.normalize(pull), action[POSE_DIM:])
        self.trace.decision = MOVED_WITH_PART
        return self._moved(action, offset, obs)

    @staticmethod
    def _moved(
        action: NDArray[np.float64], offset: NDArray[np.float64], obs: SlowObservation
    ) -> NDArray[np.float64]:
        pose = obs.normalizer.unnormalize(action[:POSE_DIM])
        pose[pose_lib.POINT] += offset
        return np.append(obs.normalizer.normalize(pose), action[POSE_DIM:])

    @override
    def step(self, obs: SlowObservation, state: EpisodeState) -> SlowDecision:
        """Refuses: the attempt-based interface is not for keyframes (:meth:`next_keyframe` is)."""
        raise ValueError(
            "The keyframe Fast-then-Experts row runs on keyframe tasks (a 7-DoF action, sapien_keyframes); "
            "for attempt-based envs the policy uses FastThenExpertsSlowSystem."
        )


__all__ = [
    "EXPERT_GRASP",
    "EXPERT_PRE_GRASP",
    "EXPERT_PULL",
    "GRASP_MOVE",
    "MOVED_WITH_PART",
    "NO_GRASP",
    "PULL_AIMED",
    "PRE_GRASP_DISTANCE",
    "KeyframeFastThenExperts",
    "is_open",
]
