"""Constrained decoding: an answer grammar compiled for a tokenizer, and the decoders that use it.

:meth:`CompiledGrammar.compile` turns an :class:`~lerobot_scvla.policy.text.grammar.AnswerGrammar` into
token ids:
each literal piece becomes its fixed ids (forced, fed to the model in one forward pass, never generated token
by token), each slot a trie over its options' ids. :func:`constrained_decode` then only chooses among the
trie's children (plus "the slot ends here" where an option is a prefix of a longer one), so the answer always
parses. :meth:`CompiledGrammar.answer_ids` tokenizes a training answer in the same pieces, so the ids a model
is trained on are those decoding forces and chooses.

:func:`free_decode` is plain greedy generation of the same model until the end token, for comparison.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import torch

from lerobot_scvla.policy.text import pose_text
from lerobot_scvla.policy.text.grammar import AnswerGrammar, AnswerParseError, Literal


class TextTokenizer(Protocol):
    """What decoding needs of a backbone's tokenizer."""

    eos_id: int

    def encode(self, text: str) -> list[int]:
        """Token ids of ``text`` without special tokens."""
        ...

    def decode(self, ids: Sequence[int], skip_special: bool = True) -> str:
        """Text of ``ids``."""
        ...


def single_bin_token_ids(tokenizer: TextTokenizer) -> list[int] | None:
    """Each pose bin's token, ``BIN_MIN`` first, or ``None`` when a tokenizer splits any bin."""
    ids = [tokenizer.encode(str(b)) for b in range(pose_text.BIN_MIN, pose_text.BIN_MAX + 1)]
    return [i[0] for i in ids] if all(len(i) == 1 for i in ids) else None


class DecodeSession(Protocol):
    """A model primed with a prompt: ``logits`` predict the next token; ``feed`` appends tokens."""

    logits: torch.Tensor

    def feed(self, ids: Sequence[int]) -> torch.Tensor:
        """Appends ``ids`` (one forward pass) and returns the logits after the last one."""
        ...


@dataclass
class TrieNode:
    """A node of a slot's token trie; ``value`` is set where an option ends."""

    children: dict[int, TrieNode] = field(default_factory=dict)
    value: str | None = None


@dataclass(frozen=True)
class CompiledLiteral:
    """A literal piece's ids."""

    text: str
    ids: tuple[int, ...]


@dataclass(frozen=True)
class CompiledSlot:
    """A slot's trie and each option's ids."""

    name: str
    root: TrieNode
    option_ids: dict[str, tuple[int, ...]]


@dataclass
class DecodeResult:
    """One decoded answer.

    Attributes:
        text: the answer text.
        values: the slot values (``None`` when free text did not parse).
        ids: every answer token id, forced ones included (no end token).
        generated_tokens: tokens the model chose (slot tokens; all tokens for free generation).
        forward_passes: model forward calls after the prompt.
        logprob: sum of the chosen tokens' log-probabilities (renormalized over the allowed tokens when
            constrained).
        seconds: wall time of the decode (the prompt's forward pass excluded).
    """

    text: str
    values: list[str] | None
    ids: list[int]
    generated_tokens: int
    forward_passes: int
    logprob: float
    seconds: float = 0.0

    @property
    def parsed(self) -> bool:
        """Whether the answer follows the grammar."""
        return self.values is not None


class CompiledGrammar:
    """An answer grammar in a tokenizer's ids.

    Args:
        grammar: the character-level grammar.
        pieces: its pieces compiled.
        eos_id: the end token (appended to training answers; the natural end of free generation).
    """

    def __init__(self, grammar: AnswerGrammar, pieces: Sequence[CompiledLiteral | CompiledSlot], eos_id: int):
        self.grammar = grammar
        self.pieces = tuple(pieces)
        self.eos_id = eos_id

    @classmethod
    def compile(cls, grammar: AnswerGrammar, tokenizer: TextTokenizer) -> CompiledGrammar:
        """Compiles ``grammar`` for ``tokenizer``.

        Raises:
            ValueError: if two options share ids, an option encodes to nothing, or the end of an option that
                prefixes a longer one cannot be told from its continuation.
        """
        pieces: list[CompiledLiteral | CompiledSlot] = []
        for piece in grammar.pieces:
            if isinstance(piece, Literal):
                pieces.append(CompiledLiteral(piece.text, tuple(tokenizer.encode(piece.text))))
                continue
            root = TrieNode()
            option_ids: dict[str, tuple[int, ...]] = {}
            for option in piece.options:
                ids = tokenizer.encode(option)
                if not ids:
                    raise ValueError(f"Slot {piece.name!r}: option {option!r} encodes to no tokens.")
                node = root
                for tid in ids:
                    node = node.children.setdefault(tid, TrieNode())
                if node.value is not None:
                    raise ValueError(f"Slot {piece.name!r}: options {node.value!r} and {option!r} share ids.")
                node.value = option
                option_ids[option] = tuple(ids)
            pieces.append(CompiledSlot(piece.name, root, option_ids))
        compiled = cls(grammar, pieces, tokenizer.eos_id)
        compiled._check_ends()
        return compiled

    def _end_token(self, index: int) -> int:
        """The token that follows piece ``index`` (the next literal's first id, or the end token)."""
        for piece in self.pieces[index + 1 :]:
            if isinstance(piece, CompiledLiteral):
                if piece.ids:
                    return piece.ids[0]
                continue
            raise ValueError("Two slots without a literal between them cannot be compiled.")
        return self.eos_id

    def _check_ends(self) -> None:
        for index, piece in enumerate(self.pieces):
            if not isinstance(piece, CompiledSlot):
                continue
            end = self._end_token(index)
            stack = [piece.root]
            while stack:
                node = stack.pop()
                if node.value is not None and node.children and end in node.children:
                    raise ValueError(
                        f"Slot {piece.name!r}: after {node.value!r} the next token may continue the slot or "
                        "start the next piece; this tokenizer cannot decode the grammar unambiguously."
                    )
                stack.extend(node.children.values())

    def answer_ids(self, values: Sequence[str]) -> tuple[list[int], list[bool]]:
        """Training tokenization of an answer, piece by piece, with the end token.

        Returns:
            ``(ids, generated)``: the ids and, per id, whether decoding generates it (slot tokens) or forces
            it (literal tokens and the end token).
        """
        ids: list[int] = []
        generated: list[bool] = []
        rendered = self.grammar.render_pieces(list(values))
        for piece, (_, text) in zip(self.pieces, rendered, strict=True):
            if isinstance(piece, CompiledLiteral):
                ids.extend(piece.ids)
                generated.extend([False] * len(piece.ids))
            else:
                slot_ids = piece.option_ids[text]
                ids.extend(slot_ids)
                generated.extend([True] * len(slot_ids))
        ids.append(self.eos_id)
        generated.append(False)
        return ids, generated


def constrained_decode(
    session: DecodeSession,
    compiled: CompiledGrammar,
    temperature: float = 0.0,
    generator: torch.Generator | None = None,
) -> DecodeResult:
    """Decoding in the grammar: literals forced (one forward pass each), slots chosen in their trie.

    Args:
        session: the model primed with the prompt (its ``logits`` predict the answer's first token).
        compiled: the answer grammar in the session's token ids.
        temperature: 0 = greedy; above 0, each slot token is sampled from the allowed tokens' softmax at this
            temperature (the "Fast x(n+1)" baseline resamples the fast system this way).
        generator: the random generator of sampling (reproducible runs).
    """
    start = time.perf_counter()
    logits = session.logits
    pending: list[int] = []
    ids: list[int] = []
    values: list[str] = []
    generated = passes = 0
    logprob = 0.0
    for index, piece in enumerate(compiled.pieces):
        if isinstance(piece, CompiledLiteral):
            pending.extend(piece.ids)
            ids.extend(piece.ids)
            continue
        end = compiled._end_token(index)
        node = piece.root
        while node.children:
            if pending:
                logits = session.feed(pending)
                passes += 1
                pending = []
            allowed = list(node.children)
            if node.value is not None:
                allowed.append(end)
            scores = torch.log_softmax(logits[allowed].float(), dim=-1)
            if temperature > 0:
                probs = torch.softmax(scores / temperature, dim=-1)
                best = int(torch.multinomial(probs, 1, generator=generator))
            else:
                best = int(scores.argmax())
            logprob += float(scores[best])
            token = allowed[best]
            if node.value is not None and token == end:
                break
            pending.append(token)
            ids.append(token)
            generated += 1
            node = node.children[token]
        values.append(node.value)  # type: ignore[arg-type]
    text = compiled.grammar.render(values)
    return DecodeResult(text, values, ids, generated, passes, logprob, time.perf_counter() - start)


def free_decode(
    session: DecodeSession,
    tokenizer: TextTokenizer,
    grammar: AnswerGrammar,
    max_new_tokens: int,
) -> DecodeResult:
    """Unconstrained greedy generation until the end token (or ``max_new_tokens``), parsed afterwards."""
    start = time.perf_counter()
    logits = session.logits
    ids: list[int] = []
    logprob = 0.0
    passes = 0
    for _ in range(max_new_tokens):
        scores = torch.log_softmax(logits.float(), dim=-1)
        token = int(scores.argmax())
        logprob += float(scores[token])
        if token == tokenizer.eos_id:
            break
        ids.append(token)
        logits = session.feed([token])
        passes += 1
    text = tokenizer.decode(ids)
    try:
        values: list[str] | None = grammar.parse(text)
    except AnswerParseError:
        values = None
    return DecodeResult(text, values, ids, len(ids), passes, logprob, time.perf_counter() - start)
