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


CAPTION_HEIGHT = 14


def contact_sheet(
    rgbs: Sequence[NDArray[np.uint8]],
    depths: Sequence[NDArray[np.float32]],
    captions: Sequence[str],
    columns: int = 6,
) -> NDArray[np.uint8]:
    """A grid of cells, ``columns`` per row; each cell is a caption, the RGB view and the depth below it.

    All views must share one size.
    """
    from PIL import Image, ImageDraw

    h, w = rgbs[0].shape[:2]
    cols = max(1, min(columns, len(rgbs)))
    rows = -(-len(rgbs) // cols)
    cell_h = CAPTION_HEIGHT + 2 * h
    sheet = Image.new("RGB", (w * cols, cell_h * rows), "white")
    draw = ImageDraw.Draw(sheet)
    for i, (rgb, depth, caption) in enumerate(zip(rgbs, depths, captions, strict=True)):
        x, y = (i % cols) * w, (i // cols) * cell_h
        sheet.paste(Image.fromarray(rgb), (x, y + CAPTION_HEIGHT))
        sheet.paste(Image.fromarray(depth_to_grey(depth)), (x, y + CAPTION_HEIGHT + h))
        draw.text((x + 2, y + 1), caption[: max(4, w // 6)], fill="black")
    return np.asarray(sheet)
