"""Faulty keyframes: a demonstration with one keyframe perturbed, executed and labelled by the simulator.

The keyframe tasks' failure and correction samples (detection of a keyframe's sub-goal, its cause, the
corrected keyframe) come from perturbed demonstrations: the scripted demonstrator's keyframes ``0 .. k - 1``
run as they are, keyframe ``k`` runs with one fault, and :func:`~.subgoals.check_subgoal` reads from the
physical state whether keyframe ``k`` still did what it was for. A fault is one of

* ``position``: the tool point moved by :attr:`FaultSizes.position` (uniform, m) in a uniformly drawn
  direction;
* ``rotation``: the tool frame turned by :attr:`FaultSizes.rotation` (uniform, degrees) about a uniformly
  drawn axis through the tool point;
* ``gripper``: the keyframe's gripper command flipped; at a grasp that is a missed grasp (the fingers stay
  open). A release can only come at the end of a keyframe, and every task's pull keyframe releases at its
  end, so these tasks have no separate "released early" fault: opening before the pull is the missed grasp.

A fault that leaves the sub-goal reached is a success sample of that keyframe (detection's "done"), not a
failure. The answer of a failure sample is the demonstrator's keyframe ``k``: the scene is not restored
after a failed keyframe (the env's contract), and each demonstrator keyframe is a pose on the part's
ground truth that does not depend on how far a failed one got (a push along the arc, a grasp of the part at
rest), so it is what the next keyframe should be.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum

import numpy as np
from scipy.spatial.transform import Rotation

from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7, demonstrate
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import KeyframeWorld
from lerobot_scvla.sim.keyframe_tasks.subgoals import SubgoalCheck, check_subgoal


class KeyframeFault(StrEnum):
    """What was wrong with a faulty keyframe (the cause a failure sample is labelled with)."""

    POSITION = "position"
    ROTATION = "rotation"
    GRIPPER = "gripper"


POSITION_OFFSET = (0.02, 0.05)
"""A position fault's distance range (m): a grasp or push this far off misses a 1.5-5 cm part."""

ROTATION_OFFSET = (25.0, 50.0)
"""A rotation fault's angle range (degrees)."""


@dataclass(frozen=True)
class FaultSizes:
    """How large the drawn faults are (uniform ranges).

    Attributes:
        position: a position fault's distance range (m).
        rotation: a rotation fault's angle range (degrees).
    """

    position: tuple[float, float] = POSITION_OFFSET
    rotation: tuple[float, float] = ROTATION_OFFSET

    def __post_init__(self) -> None:
        for name, (lo, hi) in (("position", self.position), ("rotation", self.rotation)):
            if not 0 <= lo <= hi:
                raise ValueError(f"The {name} fault range must satisfy 0 <= min <= max, got ({lo}, {hi}).")


DEFAULT_SIZES = FaultSizes()


def _unit(rng: np.random.Generator) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def faulty_keyframe(
    keyframe: Keyframe7,
    fault: KeyframeFault | str,
    rng: np.random.Generator,
    sizes: FaultSizes = DEFAULT_SIZES,
) -> Keyframe7:
    """``keyframe`` with one fault of kind ``fault`` (size from ``sizes``) drawn from ``rng`` (the module)."""
    fault = KeyframeFault(fault)
    if fault is KeyframeFault.POSITION:
        shift = rng.uniform(*sizes.position) * _unit(rng)
        return replace(keyframe, position=keyframe.position + shift, label=f"{keyframe.label}/position")
    if fault is KeyframeFault.ROTATION:
        turn = Rotation.from_rotvec(np.deg2rad(rng.uniform(*sizes.rotation)) * _unit(rng)).as_matrix()
        return replace(keyframe, rotation=turn @ keyframe.rotation, label=f"{keyframe.label}/rotation")
    return replace(keyframe, gripper_open=not keyframe.gripper_open, label=f"{keyframe.label}/gripper")


@dataclass(frozen=True)
class FaultSample:
    """One perturbed demonstration's keyframe ``index``, as the simulator labelled it.

    Attributes:
        task: the task's name.
        seed: the task's seed.
        index: the faulty keyframe's index in the demonstration.
        fault: the fault applied.
        executed: the faulty keyframe that ran.
        answer: the demonstrator's keyframe ``index`` (the correction's answer).
        check: the sub-goal reading after the faulty keyframe.
        rest_succeeds: with ``continue_demo``, whether the demonstrator's remaining keyframes (``index + 1``
            on, not keyframe ``index`` again) still finish the task from the state the fault left: ``False``
            means the fault, left uncorrected, costs the episode; ``None`` when not run.
    """

    task: str
    seed: int
    index: int
    fault: KeyframeFault
    executed: Keyframe7
    answer: Keyframe7
    check: SubgoalCheck
    rest_succeeds: bool | None = None

    @property
    def failed(self) -> bool:
        """Whether the fault cost the keyframe its sub-goal (a failure sample, its cause ``fault``)."""
        return not self.check.reached


def replay_demo(world: KeyframeWorld, task: str, seed: int, index: int) -> list[Keyframe7]:
    """Loads the task and runs the demonstrator's keyframes ``0 .. index - 1``; returns the whole plan.

    Raises:
        RuntimeError: when one of those keyframes misses its own sub-goal (a fault after it would not be
            the only thing wrong).
        IndexError: when the demonstration has no keyframe ``index``.
    """
    loaded = world.load(task, seed)
    plan = demonstrate(loaded)  # from the loaded task's own ground truth
    if not 0 <= index < len(plan):
        raise IndexError(f"{task} seed {seed} has keyframes 0..{len(plan) - 1}, not {index}.")
    for k in range(index):
        before = loaded.joint_value
        check = check_subgoal(world, plan, k, world.execute(plan[k]), before)
        if not check.reached:
            raise RuntimeError(
                f"{task} seed {seed}: the demonstrator's keyframe {k} ({plan[k].label}) failed."
            )
    return plan


def execute_fault(
    world: KeyframeWorld,
    plan: list[Keyframe7],
    index: int,
    fault: KeyframeFault | str,
    rng: np.random.Generator,
    sizes: FaultSizes = DEFAULT_SIZES,
) -> tuple[Keyframe7, SubgoalCheck]:
    """Runs keyframe ``index`` of ``plan`` with one fault drawn from ``rng``; returns it and its sub-goal."""
    executed = faulty_keyframe(plan[index], fault, rng, sizes)
    before = world.joint_value
    arrived = world.execute(executed)
    return executed, check_subgoal(world, plan, index, arrived, before)


def finish_demo(world: KeyframeWorld, plan: list[Keyframe7], start: int) -> bool:
    """Runs ``plan[start:]`` from the state the world is in (stopping at success); returns the success."""
    for keyframe in plan[start:]:
        if world.success():
            break
        world.execute(keyframe)
    return world.success()


def run_with_fault(
    world: KeyframeWorld,
    task: str,
    seed: int,
    index: int,
    fault: KeyframeFault | str,
    rng: np.random.Generator,
    continue_demo: bool = False,
    sizes: FaultSizes = DEFAULT_SIZES,
) -> FaultSample:
    """Loads the task, runs the demonstration up to keyframe ``index``, then that keyframe with a fault.

    With ``continue_demo`` it then runs the demonstrator's remaining keyframes and records whether the task
    still succeeds (:attr:`FaultSample.rest_succeeds`); the world is then in that final state.

    Raises:
        RuntimeError: when an unperturbed keyframe before ``index`` misses its own sub-goal (the sample would
            not show the fault alone).
        IndexError: when the demonstration has no keyframe ``index``.
    """
    plan = replay_demo(world, task, seed, index)
    executed, check = execute_fault(world, plan, index, fault, rng, sizes)
    rest = finish_demo(world, plan, index + 1) if continue_demo else None
    return FaultSample(task, seed, index, KeyframeFault(fault), executed, plan[index], check, rest)


__all__ = ["DEFAULT_SIZES", "POSITION_OFFSET", "ROTATION_OFFSET", "FaultSample", "FaultSizes",
           "KeyframeFault", "execute_fault", "faulty_keyframe", "finish_demo", "replay_demo",
           "run_with_fault"]  # fmt: skip
