"""The position expert's network: a small U-Net over RGB-D channels, conditioned on the task's words.

Four levels (``widths``), each two 3x3 conv + GroupNorm + ReLU blocks, halving the resolution between levels;
the coarsest level gets the image's global context (its average pool, broadcast back) and a FiLM scale and
shift from the task's multi-hot word vector; the decoder upsamples with skip connections to a one-channel
logit map at the input resolution. About 0.5 M parameters: it trains on 2 CPU cores in minutes.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F


def _block(c_in: int, c_out: int) -> nn.Sequential:
    groups = 4 if c_out % 4 == 0 else 1
    return nn.Sequential(
        nn.Conv2d(c_in, c_out, 3, padding=1, bias=False),
        nn.GroupNorm(groups, c_out),
        nn.ReLU(inplace=True),
        nn.Conv2d(c_out, c_out, 3, padding=1, bias=False),
        nn.GroupNorm(groups, c_out),
        nn.ReLU(inplace=True),
    )


class PositionNet(nn.Module):
    """``(B, C, H, W)`` channels (+ ``(B, V)`` task words) -> ``(B, H, W)`` actionability logits.

    Args:
        in_channels: input channels.
        widths: channels of the four levels.
        vocab_size: task words (0 = no task conditioning).
    """

    def __init__(self, in_channels: int, widths: list[int] | tuple[int, ...], vocab_size: int = 0):
        super().__init__()
        w1, w2, w3, w4 = widths
        self.enc1 = _block(in_channels, w1)
        self.enc2 = _block(w1, w2)
        self.enc3 = _block(w2, w3)
        self.enc4 = _block(w3, w4)
        self.context = nn.Sequential(nn.Conv2d(2 * w4, w4, 1), nn.ReLU(inplace=True))
        self.vocab_size = vocab_size
        self.film = nn.Linear(vocab_size, 2 * w4) if vocab_size > 0 else None
        if self.film is not None:
            nn.init.zeros_(self.film.weight)
            nn.init.zeros_(self.film.bias)
        self.dec3 = _block(w4 + w3, w3)
        self.dec2 = _block(w3 + w2, w2)
        self.dec1 = _block(w2 + w1, w1)
        self.head = nn.Conv2d(w1, 1, 1)

    def forward(self, x: torch.Tensor, words: torch.Tensor | None = None) -> torch.Tensor:
        """Logits ``(B, H, W)``; ``H`` and ``W`` must be multiples of 8."""
        e1 = self.enc1(x)
        e2 = self.enc2(F.max_pool2d(e1, 2))
        e3 = self.enc3(F.max_pool2d(e2, 2))
        e4 = self.enc4(F.max_pool2d(e3, 2))
        pooled = e4.mean(dim=(2, 3), keepdim=True).expand_as(e4)
        e4 = self.context(torch.cat([e4, pooled], dim=1))
        if self.film is not None:
            if words is None:
                words = torch.zeros(x.shape[0], self.vocab_size, device=x.device, dtype=x.dtype)
            gamma, beta = self.film(words).chunk(2, dim=1)
            e4 = e4 * (1.0 + gamma[..., None, None]) + beta[..., None, None]
        d3 = self.dec3(torch.cat([F.interpolate(e4, size=e3.shape[-2:], mode="bilinear"), e3], dim=1))
        d2 = self.dec2(torch.cat([F.interpolate(d3, size=e2.shape[-2:], mode="bilinear"), e2], dim=1))
        d1 = self.dec1(torch.cat([F.interpolate(d2, size=e1.shape[-2:], mode="bilinear"), e1], dim=1))
        return self.head(d1)[:, 0]
