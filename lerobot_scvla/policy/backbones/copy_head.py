"""A pointer head that lets the language model copy pose bins from its prompt (``--policy.tiny.copy_head``).

A correction prompt carries the failed pose and an expert's suggested pose as bin tokens; the corrected
answer is usually the suggestion, or a mix of the suggestion's point and an orientation of the model's own.
Copying a number from the prompt is hard to learn through the vocabulary alone with a few hundred correction
frames (the tiny model's corrected point was a candidate's in 1.5 % of its corrections, docs/evaluation.md).
This head is the pointer-generator mixture (See, Liu and Manning, "Get To The Point", ACL 2017): at every
answer position the model's next-token distribution is

    p(w) = g * softmax(vocabulary logits)(w) + (1 - g) * sum over prompt positions i with token w of a_i

where ``a`` is an attention of the answer position's hidden state over the prompt's copyable tokens (the pose
bins) and ``g`` a learned gate. The model decides per value whether to copy it (and from where: the
suggestion, the failed pose) or to predict it, so it can combine an expert's point with its own orientation.
A prompt without copyable tokens (the fast prompt) gets the plain vocabulary distribution (``g = 1``).

The head returns log-probabilities; they are valid logits for cross-entropy, the soft bin loss and the
grammar-constrained decoder (which renormalizes over the allowed tokens).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import nn

GATE_BIAS = 2.0
"""The gate's initial bias: the head starts near the plain vocabulary distribution (g = sigmoid(2) = 0.88)."""

_MIN_PROB = 1e-9


class PromptCopyHead(nn.Module):
    """Mixes the vocabulary distribution with a copy distribution over the prompt's copyable tokens.

    Args:
        width: the language model's hidden size.
        vocab_size: the vocabulary size.
        copyable_ids: the token ids that may be copied (the pose bins' single tokens).
    """

    def __init__(self, width: int, vocab_size: int, copyable_ids: Sequence[int]):
        super().__init__()
        if not copyable_ids:
            raise ValueError("The copy head needs at least one copyable token id (the pose bins' tokens).")
        self.query = nn.Linear(width, width, bias=False)
        self.key = nn.Linear(width, width, bias=False)
        self.gate = nn.Linear(width, 1)
        nn.init.zeros_(self.gate.weight)
        nn.init.constant_(self.gate.bias, GATE_BIAS)
        copyable = torch.zeros(vocab_size, dtype=torch.bool)
        copyable[torch.as_tensor(list(copyable_ids), dtype=torch.long)] = True
        self.register_buffer("copyable", copyable, persistent=False)
        self.scale = 1.0 / math.sqrt(width)

    def forward(
        self,
        logits: torch.Tensor,
        hidden: torch.Tensor,
        prompt_hidden: torch.Tensor,
        prompt_ids: torch.Tensor,
    ) -> torch.Tensor:
        """Log-probabilities of the mixture.

        Args:
            logits: ``(B, L, V)`` vocabulary logits of ``L`` answer positions.
            hidden: ``(B, L, D)`` their last hidden states.
            prompt_hidden: ``(B, P, D)`` the prompt tokens' last hidden states (padded).
            prompt_ids: ``(B, P)`` the prompt's token ids; ``-1`` marks padding.

        Returns:
            ``(B, L, V)`` log-probabilities.
        """
        valid = prompt_ids >= 0
        mask = valid & self.copyable[prompt_ids.clamp(min=0)]
        vocab = torch.softmax(logits.float(), dim=-1)
        has_copy = mask.any(dim=-1)
        if not bool(has_copy.any()):
            return torch.log(vocab.clamp(min=_MIN_PROB))
        scores = (
            torch.einsum("bld,bpd->blp", self.query(hidden), self.key(prompt_hidden)).float() * self.scale
        )
        scores = scores.masked_fill(~mask[:, None, :], float("-inf"))
        # Rows without a copyable token would softmax over nothing (NaN): any finite attention will do, their
        # gate is 1 below.
        attn = torch.softmax(scores.masked_fill(~has_copy[:, None, None], 0.0), dim=-1)
        copy = torch.zeros_like(vocab).scatter_add_(
            2, prompt_ids.clamp(min=0)[:, None, :].expand(-1, attn.shape[1], -1), attn
        )
        gate = torch.sigmoid(self.gate(hidden).float())
        gate = torch.where(has_copy[:, None, None], gate, torch.ones_like(gate))
        return torch.log((gate * vocab + (1.0 - gate) * copy).clamp(min=_MIN_PROB))


__all__ = ["GATE_BIAS", "PromptCopyHead"]
