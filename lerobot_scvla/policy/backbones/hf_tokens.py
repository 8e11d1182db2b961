"""A Hugging Face tokenizer behind SC-VLA's tokenizer protocol, and what a processor says about prompts.

:class:`HFTokenizer` is the backbone's :class:`~lerobot_scvla.policy.decoding.TextTokenizer`;
:func:`has_chat_template`, :func:`processor_image_token` and :func:`end_of_turn_id` tell which prompt format
a model takes and which token ends its answers.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Sequence
from typing import Any

CHAT_TEMPLATE_FORMAT = "chat_template"
"""Prompt format: one user turn rendered by the chat template (the model's or ``hf_chat_template``)."""
PROCESSOR_FORMAT = "processor"
"""Prompt format without a chat template: image tokens, then the text; the processor does the rest."""
PROMPT_FORMATS: tuple[str, ...] = (CHAT_TEMPLATE_FORMAT, PROCESSOR_FORMAT)

PROMPT_SENTINEL = "<<<SCVLA_PROMPT_TEXT>>>"
"""Placeholder for the prompt text while a template is rendered (split on afterwards)."""


class HFTokenizer:
    """A Hugging Face tokenizer behind the :class:`~lerobot_scvla.policy.decoding.TextTokenizer` protocol.

    Args:
        tokenizer: the processor's tokenizer.
        eos_id: the token that ends an answer (the chat's end of turn).
        vocab_size: the model's logit width (at least ``len(tokenizer)``).
    """

    def __init__(self, tokenizer: Any, eos_id: int, vocab_size: int):
        self.hf = tokenizer
        self.eos_id = int(eos_id)
        self.vocab_size = max(int(vocab_size), len(tokenizer))
        pad = tokenizer.pad_token_id
        self.pad_id = int(pad if pad is not None else self.eos_id)

    def encode(self, text: str) -> list[int]:
        """Token ids of ``text`` without special tokens."""
        return list(self.hf.encode(text, add_special_tokens=False))

    def decode(self, ids: Sequence[int], skip_special: bool = True) -> str:
        """Text of ``ids`` (no clean-up of spaces, so that it re-encodes to the same text)."""
        return self.hf.decode(
            [int(i) for i in ids], skip_special_tokens=skip_special, clean_up_tokenization_spaces=False
        )

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the vocabulary (token -> id), special tokens included."""
        vocab = sorted(self.hf.get_vocab().items(), key=lambda kv: kv[1])
        return hashlib.sha256(json.dumps(vocab, ensure_ascii=True).encode("utf-8")).hexdigest()

    def __repr__(self) -> str:
        return f"HFTokenizer({type(self.hf).__name__}, vocab_size={self.vocab_size}, eos_id={self.eos_id})"


def has_chat_template(processor: Any) -> bool:
    """Whether the processor (or its tokenizer) carries a chat template."""
    tokenizer = getattr(processor, "tokenizer", None)
    return bool(getattr(processor, "chat_template", None) or getattr(tokenizer, "chat_template", None))


def processor_image_token(processor: Any) -> str | None:
    """The image placeholder the processor expands (``processor.image_token``, else the tokenizer's)."""
    for owner in (processor, getattr(processor, "tokenizer", None)):
        token = getattr(owner, "image_token", None)
        if isinstance(token, str) and token:
            return token
    return None


def end_of_turn_id(processor: Any, chat_template: str | None, use_chat_template: bool = True) -> int:
    """The token that closes an assistant turn in the chat template (else the tokenizer's end token).

    Args:
        processor: the model's processor.
        chat_template: a template overriding the processor's (``None``: the processor's own).
        use_chat_template: ``False`` in the processor prompt format: the tokenizer's end token.

    Raises:
        ValueError: if neither exists.
    """
    tok = processor.tokenizer
    if not use_chat_template:
        if tok.eos_token_id is None:
            raise ValueError("The tokenizer has no end token to close an answer with.")
        return int(tok.eos_token_id)
    messages = [
        {"role": "user", "content": [{"type": "text", "text": "x"}]},
        {"role": "assistant", "content": [{"type": "text", "text": PROMPT_SENTINEL}]},
    ]
    try:
        text = processor.apply_chat_template(messages, tokenize=False, chat_template=chat_template)
        tail = text.split(PROMPT_SENTINEL, 1)[1]
        ids = tok.encode(tail, add_special_tokens=False)
        special = set(tok.all_special_ids) | {
            i for i, t in getattr(tok, "added_tokens_decoder", {}).items() if getattr(t, "special", False)
        }
        if ids and ids[0] in special:
            return int(ids[0])
    except Exception as err:  # noqa: BLE001  (a template without an assistant turn falls back below)
        logging.debug("No end-of-turn token from the chat template: %s", err)
    if tok.eos_token_id is None:
        raise ValueError("The tokenizer has no end token and the chat template no end-of-turn token.")
    return int(tok.eos_token_id)


def choose_prompt_format(processor: Any, chat_template: str | None, name: str, model_type: str = "?") -> str:
    """The chat template (``--policy.hf.chat_template``, else the model's), else the processor's own format.

    Raises:
        ValueError: if the processor has neither a chat template nor an image token.
    """
    image_token = processor_image_token(processor)
    if chat_template:
        fmt, why = CHAT_TEMPLATE_FORMAT, "the chat template of --policy.hf.chat_template"
    elif has_chat_template(processor):
        fmt, why = CHAT_TEMPLATE_FORMAT, "the model's chat template"
    elif image_token is not None:
        fmt = PROCESSOR_FORMAT
        why = (
            f"no chat template: {type(processor).__name__}'s own format, "
            f"{image_token!r} once per image before the prompt text"
        )
    else:
        raise ValueError(
            f"{name!r} ({model_type}) has neither a chat template nor an image token in its "
            f"processor ({type(processor).__name__}), so SC-VLA cannot place its images and prompt; "
            "pass a chat template with --policy.hf.chat_template='<jinja template>' (docs/backbones.md)."
        )
    logging.info("HF backbone %r (%s): prompt format %r (%s).", name, model_type, fmt, why)
    return fmt


def make_hf_tokenizer(
    processor: Any, chat_template: str | None, prompt_format: str, logit_width: int | None = None
) -> HFTokenizer:
    """The processor's tokenizer with the end token of ``prompt_format`` (the backbone and the pre-processor).

    Args:
        processor: the model's processor.
        chat_template: a template overriding the processor's (``None``: its own).
        prompt_format: :data:`CHAT_TEMPLATE_FORMAT` or :data:`PROCESSOR_FORMAT`.
        logit_width: the model's logit width (``None``: the tokenizer's length).
    """
    eos_id = end_of_turn_id(processor, chat_template, prompt_format == CHAT_TEMPLATE_FORMAT)
    width = logit_width if logit_width is not None else len(processor.tokenizer)
    return HFTokenizer(processor.tokenizer, eos_id, width)
