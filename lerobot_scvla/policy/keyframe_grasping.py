"""The grasp expert's part in a keyframe episode: it places a grasp, aims its pull, and the part is held.

Shared by the two keyframe slow systems that ask the grasp expert (``--policy.experts.name=grasp``): the
Fast-then-Experts row (every grasp the fast system answers; :mod:`~lerobot_scvla.policy.keyframe_experts`)
and the self-correcting slow system (the grasp of a rejected grasp's correction;
:mod:`~lerobot_scvla.policy.keyframe_slow_system`).

:func:`place_grasp` hands the grasp a keyframe meant to the expert and answers the expert's pre-grasp,
:data:`PRE_GRASP_DISTANCE` back along its approach with the fingers open (so the fingers arrive along the
approach, not sideways through the part; it spends one keyframe of the episode's budget); the grasp itself
is kept in the episode's memory to be sent next, and the pull is aimed now (:meth:`GraspExpert.pull`: after
the grasp the fingers hide the surface around the part). :func:`holding_keyframe` is the keyframe after it:
the pull, else (no pull direction, or later keyframes while the part is held) the model's keyframe moved by
the grasp's offset (the model meant it for the part where it thought it was), until one opens the gripper.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.experts.base import Expert
from lerobot_scvla.experts.grasp import GraspExpert
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.schema import FailureCause

if TYPE_CHECKING:
    from lerobot_scvla.policy.keyframe_slow_system import KeyframeMemory
    from lerobot_scvla.policy.slow_system import PoseNormalizer, SlowObservation, SlowTrace

PRE_GRASP_DISTANCE = 0.06
"""How far back along its approach the expert's pre-grasp is from its grasp (m)."""

EXPERT_PRE_GRASP, EXPERT_GRASP, EXPERT_PULL = (
    "the expert's pre-grasp",
    "the expert's grasp",
    "the expert's pull",
)
MOVED_WITH_PART = "fast keyframe, moved with the held part"
"""The rollout log's decisions (the trace's ``decision``; a correction's carries it after its own)."""

GRASP_MOVE = "grasp.moved_m"
"""The trace's score key of how far the expert moved the grasp it was given (m)."""

PULL_AIMED = "pull.aimed"
"""The trace's score key (1 or 0) of whether depth gave the pull's direction when the grasp was placed."""


def is_open(action: NDArray[np.float64]) -> bool:
    """Whether a normalized keyframe's gripper command is open (+1 open, -1 closed)."""
    return bool(action[POSE_DIM] > 0)


def is_grasp(action: NDArray[np.float64], previous: NDArray[np.float64] | None) -> bool:
    """Whether keyframe ``action`` closes the gripper the ``previous`` one left open (a grasp).

    The first keyframe of an episode (no ``previous``) never is one: the push tasks close the gripper on
    their way from home.
    """
    return previous is not None and is_open(previous) and not is_open(action)


def place_grasp(
    expert: Expert,
    obs: SlowObservation,
    meant: NDArray[np.float64],
    gripper: float,
    memory: KeyframeMemory,
    trace: SlowTrace,
) -> NDArray[np.float64] | None:
    """The expert's pre-grasp for the grasp ``meant`` (normalized, open), or ``None`` where it finds none.

    The expert's grasp (with the ``gripper`` command) is kept in ``memory.pending``, how far it moved from
    ``meant`` in ``memory.offset``, its pull in ``memory.held``; one correction is counted, and the pre-grasp
    as one keyframe spent.

    Args:
        expert: the grasp expert (another expert's candidate is sent too, without a pull).
        obs: what the robot sees now (depth and intrinsics for the expert).
        meant: the grasp asked for, scene units.
        gripper: the grasp's gripper command (normalized; closed).
        memory: the episode's memory.
        trace: the decision's trace (expert calls and scores).
    """
    if pose_lib.is_stop(meant):  # no direction to grasp along
        return None
    feedback = expert.propose(FailureCause.POSITION, obs, meant, 1)
    trace.expert_calls.extend(feedback.calls)
    if not len(feedback) or np.allclose(feedback.poses[0], meant):
        return None
    placed = feedback.poses[0]
    memory.offset = placed[pose_lib.POINT] - meant[pose_lib.POINT]
    memory.held = expert.pull(obs, placed) if isinstance(expert, GraspExpert) else None
    trace.scores[GRASP_MOVE] = float(np.linalg.norm(memory.offset))
    trace.scores[PULL_AIMED] = float(memory.held is not None)
    memory.pending = np.append(obs.normalizer.normalize(placed), gripper)
    memory.corrections += 1
    memory.spent += 1
    pre = placed.copy()
    pre[pose_lib.POINT] -= PRE_GRASP_DISTANCE * pose_lib.orthonormalize(placed)[pose_lib.UP]
    return np.append(obs.normalizer.normalize(pre), 1.0)


def pending_grasp(memory: KeyframeMemory, trace: SlowTrace) -> NDArray[np.float64] | None:
    """The expert's grasp placed with the last keyframe (its pre-grasp), to send now as it is, or ``None``."""
    action, memory.pending = memory.pending, None
    if action is not None:
        trace.decision = EXPERT_GRASP
    return action


def holding_keyframe(
    action: NDArray[np.float64], normalizer: PoseNormalizer, memory: KeyframeMemory, trace: SlowTrace
) -> NDArray[np.float64]:
    """The keyframe to send for the model's ``action`` while the part the expert placed a grasp on is held.

    The expert's pull first (with ``action``'s gripper command), then ``action`` moved by the grasp's
    offset; a keyframe that opens the gripper (the release) ends the hold.
    """
    pull, offset, memory.held = memory.held, memory.offset, None
    if is_open(action):  # the release: later keyframes are the model's own
        memory.offset = None
    if pull is not None:
        trace.decision = EXPERT_PULL
        return np.append(normalizer.normalize(pull), action[POSE_DIM:])
    trace.decision = MOVED_WITH_PART
    pose = normalizer.unnormalize(action[:POSE_DIM])
    if offset is not None:
        pose[pose_lib.POINT] += offset
    return np.append(normalizer.normalize(pose), action[POSE_DIM:])


def release_hold(memory: KeyframeMemory) -> None:
    """Forgets the expert's grasp and pull (a correction replaced them)."""
    memory.pending = memory.offset = memory.held = None


__all__ = [
    "EXPERT_GRASP",
    "EXPERT_PRE_GRASP",
    "EXPERT_PULL",
    "GRASP_MOVE",
    "MOVED_WITH_PART",
    "PRE_GRASP_DISTANCE",
    "PULL_AIMED",
    "holding_keyframe",
    "is_grasp",
    "is_open",
    "pending_grasp",
    "place_grasp",
    "release_hold",
]
