"""The keyframe tasks' "Fast-then-Experts" row: the fast system's keyframes, each grasp placed by the expert.

``--policy.ablations.slow_system=fast_then_experts`` on ``sapien_keyframes`` (a 7-DoF action), with a grasp
expert (``--policy.experts.name=grasp``, the env's ``--env.depth=true``). No detection and no cause: every
keyframe the fast system answers that **closes the gripper its previous keyframe left open** (a grasp,
:func:`~lerobot_scvla.policy.keyframe_grasping.is_grasp`) is handed to the expert as the grasp it meant, and
the expert's best grasp near it is sent instead, after its pre-grasp; the pull after it is the expert's, and
the fast keyframes move with the held part until the release
(:mod:`~lerobot_scvla.policy.keyframe_grasping`). Where the expert finds no grasp, the fast keyframe is sent
as it is. What the model adds to the expert is every keyframe but the grasp's point and the pull's direction:
the row to beat for the slow system's own correction.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import override

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.policy.configuration_blocks import FAST_THEN_EXPERTS
from lerobot_scvla.policy.keyframe_grasping import (
    EXPERT_PRE_GRASP,
    holding_keyframe,
    is_grasp,
    pending_grasp,
    place_grasp,
)
from lerobot_scvla.policy.keyframe_slow_system import KeyframeMemory
from lerobot_scvla.policy.slow_system import (
    EpisodeState,
    FastThenExpertsSlowSystem,
    SlowDecision,
    SlowObservation,
)
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.pose import POSE_DIM

FAST = "fast"
"""The rollout log's system of a keyframe the fast system gave as it is."""

NO_GRASP = "fast grasp (the expert found none)"
"""The rollout log's decision where the expert found no grasp near the fast one."""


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
        grasp = pending_grasp(memory, self.trace)
        if grasp is not None:
            return grasp, self.name
        action = np.asarray(fast(), np.float64)
        if memory.offset is not None:
            return holding_keyframe(action, obs.normalizer, memory, self.trace), self.name
        if not is_grasp(action, memory.action) or memory.corrections >= self.settings.max_corrections:
            return action, FAST
        meant = obs.normalizer.unnormalize(action[:POSE_DIM])
        if pose_lib.is_stop(meant):  # no direction to grasp along
            return action, FAST
        pre = place_grasp(self.expert, obs, meant, action[POSE_DIM], memory, self.trace)
        if pre is None:
            self.trace.decision = NO_GRASP
            return action, FAST
        self.trace.answers[prompts.CORRECT] = "candidate"
        self.trace.decision = EXPERT_PRE_GRASP
        return pre, self.name

    @override
    def step(self, obs: SlowObservation, state: EpisodeState) -> SlowDecision:
        """Refuses: the attempt-based interface is not for keyframes (:meth:`next_keyframe` is)."""
        raise ValueError(
            "The keyframe Fast-then-Experts row runs on keyframe tasks (a 7-DoF action, sapien_keyframes); "
            "for attempt-based envs the policy uses FastThenExpertsSlowSystem."
        )


__all__ = ["FAST", "NO_GRASP", "KeyframeFastThenExperts"]
