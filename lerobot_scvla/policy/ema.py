"""An exponential moving average of the trainable weights, for continual learning.

Kept as buffers (so it is saved in ``model.safetensors``) and updated by the policy's ``update()`` after
every optimizer step.

``shadow = decay * shadow + (1 - decay) * weight`` (the paper's CPL uses ``decay = 0.999``). The first update
copies the weights (also when a checkpoint without an EMA is loaded: ``initialized`` stays 0 until then).
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import torch
from torch import nn


def _buffer_name(param_name: str) -> str:
    return param_name.replace(".", "__")


class ParameterEMA(nn.Module):
    """Shadow copies of some parameters.

    Args:
        named_parameters: ``(name, parameter)`` pairs to average (the trainable ones).
        decay: the EMA decay in (0, 1).
    """

    def __init__(self, named_parameters: Sequence[tuple[str, nn.Parameter]], decay: float):
        super().__init__()
        if not 0.0 < decay < 1.0:
            raise ValueError(f"EMA decay must be in (0, 1), got {decay}.")
        self.decay = decay
        self._targets: list[tuple[str, nn.Parameter]] = list(named_parameters)
        for name, param in self._targets:
            self.register_buffer(_buffer_name(name), param.detach().clone())
        self.register_buffer("initialized", torch.zeros((), dtype=torch.long))
        self.register_buffer("num_updates", torch.zeros((), dtype=torch.long))

    def _pairs(self) -> Iterator[tuple[torch.Tensor, nn.Parameter]]:
        for name, param in self._targets:
            yield getattr(self, _buffer_name(name)), param

    @torch.no_grad()
    def update(self) -> None:
        """One EMA step (or the initial copy)."""
        first = not bool(self.initialized)
        for shadow, param in self._pairs():
            if first:
                shadow.copy_(param.detach())
            else:
                shadow.lerp_(param.detach().to(shadow.dtype), 1.0 - self.decay)
        self.initialized.fill_(1)
        self.num_updates += 1

    @contextmanager
    def applied(self) -> Iterator[None]:
        """Temporarily puts the averaged weights into the model (no-op before the first update)."""
        if not bool(self.initialized):
            yield
            return
        saved = [param.detach().clone() for _, param in self._pairs()]
        with torch.no_grad():
            for shadow, param in self._pairs():
                param.copy_(shadow)
        try:
            yield
        finally:
            with torch.no_grad():
                for (_, param), old in zip(self._pairs(), saved, strict=True):
                    param.copy_(old)

    @torch.no_grad()
    def copy_to_model(self) -> None:
        """Writes the averaged weights into the model for good."""
        if bool(self.initialized):
            for shadow, param in self._pairs():
                param.copy_(shadow)
