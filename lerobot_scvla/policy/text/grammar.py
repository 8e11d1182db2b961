"""A character-level grammar for fixed-template answers: literal text with finite slots between.

An answer such as ``"The contact point is [12, -3, 40], ..."`` is a sequence of :class:`Literal` pieces (fixed
template words, never generated token by token) and :class:`Slot` pieces (each one of a finite set of strings:
an integer in a range, or one word of a choice). The grammar renders values, splits an answer into the pieces
a decoder forces or generates (so training answers are tokenized in the same pieces that decoding forces),
parses text back, and answers "which characters may come next" for any prefix, which is what a backbone
compiles into its own token-level constraint.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

END = ""
"""Returned by :meth:`AnswerGrammar.allowed_next_chars` when the answer may end here."""


class AnswerParseError(ValueError):
    """Raised when a model's text does not follow the answer grammar."""


@dataclass(frozen=True)
class Literal:
    """Fixed template text."""

    text: str


@dataclass(frozen=True)
class Slot:
    """A generated piece: exactly one of ``options``.

    Attributes:
        name: what the slot holds (for error messages), e.g. ``"px"`` or ``"answer"``.
        options: the strings the slot may take.
    """

    name: str
    options: tuple[str, ...]

    @classmethod
    def integers(cls, name: str, lo: int, hi: int) -> Slot:
        """A slot holding a decimal integer in ``[lo, hi]``."""
        return cls(name, tuple(str(v) for v in range(lo, hi + 1)))

    @cached_property
    def prefixes(self) -> frozenset[str]:
        """Every prefix of every option, the empty one and the options included."""
        return frozenset(opt[:i] for opt in self.options for i in range(len(opt) + 1))


@dataclass(frozen=True)
class GrammarState:
    """Where a prefix stands: inside piece ``index``, having consumed ``consumed`` of it."""

    index: int
    consumed: str


@dataclass(frozen=True)
class AnswerGrammar:
    """A sequence of literals and slots.

    Slots must be separated by literals whose first character cannot continue the slot before them, so that
    every prefix has a single reading (checked at construction).
    """

    pieces: tuple[Literal | Slot, ...]
    name: str = "answer"
    _slots: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_slots", tuple(i for i, p in enumerate(self.pieces) if isinstance(p, Slot)))
        for i, piece in enumerate(self.pieces):
            if isinstance(piece, Slot):
                if not piece.options or any(not o for o in piece.options):
                    raise ValueError(f"Slot {piece.name!r} needs non-empty options.")
                nxt = self.pieces[i + 1] if i + 1 < len(self.pieces) else None
                if isinstance(nxt, Slot):
                    raise ValueError(f"Slots {piece.name!r} and {nxt.name!r} must be separated by a literal.")
                if isinstance(nxt, Literal):
                    first = nxt.text[:1]
                    if any(p + first in piece.prefixes for p in piece.prefixes):
                        raise ValueError(
                            f"Literal after slot {piece.name!r} starts with a character it uses."
                        )

    @property
    def slots(self) -> tuple[Slot, ...]:
        """The slots, in order."""
        return tuple(self.pieces[i] for i in self._slots)  # type: ignore[misc]

    # ---------------------------------------------------------------------------------------------- render

    def render_pieces(self, values: Sequence[str]) -> list[tuple[bool, str]]:
        """Splits the answer for ``values`` into ``(is_slot, text)`` pieces, in order.

        Raises:
            ValueError: if the number of values or a value does not fit its slot.
        """
        if len(values) != len(self._slots):
            raise ValueError(f"{self.name}: expected {len(self._slots)} values, got {len(values)}.")
        out: list[tuple[bool, str]] = []
        it = iter(values)
        for piece in self.pieces:
            if isinstance(piece, Literal):
                out.append((False, piece.text))
            else:
                value = str(next(it))
                if value not in piece.options:
                    raise ValueError(f"{self.name}: {value!r} is not a valid value for slot {piece.name!r}.")
                out.append((True, value))
        return out

    def render(self, values: Sequence[str]) -> str:
        """The full answer text for ``values``."""
        return "".join(text for _, text in self.render_pieces(values))

    # ----------------------------------------------------------------------------------------------- parse

    def parse(self, text: str) -> list[str]:
        """Parses a complete answer into its slot values.

        Raises:
            AnswerParseError: naming the first position where ``text`` leaves the grammar.
        """
        pos = 0
        values: list[str] = []
        for i, piece in enumerate(self.pieces):
            if isinstance(piece, Literal):
                if not text.startswith(piece.text, pos):
                    raise AnswerParseError(
                        f"{self.name}: expected {piece.text!r} at character {pos}, "
                        f"got {text[pos : pos + 20]!r} "
                        f"in {text!r}."
                    )
                pos += len(piece.text)
                continue
            nxt = self.pieces[i + 1] if i + 1 < len(self.pieces) else None
            end = text.find(nxt.text, pos) if isinstance(nxt, Literal) else len(text)
            if end < 0:
                raise AnswerParseError(
                    f"{self.name}: missing {nxt.text!r} after slot {piece.name!r} in {text!r}."
                )
            value = text[pos:end]
            if value not in piece.options:
                raise AnswerParseError(
                    f"{self.name}: {value!r} at character {pos} is not a valid {piece.name!r} in {text!r}."
                )
            values.append(value)
            pos = end
        if pos != len(text):
            raise AnswerParseError(f"{self.name}: unexpected trailing text {text[pos:]!r} in {text!r}.")
        return values

    # ------------------------------------------------------------------------------------ prefix questions

    def state(self, prefix: str) -> GrammarState | None:
        """The state after reading ``prefix``, or ``None`` if no answer starts with it."""
        index, consumed, pos = 0, "", 0
        while pos < len(prefix):
            if index >= len(self.pieces):
                return None
            piece = self.pieces[index]
            ch = prefix[pos]
            if isinstance(piece, Literal):
                if piece.text[len(consumed)] != ch:
                    return None
                consumed += ch
                pos += 1
                if consumed == piece.text:
                    index, consumed = index + 1, ""
                continue
            if consumed + ch in piece.prefixes:
                consumed += ch
                pos += 1
            elif consumed in piece.options:
                index, consumed = index + 1, ""  # the slot ended; re-read ch against the next piece
            else:
                return None
        return GrammarState(index, consumed)

    def allowed_next_chars(self, prefix: str) -> frozenset[str]:
        """Characters that may follow ``prefix``; contains :data:`END` when the answer may stop there.

        Raises:
            AnswerParseError: if ``prefix`` already left the grammar.
        """
        st = self.state(prefix)
        if st is None:
            raise AnswerParseError(f"{self.name}: no answer starts with {prefix!r}.")
        return self._allowed_from(st.index, st.consumed)

    def _allowed_from(self, index: int, consumed: str) -> frozenset[str]:
        if index >= len(self.pieces):
            return frozenset({END})
        piece = self.pieces[index]
        if isinstance(piece, Literal):
            return frozenset({piece.text[len(consumed)]})
        allowed = {
            p[len(consumed)] for p in piece.prefixes if len(p) == len(consumed) + 1 and p.startswith(consumed)
        }
        if consumed in piece.options:
            allowed |= self._allowed_from(index + 1, "")
        return frozenset(allowed)

    def is_complete(self, text: str) -> bool:
        """Whether ``text`` is a whole answer."""
        st = self.state(text)
        return st is not None and END in self._allowed_from(st.index, st.consumed)


def choice_grammar(name: str, options: Sequence[str]) -> AnswerGrammar:
    """A one-word answer: exactly one of ``options`` (e.g. ``yes`` / ``no``)."""
    return AnswerGrammar((Slot(name, tuple(options)),), name=name)
