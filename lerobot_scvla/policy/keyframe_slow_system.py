"""The keyframe tasks' slow system: after every keyframe, detection; after a "no", its cause and a new one.

A keyframe task (``sapien_keyframes``, a 7-DoF action) is a sequence: nothing is restored after a keyframe,
and most faulty keyframes are harmless (the next absolute keyframe recovers them; docs/keyframe_tasks.md).
So after every keyframe the policy asks its own model, on the view before the keyframe, the view after it and
the keyframe it sent, whether **the task can still be finished from here** (detection, trained on
``scvla-build-keyframe-faults``' labels). On "yes" the fast system predicts the next keyframe from the view
now. On "no" it asks the cause (position, rotation or the gripper) and the correction prompt (the failed
keyframe and its cause, on the views before and after it: where the gripper and the part are now) for the
corrected keyframe, which is sent instead: the fault dataset's answer is the demonstrator's keyframe, valid
from wherever the failed one left the part.

Each correction spends one keyframe of the episode's budget (the env's ``keyframe.max``: the demonstrator's
count + 3). ``--policy.slow.max_corrections`` caps the corrections per episode; with ``0`` the policy is the
fast system alone on the same budget (the equal-budget Fast row).

With the grasp expert (``--policy.experts.name=grasp``, the env's depth), a corrected keyframe that
**grasps** (it closes the gripper the rejected keyframe left open, or re-does a rejected grasp: a keyframe
that closed the gripper the one before it left open) is placed by the expert: the corrected keyframe's
orientation and, within the expert's radius of its point, the expert's contact point
(:func:`~lerobot_scvla.policy.keyframe_grasping.place_grasp`: its pre-grasp is sent now, its grasp and its
pull after it unchecked, as one move; then the model's keyframes move with the held part until the
release); where it finds no grasp near the model's point, it searches near the episode's last grasp sent
(the model's orientation still). ``--policy.ablations.correct_with=candidate`` (the ablation "the expert
corrects alone") places the expert's grasp near a rejected grasp instead, the correction prompt not asked;
where the expert finds no grasp, the model's corrected keyframe is sent as it is. Without the grasp expert
no expert is asked (the default).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.grasp import GraspExpert
from lerobot_scvla.policy.keyframe_grasping import (
    EXPERT_PRE_GRASP,
    is_grasp,
    is_open,
    place_grasp,
    release_hold,
)
from lerobot_scvla.policy.slow_system import ModelSlowSystem, SlowObservation
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.rollout_log import CORRECTION
from lerobot_scvla.schema import FailureCause

NO_GRASP_FOUND = "the expert found no grasp"
"""A correction's decision suffix where the grasp expert found none near it (sent as the model gave it)."""

ON_TRACK = "on track"
"""The trace's decision when detection says the task can still finish (the fast system goes on)."""


@dataclass
class KeyframeMemory:
    """What the policy keeps of one env's episode between keyframes.

    Attributes:
        front: the view the last keyframe started from (the model's image tensor), or ``None``.
        action: the last keyframe sent, normalized (the pose and the gripper), or ``None``.
        corrections: corrections sent so far this episode (with Fast-then-Experts: the expert's grasps).
        spent: keyframes of the episode's budget the corrections took beyond the plan (a correction re-does
            its rejected keyframe; an expert's pre-grasp adds one): the fast prompt's step is the env's
            keyframe index less these.
        pending: a keyframe to send next, as it is (Fast-then-Experts: the expert's grasp after its
            pre-grasp), or ``None``.
        offset: while a part placed by the expert is held, how far (scene units) the fast system's keyframes
            move with it, or ``None``.
        held: the expert's pull of the part it placed a grasp on (scene units), until it is sent, or ``None``.
        grasp_sent: whether the last keyframe sent was a grasp (closed the gripper the one before left open).
        last_grasp: the episode's last grasp sent (normalized), or ``None``.
    """

    front: torch.Tensor | None = None
    action: NDArray[np.float64] | None = None
    corrections: int = 0
    spent: int = 0
    pending: NDArray[np.float64] | None = None
    offset: NDArray[np.float64] | None = None
    held: NDArray[np.float64] | None = None
    grasp_sent: bool = False
    last_grasp: NDArray[np.float64] | None = None

    def observed(self, obs: SlowObservation, front: torch.Tensor) -> SlowObservation:
        """``obs`` with the view before the last keyframe, the view now (``front``) and the keyframe sent.

        Raises:
            ValueError: before the first keyframe (nothing to check yet).
        """
        if self.front is None or self.action is None:
            raise ValueError("No keyframe has been sent in this episode yet; there is nothing to check.")
        obs.images = {prompts.FRONT_IMAGE: self.front, prompts.END_STATE_IMAGE: front}
        obs.executed_pose = obs.normalizer.unnormalize(self.action[:POSE_DIM])
        obs.executed_gripper_open = is_open(self.action) if len(self.action) > POSE_DIM else None
        return obs


@dataclass
class KeyframeDecision:
    """The decision after one keyframe: a corrected keyframe, or ``None`` (the fast system's next one)."""

    action: NDArray[np.float64] | None
    reason: str


class KeyframeSlowSystem(ModelSlowSystem):
    """Detection, cause and correction of keyframes, asked of the policy's model (see the module docstring).

    It keeps :class:`ModelSlowSystem`'s attempt-based :meth:`step` for envs with attempts.
    """

    name = "slow"

    def after_keyframe(self, obs: SlowObservation, memory: KeyframeMemory) -> KeyframeDecision:
        """What to send after the keyframe ``memory`` holds, seen in ``obs``.

        Args:
            obs: ``images`` holds ``front`` (the view before the keyframe) and ``end_state`` (the view now);
                ``executed_pose`` the keyframe's pose in scene units.
            memory: the episode's memory (its ``corrections`` is updated).
        """
        if memory.corrections >= self.settings.max_corrections:
            return KeyframeDecision(None, "no correction left")
        if obs.executed_pose is None:
            raise ValueError("Keyframe detection needs the keyframe the policy sent (its pose).")
        if self.detect(obs, obs.executed_pose):
            return KeyframeDecision(None, ON_TRACK)
        cause = self.cause(obs, obs.executed_pose)
        release_hold(memory)  # whatever the expert placed before, this correction replaces
        memory.spent += 1  # the correction re-does the rejected keyframe
        grasp_expert = isinstance(self.expert, GraspExpert)
        reason = f"{CORRECTION} {memory.corrections + 1} ({cause.word})"
        if grasp_expert and memory.grasp_sent and self.settings.correct_with == "candidate":
            self.trace.answers[prompts.CORRECT] = "candidate"
            pre = place_grasp(self.expert, obs, obs.executed_pose, -1.0, memory, self.trace)
            if pre is not None:
                return KeyframeDecision(pre, f"{reason}; {EXPERT_PRE_GRASP}")
        action = self.correct_keyframe(obs, obs.executed_pose, cause)
        if grasp_expert and (is_grasp(action, memory.action) or (memory.grasp_sent and not is_open(action))):
            meant = obs.normalizer.unnormalize(action[:POSE_DIM])
            pre = place_grasp(self.expert, obs, meant, action[POSE_DIM], memory, self.trace)
            if pre is None and memory.last_grasp is not None:  # near the episode's last grasp instead
                last = obs.normalizer.unnormalize(memory.last_grasp[:POSE_DIM])
                meant[pose_lib.POINT] = last[pose_lib.POINT]
                pre = place_grasp(self.expert, obs, meant, action[POSE_DIM], memory, self.trace)
            if pre is not None:
                return KeyframeDecision(pre, f"{reason}; {EXPERT_PRE_GRASP}")
            reason = f"{reason}; {NO_GRASP_FOUND}"
        memory.corrections += 1
        return KeyframeDecision(action, reason)

    def correct_keyframe(
        self, obs: SlowObservation, failed_pose: NDArray[np.float64], cause: FailureCause
    ) -> NDArray[np.float64]:
        """The corrected keyframe, normalized (the pose and the gripper: the answer's own gripper word).

        An unparsable free answer repeats the failed keyframe's pose with the gripper open.
        """
        if cause not in prompts.KEYFRAME_CAUSES:
            cause = FailureCause.POSITION
        bins = obs.normalizer.bins(failed_pose)
        text = prompts.render_keyframe_correct_prompt(obs.task, bins, cause, self.settings.gripper(obs))
        result = self._ask(prompts.CORRECT, text, obs)
        if not result.parsed:
            return np.append(obs.normalizer.normalize(failed_pose), 1.0)
        return pose_text.answer_values(result.values)  # type: ignore[arg-type]


def keyframe_slow_system(system: object, name: str) -> KeyframeSlowSystem:
    """``system`` if it is the keyframe slow system.

    Raises:
        ValueError: naming the flag, for another slow system (``--policy.ablations.slow_system=name``).
    """
    if not isinstance(system, KeyframeSlowSystem):
        raise ValueError(
            "Keyframe tasks take --policy.ablations.slow_system=model (detection, cause and correction "
            f"after every keyframe), not {name!r}; --policy.slow.max_corrections=0 runs the fast system "
            "alone."
        )
    return system


__all__ = [
    "NO_GRASP_FOUND",
    "ON_TRACK",
    "KeyframeDecision",
    "KeyframeMemory",
    "KeyframeSlowSystem",
    "keyframe_slow_system",
]
