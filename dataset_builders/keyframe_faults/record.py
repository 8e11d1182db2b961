"""One demonstration's keyframes, clean and with faults, as the frames of a keyframe-fault dataset.

For the demonstration of one task seed (the env's split base + the episode seed), every keyframe ``k`` that
runs before the task succeeds gives

* one **clean** frame: the demonstrator's keyframe ``k`` as it is (a success sample), and
* per fault in ``--faults`` and draw: the demonstration replayed up to ``k``, keyframe ``k`` with that fault
  (:func:`lerobot_scvla.sim.keyframe_tasks.faults.execute_fault`), then three continuations of the same
  faulty state (the physics is deterministic, so the state is rebuilt by replaying it):

  * ``rest``: the demonstrator's keyframes ``k + 1`` on, uncorrected: does the task still finish?
  * ``retry``: keyframe ``k`` again, then the rest: does one corrected keyframe save the episode?
  * ``backup``: keyframe ``k - 1`` and ``k`` again, then the rest (``k > 0``): do two?

  ``retry`` and ``backup`` run only when ``rest`` fails (otherwise there is nothing to correct).

Every frame: ``observation.images.front`` before keyframe ``k`` and ``observation.images.end_state`` after
it, the state before it (tool pose, finger opening), the camera, the demonstrator's keyframe ``k`` as the
``action`` (the fast system's answer and the correction's), the executed keyframe, and the simulator's
facts (``docs/contracts.md``, "Keyframe fault datasets"). The slow system's label is in the schema's
columns: ``observation.attempt.pose`` is the executed keyframe's pose, ``observation.attempt.success`` says
whether the task still finishes uncorrected (``keyframe.rest_succeeds``: a keyframe that leaves the task on
track is "done" even if it missed its own sub-goal) and ``observation.attempt.cause`` is the fault of a
keyframe that does not. One frame per LeRobot episode, as in every SC-VLA sample dataset.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dataset_builders.keyframe_demos.record import (
    KEYFRAME_ARRIVED,
    KEYFRAME_INDEX,
    KEYFRAME_TASK_SEED,
    STATE_NAMES,
)
from dataset_builders.keyframes.write import ACTION_NAMES
from lerobot_scvla import keys
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.schema import FailureCause, dataset_features
from lerobot_scvla.sim.keyframe_tasks.codec import KEYFRAME_ACTION_DIM, encode_keyframe
from lerobot_scvla.sim.keyframe_tasks.demonstrator import Keyframe7
from lerobot_scvla.sim.keyframe_tasks.faults import (
    DEFAULT_SIZES,
    FaultSizes,
    KeyframeFault,
    execute_fault,
    finish_demo,
    replay_demo,
)
from lerobot_scvla.sim.keyframe_tasks.keyframe_world import TASK_DESCRIPTIONS, KeyframeWorld, task_index
from lerobot_scvla.sim.keyframe_tasks.subgoals import ROLES, SubgoalCheck, check_subgoal, keyframe_role

KEYFRAME_ROLE = "keyframe.role"
KEYFRAME_FAULT = "keyframe.fault"
KEYFRAME_EXECUTED = "keyframe.executed"
KEYFRAME_SUBGOAL = "keyframe.subgoal_reached"
KEYFRAME_REST = "keyframe.rest_succeeds"
KEYFRAME_RETRY = "keyframe.retry_succeeds"
KEYFRAME_BACKUP = "keyframe.backup_succeeds"
NOT_RUN = -1
"""A continuation's value when it was not run (a clean frame, a fault the task survived, ``k = 0``)."""

FAULT_CAUSES = {
    KeyframeFault.POSITION: FailureCause.POSITION,
    KeyframeFault.ROTATION: FailureCause.ROTATION,
    KeyframeFault.GRIPPER: FailureCause.GRIPPER,
}
"""A fault's code in ``keyframe.fault``: its :class:`~lerobot_scvla.schema.FailureCause` (0 for clean)."""


SCHEMA_KEYS = (keys.FRONT, keys.END_STATE, keys.INTRINSICS, keys.EXTRINSICS, keys.ATTEMPT_POSE,
               keys.ATTEMPT_SUCCESS, keys.ATTEMPT_CAUSE, keys.FAILURE_ID)  # fmt: skip
"""The features shared with SC-VLA's sample datasets (:func:`lerobot_scvla.schema.dataset_features`), so the
policy's processor renders the slow system's prompts from these frames as from any other."""


def fault_features(image_size: int) -> dict[str, dict[str, Any]]:
    """The dataset's features (``docs/contracts.md``, "Keyframe fault datasets")."""
    schema = dataset_features(image_size)
    one = {"dtype": "int64", "shape": (1,), "names": None}
    return {
        **{key: schema[key] for key in SCHEMA_KEYS},
        keys.OBS_STATE: {"dtype": "float32", "shape": (len(STATE_NAMES),), "names": STATE_NAMES},
        keys.ACTION: {"dtype": "float32", "shape": (KEYFRAME_ACTION_DIM,), "names": ACTION_NAMES},
        KEYFRAME_EXECUTED: {"dtype": "float32", "shape": (KEYFRAME_ACTION_DIM,), "names": ACTION_NAMES},
        keys.ATTEMPT_GRIPPER: {"dtype": "float32", "shape": (1,), "names": ["gripper_open"]},
        **{
            name: dict(one)
            for name in (
                KEYFRAME_INDEX,
                KEYFRAME_TASK_SEED,
                KEYFRAME_ARRIVED,
                KEYFRAME_ROLE,
                KEYFRAME_FAULT,
                KEYFRAME_SUBGOAL,
                KEYFRAME_REST,
                KEYFRAME_RETRY,
                KEYFRAME_BACKUP,
            )
        },  # fmt: skip
    }


def failure_id(task: str, task_seed: int, index: int, fault: KeyframeFault, draw: int) -> int:
    """A stable id of one faulty keyframe whose uncorrected rest fails (unique across tasks and seeds)."""
    return (((task_seed * 8 + task_index(task)) * 16 + index) * 64) + FAULT_CAUSES[fault].value * 10 + draw


def fault_rng(task: str, task_seed: int, index: int, fault: KeyframeFault, draw: int) -> np.random.Generator:
    """The random stream of one faulty keyframe (the same fault on every replay)."""
    return np.random.default_rng([task_index(task), task_seed, index, FAULT_CAUSES[fault].value, draw])


@dataclass
class FaultSeedRecord:
    """One task seed's frames and counts.

    Attributes:
        task: the task's name.
        task_seed: the task's seed.
        frames: the dataset frames (without ``task``), clean ones first.
        description: the plain task (the frames' ``task``).
        demo_success: whether the clean demonstration succeeded (a seed whose demonstration fails gives no
            frames: a fault's effect could not be told from the demonstrator's).
        counts: ``clean``, ``faulty``, ``lost`` (rest failed), ``retry_saved``, ``backup_saved``.
    """

    task: str
    task_seed: int
    frames: list[dict[str, Any]] = field(default_factory=list)
    description: str = ""
    demo_success: bool = False
    counts: dict[str, int] = field(default_factory=dict)


def _scalar(value: int | bool) -> NDArray[np.int64]:
    return np.array([int(value)], dtype=np.int64)


def _frame(
    world: KeyframeWorld,
    pose_frame: str,
    before: tuple[NDArray[np.uint8], NDArray[np.float32]],
    end_state: NDArray[np.uint8],
    plan: list[Keyframe7],
    index: int,
    executed: Keyframe7,
    facts: dict[str, int | bool],
) -> dict[str, Any]:
    front, state = before
    ext = world.extrinsics
    done = bool(facts[KEYFRAME_REST])
    cause = FailureCause.NONE if done else FailureCause(int(facts[KEYFRAME_FAULT]))
    executed_action = encode_keyframe(executed, pose_frame, ext)
    return {
        keys.FRONT: front,
        keys.END_STATE: end_state,
        keys.OBS_STATE: state,
        keys.INTRINSICS: world.intrinsics.reshape(-1).astype(np.float32),
        keys.EXTRINSICS: ext.reshape(-1).astype(np.float32),
        keys.ACTION: encode_keyframe(plan[index], pose_frame, ext),
        KEYFRAME_EXECUTED: executed_action,
        keys.ATTEMPT_POSE: executed_action[:POSE_DIM].copy(),
        keys.ATTEMPT_GRIPPER: executed_action[POSE_DIM:].copy(),
        keys.ATTEMPT_SUCCESS: _scalar(done),
        keys.ATTEMPT_CAUSE: _scalar(cause.value),
        KEYFRAME_INDEX: _scalar(index),
        KEYFRAME_ROLE: _scalar(ROLES.index(keyframe_role(plan[index].label))),
        **{name: _scalar(value) for name, value in facts.items()},
    }


@dataclass(frozen=True)
class FaultDraw:
    """One faulty keyframe: which task seed, keyframe, fault and draw, at which sizes."""

    task: str
    seed: int
    index: int
    fault: KeyframeFault
    draw: int
    sizes: FaultSizes = DEFAULT_SIZES

    @property
    def failure_id(self) -> int:
        """Its stable failure id (:func:`failure_id`; the sizes are the dataset's, not part of the id)."""
        return failure_id(self.task, self.seed, self.index, self.fault, self.draw)

    def run(self, world: KeyframeWorld) -> tuple[list[Keyframe7], Keyframe7, SubgoalCheck]:
        """Replays the demonstration up to the keyframe and runs it with the fault (the same state each time).

        Returns:
            The demonstrator's plan, the executed faulty keyframe, and its sub-goal reading.
        """
        plan = replay_demo(world, self.task, self.seed, self.index)
        rng = fault_rng(self.task, self.seed, self.index, self.fault, self.draw)
        return plan, *execute_fault(world, plan, self.index, self.fault, rng, self.sizes)

    def continued(self, world: KeyframeWorld, start: int) -> bool:
        """Rebuilds the faulty state and runs the demonstrator's keyframes from ``start``; the success."""
        plan, _, _ = self.run(world)
        return finish_demo(world, plan, start)


def record_seed(
    world: KeyframeWorld,
    task: str,
    task_seed: int,
    faults: list[KeyframeFault],
    draws: int,
    pose_frame: str,
    sizes: FaultSizes = DEFAULT_SIZES,
) -> FaultSeedRecord:
    """Records task ``task`` at seed ``task_seed``: its clean keyframes and every (keyframe, fault, draw).

    ``sizes`` are the drawn faults' ranges (``--position_offset``, ``--rotation_offset``).
    """
    out = FaultSeedRecord(task, task_seed, description=TASK_DESCRIPTIONS[task])
    counts = dict.fromkeys(("clean", "faulty", "lost", "retry_saved", "backup_saved"), 0)
    out.counts = counts
    plan = replay_demo(world, task, task_seed, 0)
    befores: list[tuple[NDArray[np.uint8], NDArray[np.float32]]] = []
    clean: list[dict[str, Any]] = []
    for k, keyframe in enumerate(plan):
        befores.append((world.render(), world.state(pose_frame)))
        joint = world.joint_value
        check = check_subgoal(world, plan, k, world.execute(keyframe), joint)
        facts = {KEYFRAME_TASK_SEED: task_seed, KEYFRAME_ARRIVED: check.arrived, KEYFRAME_FAULT: 0,
                 KEYFRAME_SUBGOAL: check.reached, KEYFRAME_REST: True, KEYFRAME_RETRY: NOT_RUN,
                 KEYFRAME_BACKUP: NOT_RUN, keys.FAILURE_ID: -1}  # fmt: skip
        clean.append(_frame(world, pose_frame, befores[k], world.render(), plan, k, keyframe, facts))
        if world.success() or not check.reached:
            break
    out.demo_success = world.success()
    if not out.demo_success:
        return out
    out.frames.extend(clean)
    counts["clean"] = len(clean)
    for k in range(len(clean)):
        for fault in faults:
            for draw in range(draws):
                draw_k = FaultDraw(task, task_seed, k, fault, draw, sizes)
                frame = _fault_frame(world, draw_k, pose_frame, befores[k])
                out.frames.append(frame)
                counts["faulty"] += 1
                counts["lost"] += int(frame[KEYFRAME_REST][0] == 0)
                counts["retry_saved"] += int(frame[KEYFRAME_RETRY][0] == 1)
                counts["backup_saved"] += int(frame[KEYFRAME_BACKUP][0] == 1)
    return out


def _fault_frame(
    world: KeyframeWorld,
    draw: FaultDraw,
    pose_frame: str,
    before: tuple[NDArray[np.uint8], NDArray[np.float32]],
) -> dict[str, Any]:
    """One faulty keyframe, its end state and its three continuations, as one frame."""
    k = draw.index
    plan, executed, check = draw.run(world)
    end_state = world.render()
    rest = finish_demo(world, plan, k + 1)
    retry = backup = NOT_RUN
    if not rest:
        retry = draw.continued(world, k)
        if k > 0:
            backup = draw.continued(world, k - 1)
    facts = {KEYFRAME_TASK_SEED: draw.seed, KEYFRAME_ARRIVED: check.arrived,
             KEYFRAME_FAULT: FAULT_CAUSES[draw.fault].value, KEYFRAME_SUBGOAL: check.reached,
             KEYFRAME_REST: rest, KEYFRAME_RETRY: retry, KEYFRAME_BACKUP: backup,
             keys.FAILURE_ID: -1 if rest else draw.failure_id}  # fmt: skip
    return _frame(world, pose_frame, before, end_state, plan, k, executed, facts)
