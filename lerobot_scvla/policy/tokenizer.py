"""A deterministic word-level tokenizer for the default backbone (no pretrained tokenizer works offline).

Vocabulary, in this order: special tokens, 256 byte tokens (``<0x00>`` ...), printable ASCII characters,
the 100 pose bins (``-49`` ... ``50``) as single tokens, then words: every word of the prompt templates and
answers (:mod:`lerobot_scvla.policy.text.prompts`), the PartNet category names and common task words.

Pre-tokenization splits text into words with their leading space (`` contact``; ``3D`` stays one word),
integers (never with a space, so a bin is the same token in a prompt and in an answer), single whitespace
characters and single punctuation characters. A piece in the vocabulary is one token; any other piece falls
back to its characters, and a non-ASCII character to its UTF-8 bytes, so every string encodes and decodes
back exactly. Encoding a text piece by piece gives the same ids as encoding it whole whenever no piece
boundary falls between a space and the word after it, which holds for the answer grammars' pieces (literal
text / slot values): training answers and forced decoding use the same ids.

A checkpoint stores the vocabulary (``scvla_tokenizer.json``) beside ``model.safetensors``, so a later change
of the word lists cannot silently change an old checkpoint's ids.
"""

from __future__ import annotations

import hashlib
import json
import re
import string
from collections.abc import Iterable, Sequence
from pathlib import Path

from lerobot_scvla import categories
from lerobot_scvla.policy.text import pose_text, prompts

TOKENIZER_FILE = "scvla_tokenizer.json"
TOKENIZER_FORMAT = "scvla-word-tokenizer"
TOKENIZER_VERSION = 1

PAD = "<pad>"
BOS = "<bos>"
EOS = "<eos>"
UNK = "<unk>"
IMAGE = "<image>"
ANSWER = "<answer>"
SPECIAL_TOKENS: tuple[str, ...] = (PAD, BOS, EOS, UNK, IMAGE, ANSWER)

_PIECE_RE = re.compile(r" ?\d+[A-Za-z]+| ?[A-Za-z]+|-?\d+|\s|[^\sA-Za-z\d]", re.DOTALL)
_WORD_RE = re.compile(r"\d+[A-Za-z]+|[A-Za-z]+")
_CAMEL_RE = re.compile(r"[A-Z][a-z]*|[a-z]+")

TASK_WORDS: tuple[str, ...] = (
    "the", "a", "an", "of", "to", "and", "or", "with", "in", "on", "at", "from", "into", "out", "up", "down",
    "left", "right", "top", "bottom", "front", "back", "upper", "lower", "middle", "first", "second",
    "third", "handle", "drawer", "drawers", "door", "doors", "lid", "lids", "cover", "screen", "display",
    "flap", "knob", "button", "switch", "cap", "seat", "tray", "shelf", "cabinet", "fridge", "oven",
    "part", "object", "it", "this", "that", "robot", "gripper", "arm", "hand", "move", "grasp", "slide",
    "flip", "unplug", "take", "put", "place", "is", "are", "was", "not", "done", "task", "can", "please",
    "open", "close", "pull", "push", "lift", "raise", "lower", "rotate", "turn", "press", "handset", "head",
    "lever", "hinge", "wheel", "window", "board", "leg", "body", "base", "bucket", "slider", "caster",
    "spout", "blade", "keyboard", "phone", "toilet", "kettle", "faucet", "stapler", "scissors", "pliers",
)  # fmt: skip
"""Words of plain tasks (``open the drawer``, ``lift the handset``) beyond the templates' own: every verb and
noun the procedural generators use (a test checks all of them encode word by word) and PartNet-Mobility's
common part names."""


def _pieces(text: str) -> list[str]:
    pieces = _PIECE_RE.findall(text)
    if "".join(pieces) != text:  # cannot happen with the catch-all alternative; keep the invariant explicit
        raise ValueError(f"Pre-tokenization lost characters of {text!r}.")
    return pieces


def _byte_token(b: int) -> str:
    return f"<0x{b:02X}>"


def default_vocabulary() -> list[str]:
    """The default backbone's vocabulary, deterministic (same list on every machine and run)."""
    tokens: list[str] = []
    seen: set[str] = set()

    def add(items: Iterable[str]) -> None:
        for item in items:
            if item not in seen:
                seen.add(item)
                tokens.append(item)

    add(SPECIAL_TOKENS)
    add(_byte_token(b) for b in range(256))
    add(c for c in string.printable if c not in "\x0b\x0c")
    add(str(b) for b in range(pose_text.BIN_MIN, pose_text.BIN_MAX + 1))
    words: set[str] = set()
    for text in prompts.template_texts():
        words.update(_WORD_RE.findall(text))
    for name in categories.ALL_CATEGORIES:
        words.add(name)
        parts = _CAMEL_RE.findall(name)
        words.update(parts)
        words.update(p.lower() for p in parts)
    words.update(TASK_WORDS)
    words |= {w.capitalize() for w in words if w.islower()}
    words |= {w.lower() for w in words}
    add(sorted(words))
    add(sorted(" " + w for w in words))
    return tokens


class WordTokenizer:
    """Word-level tokenizer with byte fallback; see the module docstring.

    Args:
        tokens: the vocabulary; must start with :data:`SPECIAL_TOKENS` and contain every byte token.
    """

    def __init__(self, tokens: Sequence[str]):
        tokens = list(tokens)
        if tuple(tokens[: len(SPECIAL_TOKENS)]) != SPECIAL_TOKENS:
            raise ValueError(f"A vocabulary starts with the special tokens {SPECIAL_TOKENS}.")
        if len(set(tokens)) != len(tokens):
            raise ValueError("The vocabulary has duplicate tokens.")
        self.tokens: tuple[str, ...] = tuple(tokens)
        self._ids = {t: i for i, t in enumerate(tokens)}
        missing = [b for b in range(256) if _byte_token(b) not in self._ids]
        if missing:
            raise ValueError(f"The vocabulary lacks byte tokens, e.g. {_byte_token(missing[0])}.")
        self._byte_of = {self._ids[_byte_token(b)]: b for b in range(256)}
        self.pad_id = self._ids[PAD]
        self.bos_id = self._ids[BOS]
        self.eos_id = self._ids[EOS]
        self.unk_id = self._ids[UNK]
        self.image_id = self._ids[IMAGE]
        self.answer_id = self._ids[ANSWER]
        self.special_ids = frozenset(self._ids[t] for t in SPECIAL_TOKENS)

    @classmethod
    def default(cls) -> WordTokenizer:
        """The tokenizer of a fresh default backbone."""
        return cls(default_vocabulary())

    @property
    def vocab_size(self) -> int:
        """Number of tokens."""
        return len(self.tokens)

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the vocabulary (identifies the ids a checkpoint was trained with)."""
        return hashlib.sha256("\n".join(self.tokens).encode("utf-8")).hexdigest()

    def token_id(self, token: str) -> int:
        """The id of a token string (``KeyError`` if absent)."""
        return self._ids[token]

    def _encode_piece(self, piece: str, out: list[int]) -> None:
        tid = self._ids.get(piece)
        if tid is not None:
            out.append(tid)
            return
        for ch in piece:
            tid = self._ids.get(ch)
            if tid is not None:
                out.append(tid)
            else:
                out.extend(self._ids[_byte_token(b)] for b in ch.encode("utf-8"))

    def encode(self, text: str) -> list[int]:
        """Token ids of ``text`` (no special tokens added)."""
        out: list[int] = []
        for piece in _pieces(text):
            self._encode_piece(piece, out)
        return out

    def encode_pieces(self, pieces: Iterable[str]) -> list[list[int]]:
        """Each piece encoded on its own (how answers are tokenized for training and forced at decoding)."""
        return [self.encode(p) for p in pieces]

    def decode(self, ids: Iterable[int], skip_special: bool = True) -> str:
        """Text of ``ids``; byte tokens are joined and decoded as UTF-8."""
        parts: list[str] = []
        pending = bytearray()
        for tid in ids:
            tid = int(tid)
            if tid in self._byte_of:
                pending.append(self._byte_of[tid])
                continue
            if pending:
                parts.append(pending.decode("utf-8", errors="replace"))
                pending.clear()
            if skip_special and tid in self.special_ids:
                continue
            parts.append(self.tokens[tid])
        if pending:
            parts.append(pending.decode("utf-8", errors="replace"))
        return "".join(parts)

    def to_json(self) -> dict:
        """A JSON-serializable description (the checkpoint file's content)."""
        return {
            "format": TOKENIZER_FORMAT,
            "version": TOKENIZER_VERSION,
            "fingerprint": self.fingerprint,
            "tokens": list(self.tokens),
        }

    def save(self, path: str | Path) -> Path:
        """Writes the vocabulary to ``path`` (a file, or a folder that gets :data:`TOKENIZER_FILE`)."""
        path = Path(path)
        if path.is_dir():
            path = path / TOKENIZER_FILE
        path.write_text(json.dumps(self.to_json(), ensure_ascii=True, indent=0), encoding="utf-8")
        return path

    @classmethod
    def load(cls, path: str | Path) -> WordTokenizer:
        """Reads a vocabulary written by :meth:`save`.

        Raises:
            ValueError: if the file is not a tokenizer file or its fingerprint does not match its tokens.
        """
        path = Path(path)
        if path.is_dir():
            path = path / TOKENIZER_FILE
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != TOKENIZER_FORMAT:
            raise ValueError(f"{path} is not an SC-VLA tokenizer file.")
        tok = cls(data["tokens"])
        if data.get("fingerprint") not in (None, tok.fingerprint):
            raise ValueError(f"{path}: the fingerprint does not match the tokens (a corrupted file?).")
        return tok

    def __repr__(self) -> str:
        return f"WordTokenizer(vocab_size={self.vocab_size}, fingerprint={self.fingerprint[:12]})"
