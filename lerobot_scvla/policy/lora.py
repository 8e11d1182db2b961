"""The policy's own LoRA adapters, hand-written so their weights sit in ``model.safetensors`` by stable names.

A :class:`LoRALinear` wraps a linear layer: ``y = base(x) + (alpha / r) * B A dropout(x)``, with ``B``
initialized to zero so a fresh adapter changes nothing. The base stays reachable as ``<name>.base`` (LeRobot's
``--peft`` wrapper can still target it).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import torch
from torch import nn


class LoRALinear(nn.Module):
    """A linear layer plus a low-rank update.

    Args:
        base: the wrapped layer.
        rank: adapter rank (> 0).
        alpha: scaling numerator.
        dropout: dropout on the adapter's input.
    """

    def __init__(self, base: nn.Linear, rank: int, alpha: float, dropout: float = 0.0):
        super().__init__()
        if rank <= 0:
            raise ValueError(f"LoRA rank must be > 0, got {rank}.")
        self.base = base
        self.rank = rank
        self.scaling = alpha / rank
        self.lora_a = nn.Parameter(torch.empty(rank, base.in_features))
        self.lora_b = nn.Parameter(torch.zeros(base.out_features, rank))
        nn.init.kaiming_uniform_(self.lora_a, a=math.sqrt(5))
        self.dropout = nn.Dropout(dropout) if dropout > 0 else nn.Identity()

    @property
    def weight(self) -> torch.Tensor:
        """The base weight (for code that inspects ``.weight``)."""
        return self.base.weight

    @property
    def in_features(self) -> int:
        """Input width."""
        return self.base.in_features

    @property
    def out_features(self) -> int:
        """Output width."""
        return self.base.out_features

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Base output plus the scaled low-rank update."""
        update = nn.functional.linear(nn.functional.linear(self.dropout(x), self.lora_a), self.lora_b)
        return self.base(x) + self.scaling * update

    def merged_weight(self) -> torch.Tensor:
        """``W + (alpha / r) B A``: the equivalent plain weight."""
        return self.base.weight + self.scaling * (self.lora_b @ self.lora_a)


def inject_lora(
    module: nn.Module, targets: Sequence[str], rank: int, alpha: float, dropout: float = 0.0
) -> list[str]:
    """Wraps every ``nn.Linear`` whose attribute name is in ``targets`` with :class:`LoRALinear`.

    Returns:
        The qualified names of the wrapped layers, in module order.

    Raises:
        ValueError: if no layer matched.
    """
    wanted = set(targets)
    found: list[tuple[nn.Module, str, str]] = []
    for parent_name, parent in module.named_modules():
        for child_name, child in parent.named_children():
            if child_name in wanted and isinstance(child, nn.Linear):
                found.append((parent, child_name, f"{parent_name}.{child_name}".lstrip(".")))
    if not found:
        raise ValueError(f"No linear layer named one of {sorted(wanted)} to put LoRA adapters on.")
    for parent, child_name, _ in found:
        setattr(parent, child_name, LoRALinear(getattr(parent, child_name), rank, alpha, dropout))
    return [name for _, _, name in found]


def lora_parameters(module: nn.Module) -> Iterator[nn.Parameter]:
    """The adapters' parameters (``lora_a``, ``lora_b``) under ``module``."""
    for sub in module.modules():
        if isinstance(sub, LoRALinear):
            yield sub.lora_a
            yield sub.lora_b
