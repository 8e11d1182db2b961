"""One keyframe decision of the SC-VLA policy on keyframe tasks (a 7-DoF action, ``sapien_keyframes``).

:func:`decide_keyframe` is :meth:`SCVLAPolicy.select_action`'s keyframe half: the fast system gives keyframe
0; after every later keyframe the slow system it was built with decides (the self-correcting one:
:mod:`~lerobot_scvla.policy.keyframe_slow_system`; the Fast-then-Experts row:
:mod:`~lerobot_scvla.policy.keyframe_experts`), and every decision goes to the rollout log.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from lerobot_scvla import keys
from lerobot_scvla.policy.keyframe_experts import FAST, KeyframeFastThenExperts
from lerobot_scvla.policy.keyframe_grasping import holding_keyframe, is_grasp, pending_grasp
from lerobot_scvla.policy.keyframe_slow_system import KeyframeMemory, keyframe_slow_system
from lerobot_scvla.policy.rollout_logging import batch_int

if TYPE_CHECKING:
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy


def decide_keyframe(policy: SCVLAPolicy, batch: dict[str, Any], i: int) -> np.ndarray:
    """Env ``i``'s next keyframe, normalized (the pose and the gripper).

    Args:
        policy: the policy (its slow system, fast system, per-env keyframe memory and rollout log).
        batch: the pre-processed observation batch.
        i: the env's row.
    """
    start = time.perf_counter()
    index = batch_int(batch.get(keys.OBS_KEYFRAME_INDEX), i, 0)
    trace = policy.slow_system.begin()
    memory = policy.keyframe_memory.get(i)
    if index <= 0 or memory is None:
        memory = policy.keyframe_memory[i] = KeyframeMemory()
    front = batch[policy.config.front_key][i]

    def fast() -> np.ndarray:
        return policy.fast_pose(batch, i, trace, spent=memory.spent)

    if isinstance(policy.slow_system, KeyframeFastThenExperts):
        obs = policy.slow_observation(batch, i, attempt=index)
        action, system = policy.slow_system.next_keyframe(obs, memory, fast)
    else:
        action, system = _checked_keyframe(policy, batch, i, index, memory, front, fast)
    memory.grasp_sent = is_grasp(action, memory.action)
    if memory.grasp_sent:
        memory.last_grasp = np.asarray(action, np.float64).copy()
    memory.front, memory.action = front.detach().clone(), np.asarray(action, np.float64).copy()
    if policy.rollout_log is not None:
        policy.rollout_log.record(batch, i, index, system, trace, action, time.perf_counter() - start)
    return action


def _checked_keyframe(
    policy: SCVLAPolicy,
    batch: dict[str, Any],
    i: int,
    index: int,
    memory: KeyframeMemory,
    front: torch.Tensor,
    fast: Callable[[], np.ndarray],
) -> tuple[np.ndarray, str]:
    """The correction of a rejected keyframe, else the fast one (the self-correcting slow system).

    A correction the grasp expert placed is sent as one move: its pre-grasp, its grasp and its pull, the
    last two unchecked (after the grasp the fingers hide the part; detection judges the pull's outcome).
    While the part it placed a grasp on is held, the fast keyframes after a "yes" move with the part.
    """
    trace, name = policy.slow_system.trace, policy.slow_system.name
    grasp = pending_grasp(memory, trace)
    if grasp is not None:
        return grasp, name
    checks = memory.front is not None and memory.action is not None and policy.config.slow.max_corrections > 0
    if not checks and memory.offset is None:  # the fast system alone (the Fast row): nothing else to read
        return fast(), FAST
    obs = policy.slow_observation(batch, i, attempt=index)
    if memory.held is not None:
        return holding_keyframe(fast(), obs.normalizer, memory, trace), name
    if checks:
        checker = keyframe_slow_system(policy.slow_system, policy.config.ablations.slow_system)
        decision = checker.after_keyframe(memory.observed(obs, front), memory)
        trace.decision = decision.reason
        if decision.action is not None:
            return decision.action, name
    reason = trace.decision
    action = fast()
    if memory.offset is not None:
        action = holding_keyframe(action, obs.normalizer, memory, trace)
        trace.decision = f"{reason}; {trace.decision}" if reason else trace.decision
        return action, name
    trace.decision = f"{reason}; fast keyframe" if reason else trace.decision
    return action, FAST


__all__ = ["decide_keyframe"]
