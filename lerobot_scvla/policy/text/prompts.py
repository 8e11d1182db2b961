"""Every prompt and answer SC-VLA reads or writes, rendered from numeric facts (the one place for wording).

Four prompt families share one model; each sees only its own inputs (function arguments and
:data:`FAMILY_IMAGES`):

* ``fast`` — the task and the front image: ``"Predict the contact point and orientation for [task]."``
  Answer: the paper's pose sentence (:mod:`lerobot_scvla.policy.text.pose_text`).
* ``detect`` — the task, the front and end-state images and the executed pose in words:
  ``"... Is the drawer open? Please answer yes or no."`` Answer: ``yes`` / ``no``.
* ``cause`` — the same inputs as ``detect``, asked after a failure. Answer: ``position`` / ``rotation`` /
  ``both`` (``other`` is kept in the data but is not a class the model answers).
* ``correct`` — the task, the front image, the failed pose, the cause and one expert candidate. Answer:
  a pose. On keyframe tasks it also sees the end state (:func:`family_image_roles`).

Poses are quoted as bins (``pose_text.quantize`` of values normalized with the *action* statistics), so a
number means the same in a prompt and in an answer. Answers are slot values of an
:class:`~lerobot_scvla.policy.text.grammar.AnswerGrammar`: backbones tokenize them piece by piece and
decoding forces the literal pieces.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from lerobot_scvla.policy.text import pose_text
from lerobot_scvla.policy.text.grammar import AnswerGrammar, choice_grammar
from lerobot_scvla.schema import ANSWERED_CAUSES, FailureCause

FAST = "fast"
DETECT = "detect"
CAUSE = "cause"
CORRECT = "correct"
FAMILIES: tuple[str, ...] = (FAST, DETECT, CAUSE, CORRECT)

FRONT_IMAGE = "front"
END_STATE_IMAGE = "end_state"
FAMILY_IMAGES: dict[str, tuple[str, ...]] = {
    FAST: (FRONT_IMAGE,),
    DETECT: (FRONT_IMAGE, END_STATE_IMAGE),
    CAUSE: (FRONT_IMAGE, END_STATE_IMAGE),
    CORRECT: (FRONT_IMAGE,),
}
"""Which images each family sees on the articulated tasks: the fast and correction prompts never see the end
state (the scene is restored before the next attempt: the front image is what the corrected pose runs on)."""

KEYFRAME_FAMILY_IMAGES: dict[str, tuple[str, ...]] = {
    **FAMILY_IMAGES,
    CORRECT: (FRONT_IMAGE, END_STATE_IMAGE),
}
"""Keyframe tasks: nothing is restored after a keyframe, so the correction also sees the view after the failed
keyframe (where the gripper and the part are now: the corrected keyframe runs from there)."""


def family_image_roles(family: str, keyframes: bool = False) -> tuple[str, ...]:
    """The images ``family`` sees, in order (:data:`KEYFRAME_FAMILY_IMAGES` on keyframe tasks)."""
    return (KEYFRAME_FAMILY_IMAGES if keyframes else FAMILY_IMAGES)[family]


FAST_TEMPLATE = "Predict the contact point and orientation for {task}."
FAST_KEYFRAME_TEMPLATE = "Predict the contact point and orientation of the {ordinal} keyframe for {task}."
KEYFRAME_ORDINALS: tuple[str, ...] = (
    "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth", "tenth",
    "eleventh", "twelfth", "thirteenth", "fourteenth", "fifteenth", "sixteenth", "seventeenth",
    "eighteenth", "nineteenth", "twentieth",
)  # fmt: skip
"""How the keyframe fast prompt names the keyframe's place in the task's plan (words, not numbers: an integer
in a prompt reads as a pose bin to the copy head). A step past the last reads as the last."""
EXECUTED_TEMPLATE = "The robot executed the pose where the {pose}."
DETECT_TEMPLATE = "{executed} {question} Please answer yes or no."
CAUSE_TEMPLATE = (
    "{executed} It did not {task}. Was the failure caused by position, rotation, or both? "
    "Please answer position, rotation, or both."
)
SURFACE_TEMPLATE = "The surface at the contact point faces the up 3D direction [{}, {}, {}]."
"""The cause prompt's optional surface fact (``--policy.ablations.cause_surface``): the approach square to the
surface at the executed contact, in the bins of the pose's up direction
(:mod:`lerobot_scvla.policy.contact_surface`)."""
NO_SURFACE_SENTENCE = "The surface at the contact point is not seen."
CORRECT_TEMPLATE = (
    "The pose where the {failed} failed to {task} because of {cause}. "
    "The {expert} expert suggests the pose where the {candidate}. "
    "Predict the corrected contact point and orientation for {task}."
)
GENERIC_QUESTION_TEMPLATE = "Is the task {task} done?"
KEYFRAME_QUESTION_TEMPLATE = "Can the robot still {task} from here?"
KEYFRAME_CAUSE_TEMPLATE = (
    "{executed} It put the task off track. Was the failure caused by position, rotation, or the gripper? "
    "Please answer position, rotation, or gripper."
)
KEYFRAME_CORRECT_TEMPLATE = (
    "The keyframe where the {failed} put the task off track because of {cause}. "
    "Predict the corrected keyframe for {task}."
)
"""Keyframe tasks (a 7-DoF action): detection asks whether the task can still finish after a keyframe, not
whether it is done; the cause may be the gripper; the correction is the model's own keyframe (no expert
candidate: which experts serve a two-finger grasp is not settled, docs/contracts.md)."""

YES = "yes"
NO = "no"
DETECT_GRAMMAR: AnswerGrammar = choice_grammar("detection", (YES, NO))
CAUSE_WORDS: tuple[str, ...] = tuple(c.word for c in ANSWERED_CAUSES)
CAUSE_GRAMMAR: AnswerGrammar = choice_grammar("cause", CAUSE_WORDS)
KEYFRAME_CAUSES = (FailureCause.POSITION, FailureCause.ROTATION, FailureCause.GRIPPER)
"""The causes of a keyframe fault the model answers (the fault builder applies one fault at a time)."""
KEYFRAME_CAUSE_WORDS: tuple[str, ...] = tuple(c.word for c in KEYFRAME_CAUSES)
KEYFRAME_CAUSE_GRAMMAR: AnswerGrammar = choice_grammar("cause", KEYFRAME_CAUSE_WORDS)
POSE_GRAMMAR: AnswerGrammar = pose_text.POSE_ANSWER_GRAMMAR

FAMILY_GRAMMARS: dict[str, AnswerGrammar] = {
    FAST: POSE_GRAMMAR,
    DETECT: DETECT_GRAMMAR,
    CAUSE: CAUSE_GRAMMAR,
    CORRECT: POSE_GRAMMAR,
}
"""The families' grammars for the 9-float pose action (:func:`family_grammars` for the 7-DoF one)."""


def family_grammars(with_gripper: bool = False) -> dict[str, AnswerGrammar]:
    """Each family's answer grammar; ``with_gripper`` for the 7-DoF action (pose and gripper state)."""
    if not with_gripper:
        return dict(FAMILY_GRAMMARS)
    pose = pose_text.POSE_GRIPPER_ANSWER_GRAMMAR
    return {**FAMILY_GRAMMARS, FAST: pose, CAUSE: KEYFRAME_CAUSE_GRAMMAR, CORRECT: pose}


CAUSE_PHRASES: dict[FailureCause, str] = {
    FailureCause.POSITION: "a position error",
    FailureCause.ROTATION: "a rotation error",
    FailureCause.BOTH: "position and rotation errors",
    FailureCause.GRIPPER: "a gripper error",
}
EXPERT_NAMES: dict[FailureCause, str] = {
    FailureCause.POSITION: "position",
    FailureCause.ROTATION: "rotation",
    FailureCause.BOTH: "position and rotation",
}

TASK_VERB_STATES: dict[str, str] = {
    "open": "open",
    "close": "closed",
    "pull": "pulled",
    "push": "pushed",
    "lift": "lifted",
    "lower": "lowered",
    "press": "pressed",
    "raise": "raised",
    "rotate": "rotated",
    "turn": "turned",
}
"""Task verb -> the state word of the detection question (``open the drawer`` -> ``Is the drawer open?``)."""

_TASK_RE = re.compile(r"^\s*(?P<verb>[A-Za-z]+)\s+(?P<obj>(?:the|a|an)\s+.+?)\s*[.!]?\s*$")


def _bins(bins: Sequence[int] | NDArray[np.int64]) -> list[int]:
    values = [int(b) for b in np.asarray(bins).reshape(-1)]
    if len(values) != 9:
        raise ValueError(f"A quoted pose has 9 bins; got {len(values)}.")
    return values


def _check_task(task: str) -> str:
    task = " ".join(str(task).split())
    if not task:
        raise ValueError("The task string is empty.")
    return task


def task_question(task: str) -> str:
    """The yes/no question of the detection prompt: ``open the drawer`` -> ``Is the drawer open?``."""
    task = _check_task(task)
    m = _TASK_RE.match(task)
    if m and m.group("verb").lower() in TASK_VERB_STATES:
        return f"Is {m.group('obj')} {TASK_VERB_STATES[m.group('verb').lower()]}?"
    return GENERIC_QUESTION_TEMPLATE.format(task=task)


def executed_pose_sentence(bins: Sequence[int] | NDArray[np.int64], gripper_open: bool | None = None) -> str:
    """The executed pose (the robot state) in words; with ``gripper_open``, the keyframe's gripper too."""
    return EXECUTED_TEMPLATE.format(pose=pose_text.render_pose_phrase(_bins(bins), gripper_open))


def render_fast_prompt(task: str, step: int | None = None) -> str:
    """The fast system's prompt: the paper's pose question. Sees only the task (and the front image).

    Args:
        task: the plain task.
        step: on keyframe tasks, the keyframe's index in the task's plan (0: the first; RLBench keyframe
            agents' timestep input): the prompt then names it, so keyframes that start from look-alike views
            (a pre-grasp and the grasp after it) ask different questions. ``None``: the paper's prompt.

    Raises:
        ValueError: for an empty task or a negative step.
    """
    if step is None:
        return FAST_TEMPLATE.format(task=_check_task(task))
    if step < 0:
        raise ValueError(f"A keyframe step is 0 or more, got {step}.")
    ordinal = KEYFRAME_ORDINALS[min(int(step), len(KEYFRAME_ORDINALS) - 1)]
    return FAST_KEYFRAME_TEMPLATE.format(ordinal=ordinal, task=_check_task(task))


def render_detect_prompt(
    task: str,
    executed_bins: Sequence[int] | NDArray[np.int64],
    keyframe: bool = False,
    gripper_open: bool | None = None,
) -> str:
    """Failure detection: the executed pose in words and the yes/no question.

    The question is the task's (``Is the drawer open?``), or with ``keyframe`` whether the task can still be
    finished (``Can the robot still close the box from here?``). ``gripper_open`` quotes the executed
    keyframe's gripper command (keyframe fault datasets with ``observation.attempt.gripper``).
    """
    question = KEYFRAME_QUESTION_TEMPLATE.format(task=_check_task(task)) if keyframe else task_question(task)
    executed = executed_pose_sentence(executed_bins, gripper_open)
    return DETECT_TEMPLATE.format(executed=executed, question=question)


def render_cause_prompt(
    task: str,
    executed_bins: Sequence[int] | NDArray[np.int64],
    keyframe: bool = False,
    gripper_open: bool | None = None,
    surface_bins: Sequence[int] | None | bool = False,
) -> str:
    """Failure cause: position, rotation or both (with ``keyframe``: position, rotation or the gripper).

    Args:
        task: the plain task.
        executed_bins: the executed pose's 9 bins.
        keyframe: the keyframe prompt.
        gripper_open: quotes the executed keyframe's gripper command, as in :func:`render_detect_prompt`.
        surface_bins: ``False``: the paper's prompt; else the surface fact after the executed pose
            (:data:`SURFACE_TEMPLATE` with the 3 bins of :func:`~lerobot_scvla.policy.contact_surface.
            surface_up_bins`, or :data:`NO_SURFACE_SENTENCE` for ``None``: no plane fits at the contact).
    """
    template = KEYFRAME_CAUSE_TEMPLATE if keyframe else CAUSE_TEMPLATE
    executed = executed_pose_sentence(executed_bins, gripper_open)
    if surface_bins is not False:
        executed = f"{executed} {surface_sentence(surface_bins)}"  # type: ignore[arg-type]
    return template.format(executed=executed, task=_check_task(task))


def surface_sentence(surface_bins: Sequence[int] | None) -> str:
    """The surface fact of the cause prompt: :data:`SURFACE_TEMPLATE`, or :data:`NO_SURFACE_SENTENCE`.

    Raises:
        ValueError: for other than 3 bins.
    """
    if surface_bins is None:
        return NO_SURFACE_SENTENCE
    values = [int(b) for b in surface_bins]
    if len(values) != 3:
        raise ValueError(f"The surface direction has 3 bins; got {len(values)}.")
    return SURFACE_TEMPLATE.format(*values)


def answered_causes(keyframe: bool = False) -> tuple[FailureCause, ...]:
    """The causes the model answers: :data:`ANSWERED_CAUSES`, or :data:`KEYFRAME_CAUSES` for keyframes."""
    return KEYFRAME_CAUSES if keyframe else ANSWERED_CAUSES


def _answered_cause(cause: FailureCause | int | str, keyframe: bool = False) -> FailureCause:
    value = FailureCause.from_word(cause) if isinstance(cause, str) else FailureCause(int(cause))
    allowed = answered_causes(keyframe)
    if value not in allowed:
        words = ", ".join(c.word for c in allowed)
        raise ValueError(f"Cause {value.word!r} is not one the model answers ({words}).")
    return value


def render_correct_prompt(
    task: str,
    failed_bins: Sequence[int] | NDArray[np.int64],
    cause: FailureCause | int | str,
    candidate_bins: Sequence[int] | NDArray[np.int64],
) -> str:
    """Correction: the failed pose, the cause and one expert candidate -> a new pose."""
    value = _answered_cause(cause)
    return CORRECT_TEMPLATE.format(
        failed=pose_text.render_pose_phrase(_bins(failed_bins)),
        task=_check_task(task),
        cause=CAUSE_PHRASES[value],
        expert=EXPERT_NAMES[value],
        candidate=pose_text.render_pose_phrase(_bins(candidate_bins)),
    )


def render_keyframe_correct_prompt(
    task: str,
    failed_bins: Sequence[int] | NDArray[np.int64],
    cause: FailureCause | int | str,
    gripper_open: bool | None = None,
) -> str:
    """A keyframe's correction: the keyframe that put the task off track and its cause -> a new keyframe.

    ``gripper_open`` quotes the failed keyframe's gripper command.
    """
    return KEYFRAME_CORRECT_TEMPLATE.format(
        failed=pose_text.render_pose_phrase(_bins(failed_bins), gripper_open),
        cause=CAUSE_PHRASES[_answered_cause(cause, keyframe=True)],
        task=_check_task(task),
    )


def pose_answer(bins: Sequence[int] | NDArray[np.int64]) -> list[str]:
    """The slot values of a pose answer (the fast and correction families).

    Ten bins are the 7-DoF action: the pose's nine, then the gripper's (above 0 reads ``open``).
    """
    values = [int(b) for b in np.asarray(bins).reshape(-1)]
    if len(values) == 10:
        return [str(b) for b in _bins(values[:9])] + [pose_text.gripper_word(values[9])]
    return [str(b) for b in _bins(values)]


def detect_answer(success: bool) -> list[str]:
    """``["yes"]`` for a successful attempt, ``["no"]`` otherwise."""
    return [YES if success else NO]


def cause_answer(cause: FailureCause | int | str, keyframe: bool = False) -> list[str]:
    """``["position"]``, ``["rotation"]`` or ``["both"]`` (with ``keyframe``: or ``["gripper"]``)."""
    return [_answered_cause(cause, keyframe).word]


def render_answer(family: str, values: Sequence[str]) -> str:
    """The full answer text of ``family`` for slot ``values`` (a pose with a gripper word: the 7-DoF one)."""
    with_gripper = family in (FAST, CORRECT) and len(values) == 10
    return family_grammars(with_gripper)[family].render(list(values))


def parse_detect(text: str) -> bool:
    """``yes`` -> True (task done), ``no`` -> False."""
    return DETECT_GRAMMAR.parse(text.strip())[0] == YES


def parse_cause(text: str, keyframe: bool = False) -> FailureCause:
    """``position`` / ``rotation`` / ``both`` (with ``keyframe``: ``gripper``) -> :class:`FailureCause`."""
    grammar = KEYFRAME_CAUSE_GRAMMAR if keyframe else CAUSE_GRAMMAR
    return FailureCause.from_word(grammar.parse(text.strip())[0])


def template_texts() -> tuple[str, ...]:
    """Every fixed template string (for a backbone's vocabulary)."""
    return (
        FAST_TEMPLATE,
        FAST_KEYFRAME_TEMPLATE,
        *KEYFRAME_ORDINALS,
        EXECUTED_TEMPLATE,
        DETECT_TEMPLATE,
        CAUSE_TEMPLATE,
        SURFACE_TEMPLATE,
        NO_SURFACE_SENTENCE,
        CORRECT_TEMPLATE,
        GENERIC_QUESTION_TEMPLATE,
        KEYFRAME_QUESTION_TEMPLATE,
        KEYFRAME_CAUSE_TEMPLATE,
        KEYFRAME_CORRECT_TEMPLATE,
        pose_text.POSE_ANSWER_TEMPLATE,
        *CAUSE_PHRASES.values(),
        *EXPERT_NAMES.values(),
        *TASK_VERB_STATES,
        *TASK_VERB_STATES.values(),
        YES,
        NO,
        *CAUSE_WORDS,
        *KEYFRAME_CAUSE_WORDS,
    )


__all__ = [
    "CAUSE",
    "CAUSE_GRAMMAR",
    "CORRECT",
    "DETECT",
    "DETECT_GRAMMAR",
    "FAMILIES",
    "FAMILY_GRAMMARS",
    "FAMILY_IMAGES",
    "KEYFRAME_FAMILY_IMAGES",
    "family_image_roles",
    "FAST",
    "FAST_KEYFRAME_TEMPLATE",
    "KEYFRAME_CAUSES",
    "KEYFRAME_ORDINALS",
    "KEYFRAME_CAUSE_GRAMMAR",
    "POSE_GRAMMAR",
    "answered_causes",
    "cause_answer",
    "detect_answer",
    "family_grammars",
    "parse_cause",
    "parse_detect",
    "pose_answer",
    "render_answer",
    "render_cause_prompt",
    "surface_sentence",
    "SURFACE_TEMPLATE",
    "NO_SURFACE_SENTENCE",
    "render_correct_prompt",
    "render_detect_prompt",
    "render_fast_prompt",
    "render_keyframe_correct_prompt",
    "task_question",
    "template_texts",
]
