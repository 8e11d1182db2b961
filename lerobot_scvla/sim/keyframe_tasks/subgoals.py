"""Each demonstrator keyframe's sub-goal, and whether the physical state after a keyframe reached it.

The slow system of the keyframe tasks asks after every keyframe whether it did what it was for (its
detection, as PerAct-style keyframes have no other signal before the episode ends). The simulator answers
the same question for training samples, from the state alone:

* ``move`` (``approach``, ``pre_grasp``, ``pre_push``, ``retreat``): the tool is where the demonstrator's
  keyframe puts it (within :data:`MOVE_TOLERANCE` m and :data:`MOVE_TOLERANCE_DEG`), not merely where the
  executed keyframe went, with the gripper open or closed as it commands;
* ``grasp``: both fingers touch the moving part (the stick, the charger) after the gripper closed;
* ``pull`` (``pull_release``): the part is out past the task's success threshold;
* ``push`` (``push_k`` of ``n``): the panel is within :data:`PUSH_SLACK` of the push's target angle
  (``start * (1 - k / n)``, the demonstrator's arc); the last push must meet the task's success condition.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld
from lerobot_scvla.sim.keyframe_tasks.physics import pose_matrix

MOVE, GRASP, PULL, PUSH = "move", "grasp", "pull", "push"
ROLES = (MOVE, GRASP, PULL, PUSH)

MOVE_TOLERANCE = 0.01
"""How far (m) the tool may end from a move keyframe's intended position."""

MOVE_TOLERANCE_DEG = 10.0
"""How far (degrees) the tool may end from a move keyframe's intended rotation."""

PUSH_SLACK = 0.15
"""How far (rad) a panel may stay above a push's target angle for the push to count as done."""


def keyframe_role(label: str) -> str:
    """The sub-goal kind of a demonstrator keyframe's label (``grasp``, ``push_2``, ``retreat``, ...)."""
    if label == "grasp":
        return GRASP
    if label.startswith("pull"):
        return PULL
    if label.startswith("push_"):
        return PUSH
    return MOVE


@dataclass(frozen=True)
class SubgoalCheck:
    """The simulator's reading of one executed keyframe.

    Attributes:
        role: the keyframe's sub-goal kind (:data:`ROLES`).
        reached: whether the state after it meets its sub-goal.
        arrived: whether the move arrived.
        joint_before: the task joint before the keyframe (rad or m).
        joint_after: the task joint after it.
        grasping: whether both fingers touch the moving part after it.
    """

    role: str
    reached: bool
    arrived: bool
    joint_before: float
    joint_after: float
    grasping: bool


def push_target(plan: list[Keyframe7], index: int, start_angle: float) -> float:
    """The panel angle push ``plan[index]`` drives to: ``start * (1 - k / n)`` for ``push_k`` of ``n``."""
    pushes = [kf.label for kf in plan if kf.label.startswith("push_")]
    k = int(plan[index].label.removeprefix("push_"))
    return start_angle * (1.0 - k / len(pushes))


def check_subgoal(
    world: KeyframeWorld, plan: list[Keyframe7], index: int, arrived: bool, joint_before: float
) -> SubgoalCheck:
    """Whether keyframe ``plan[index]``'s sub-goal holds in ``world`` now (just after executing it).

    Args:
        world: the world the keyframe (or a faulty version of it) was executed in.
        plan: the demonstrator's keyframes of the loaded task.
        index: which keyframe's sub-goal to check.
        arrived: what :meth:`KeyframeWorld.execute` returned.
        joint_before: the task joint before the keyframe.
    """
    task = world.task
    if task is None:
        raise RuntimeError("No task is loaded: call KeyframeWorld.load(name, seed) first.")
    role = keyframe_role(plan[index].label)
    grasping = bool(world.gripper.is_grasping(task.moving_link))
    joint = task.joint_value
    if role == GRASP:
        reached = grasping
    elif role == PULL:
        reached = task.success()
    elif role == PUSH:
        last = index == max(i for i, kf in enumerate(plan) if kf.label.startswith("push_"))
        target = push_target(plan, index, float(task.geometry.start_angle))
        reached = task.success() if last else joint <= target + PUSH_SLACK
    else:
        goal = plan[index]
        there = world.gripper.error_to(pose_matrix(goal.pose), MOVE_TOLERANCE, MOVE_TOLERANCE_DEG)
        reached = arrived and there.arrived and world.gripper.is_closed != goal.gripper_open
    return SubgoalCheck(role, bool(reached), bool(arrived), float(joint_before), float(joint), grasping)


__all__ = [
    "GRASP",
    "MOVE",
    "MOVE_TOLERANCE",
    "MOVE_TOLERANCE_DEG",
    "PULL",
    "PUSH",
    "PUSH_SLACK",
    "ROLES",
    "SubgoalCheck",
    "check_subgoal",
    "keyframe_role",
    "push_target",
]
