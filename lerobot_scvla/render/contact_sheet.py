"""A contact sheet: rendered views side by side (RGB above depth), each captioned, as one PNG-ready image."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray


def depth_to_grey(depth: NDArray[np.float32]) -> NDArray[np.uint8]:
    """``(H, W, 1)`` depth as ``(H, W, 3)`` grey (near = bright, background black)."""
    d = depth[..., 0]
    hit = d > 0
    grey = np.zeros_like(d)
    if hit.any():
        lo, hi = float(d[hit].min()), float(d[hit].max())
        grey[hit] = 1.0 - 0.8 * (d[hit] - lo) / max(hi - lo, 1e-6)
    return np.repeat((grey * 255).astype(np.uint8)[..., None], 3, axis=-1)


def contact_sheet(
    rgbs: Sequence[NDArray[np.uint8]], depths: Sequence[NDArray[np.float32]], captions: Sequence[str]
) -> NDArray[np.uint8]:
    """One column per view: caption, RGB, depth. All views must share one size."""
    from PIL import Image, ImageDraw

    h, w = rgbs[0].shape[:2]
    bar = 14
    sheet = Image.new("RGB", (w * len(rgbs), bar + 2 * h), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (rgb, depth, caption) in enumerate(zip(rgbs, depths, captions, strict=True)):
        sheet.paste(Image.fromarray(rgb), (i * w, bar))
        sheet.paste(Image.fromarray(depth_to_grey(depth)), (i * w, bar + h))
        draw.text((i * w + 2, 1), caption[: max(4, w // 6)], fill="black")
    return np.asarray(sheet)
