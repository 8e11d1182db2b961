"""The pose text codec: normalized pose values <-> 100 integer bins <-> the paper's answer sentence.

This module only quantizes, renders and parses *normalized* values (LeRobot's MIN_MAX normalizer maps the
``action`` to [-1, 1] with the dataset's statistics; the policy's processor does that, not this module).

* Bins: ``b = clip(ceil(50 x), -49, 50)``, 100 integers in (-50, 50]; decode ``x = (b - 0.5) / 50``, the bin's
  centre, so any x in [-1, 1] decodes within half a bin (0.01) of itself.
* Answer (paper, Section 3.2.1): ``"The contact point is [x, y, z], the gripper up 3D direction is
  [xu, yu, zu], and the gripper forward 3D direction is [xf, yf, zf]."``
* :data:`POSE_ANSWER_GRAMMAR` is the character-level grammar of that sentence; a backbone compiles it for its
  tokenizer, forces the literal pieces and generates only the nine numbers.
* The 7-DoF answer (real robots, keyframe tasks; docs/contracts.md): the same nine numbers, then the gripper's
  state, ``"The contact point is [x, y, z], the gripper up 3D direction is [xu, yu, zu], the gripper forward
  3D direction is [xf, yf, zf], and the gripper is open."`` (or ``closed``);
  :data:`POSE_GRIPPER_ANSWER_GRAMMAR`.
  Its tenth value is the normalized ``gripper_open`` action (1 open, 0 closed, so +1 / -1 after LeRobot's
  MIN_MAX normalization): bins above 0 read ``open``.

Poses quoted inside prompts (a failed pose, expert candidates) use :func:`render_pose_phrase` with bins from
the same statistics, so a number means the same in a prompt and in an answer.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from lerobot_scvla.policy.text.grammar import AnswerGrammar, AnswerParseError, Literal, Slot
from lerobot_scvla.pose import POSE_DIM, POSE_NAMES

NUM_BINS = 100
BIN_MIN = -49
BIN_MAX = 50
BINS_PER_UNIT = 50
BIN_WIDTH = 1.0 / BINS_PER_UNIT
_BOUNDARY_TOL = 1e-6  # x within this of a bin edge goes to the lower bin, so float32 noise cannot flip it

POSE_ANSWER_TEMPLATE = (
    "The contact point is [{}, {}, {}], the gripper up 3D direction is [{}, {}, {}], "
    "and the gripper forward 3D direction is [{}, {}, {}]."
)


POSE_GRIPPER_ANSWER_TEMPLATE = (
    "The contact point is [{}, {}, {}], the gripper up 3D direction is [{}, {}, {}], "
    "the gripper forward 3D direction is [{}, {}, {}], and the gripper is {}."
)
GRIPPER_OPEN = "open"
GRIPPER_CLOSED = "closed"
GRIPPER_SLOT = "gripper"


def _template_grammar(template: str, name: str, gripper: bool = False) -> AnswerGrammar:
    parts = template.split("{}")
    slots = POSE_DIM + int(gripper)
    if len(parts) != slots + 1:
        raise ValueError(f"A pose template needs {slots} '{{}}' slots.")
    pieces: list[Literal | Slot] = []
    for i, text in enumerate(parts):
        if text:
            pieces.append(Literal(text))
        if i < POSE_DIM:
            pieces.append(Slot.integers(POSE_NAMES[i], BIN_MIN, BIN_MAX))
        elif i < slots:
            pieces.append(Slot(GRIPPER_SLOT, (GRIPPER_OPEN, GRIPPER_CLOSED)))
    return AnswerGrammar(tuple(pieces), name=name)


POSE_ANSWER_GRAMMAR = _template_grammar(POSE_ANSWER_TEMPLATE, "pose answer")
POSE_GRIPPER_ANSWER_GRAMMAR = _template_grammar(POSE_GRIPPER_ANSWER_TEMPLATE, "pose and gripper answer", True)


def pose_grammar(with_gripper: bool) -> AnswerGrammar:
    """The pose answer's grammar: 9 numbers, or 9 numbers and the gripper's state (the 7-DoF answer)."""
    return POSE_GRIPPER_ANSWER_GRAMMAR if with_gripper else POSE_ANSWER_GRAMMAR


def gripper_word(value: float) -> str:
    """A normalized ``gripper_open`` value (or its bin) as the answer's word: above 0 reads ``open``."""
    return GRIPPER_OPEN if float(value) > 0 else GRIPPER_CLOSED


def answer_values(values: Sequence[str]) -> NDArray[np.float64]:
    """A parsed pose answer's values as the normalized action: bin centres, then +1 / -1 for the gripper."""
    numbers = [v for v in values if v not in (GRIPPER_OPEN, GRIPPER_CLOSED)]
    out = list(dequantize([int(v) for v in numbers]))
    if len(values) > len(numbers):
        out.append(1.0 if values[-1] == GRIPPER_OPEN else -1.0)
    return np.asarray(out, dtype=np.float64)


def quantize(x: ArrayLike) -> NDArray[np.int64]:
    """Maps normalized values to bins: ``clip(ceil(50 x), -49, 50)``. Values outside [-1, 1] are clipped."""
    arr = np.asarray(x, dtype=np.float64)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"Cannot quantize non-finite values: {arr}.")
    return np.clip(np.ceil(arr * BINS_PER_UNIT - _BOUNDARY_TOL), BIN_MIN, BIN_MAX).astype(np.int64)


def dequantize(bins: ArrayLike) -> NDArray[np.float64]:
    """Maps bins to the centre of their interval: ``(b - 0.5) / 50``.

    Raises:
        ValueError: if a bin is outside [-49, 50].
    """
    arr = np.asarray(bins, dtype=np.int64)
    if np.any(arr < BIN_MIN) or np.any(arr > BIN_MAX):
        raise ValueError(f"Bins must lie in [{BIN_MIN}, {BIN_MAX}]; got {arr}.")
    return (arr - 0.5) / BINS_PER_UNIT


def _check_bins(bins: Sequence[int] | NDArray[np.int64]) -> list[int]:
    values = [int(b) for b in np.asarray(bins).reshape(-1)]
    if len(values) != POSE_DIM:
        raise ValueError(f"A pose has {POSE_DIM} bins; got {len(values)}.")
    if any(b < BIN_MIN or b > BIN_MAX for b in values):
        raise ValueError(f"Bins must lie in [{BIN_MIN}, {BIN_MAX}]; got {values}.")
    return values


def render_pose_answer(bins: Sequence[int] | NDArray[np.int64]) -> str:
    """The paper's answer sentence for 9 bins."""
    return POSE_ANSWER_GRAMMAR.render([str(b) for b in _check_bins(bins)])


def pose_answer_pieces(bins: Sequence[int] | NDArray[np.int64]) -> list[tuple[bool, str]]:
    """The answer as ``(is_generated, text)`` pieces: the units a backbone tokenizes and forces separately."""
    return POSE_ANSWER_GRAMMAR.render_pieces([str(b) for b in _check_bins(bins)])


def parse_pose_answer(text: str) -> NDArray[np.int64]:
    """Parses the answer sentence into 9 bins.

    Raises:
        AnswerParseError: naming where ``text`` leaves the template.
    """
    return np.asarray([int(v) for v in POSE_ANSWER_GRAMMAR.parse(text.strip())], dtype=np.int64)


def encode_pose(normalized_pose: ArrayLike) -> str:
    """Normalized 9-vector -> answer sentence."""
    return render_pose_answer(quantize(normalized_pose))


def decode_pose(text: str) -> NDArray[np.float64]:
    """Answer sentence -> normalized 9-vector (bin centres)."""
    return dequantize(parse_pose_answer(text))


def render_pose_phrase(bins: Sequence[int] | NDArray[np.int64], gripper_open: bool | None = None) -> str:
    """A pose quoted inside a prompt, in the answer's own words (without the final full stop).

    With ``gripper_open`` (a keyframe), the 7-DoF answer's words: ``..., and the gripper is open``.
    """
    if gripper_open is None:
        text = render_pose_answer(bins)
    else:
        values = [str(b) for b in _check_bins(bins)]
        text = POSE_GRIPPER_ANSWER_GRAMMAR.render([*values, GRIPPER_OPEN if gripper_open else GRIPPER_CLOSED])
    return text.removeprefix("The ").removesuffix(".")


__all__ = [
    "AnswerParseError",
    "BIN_MAX",
    "BIN_MIN",
    "BIN_WIDTH",
    "NUM_BINS",
    "POSE_ANSWER_GRAMMAR",
    "POSE_ANSWER_TEMPLATE",
    "POSE_GRIPPER_ANSWER_GRAMMAR",
    "POSE_GRIPPER_ANSWER_TEMPLATE",
    "answer_values",
    "gripper_word",
    "pose_grammar",
    "decode_pose",
    "dequantize",
    "encode_pose",
    "parse_pose_answer",
    "pose_answer_pieces",
    "quantize",
    "render_pose_answer",
    "render_pose_phrase",
]
