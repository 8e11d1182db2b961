"""Candidate contact points drawn and numbered on the image, for the reasoning expert (paper, Figure 3)."""

from __future__ import annotations

import io

import numpy as np
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

MARKER_COLOURS: tuple[tuple[int, int, int], ...] = (
    (230, 25, 75),
    (60, 180, 75),
    (0, 130, 200),
    (245, 130, 48),
    (145, 30, 180),
    (70, 240, 240),
    (240, 50, 230),
    (210, 245, 60),
)


def draw_numbered_points(rgb: NDArray[np.uint8], pixels: NDArray[np.integer], size: int = 448) -> Image.Image:
    """The image upscaled to ``size`` px wide with point ``i`` marked as a disc labelled ``i + 1``.

    Args:
        rgb: ``(H, W, 3)`` uint8 image.
        pixels: ``(m, 2)`` ``(u, v)`` pixel coordinates in ``rgb``.
        size: width of the drawn image (the height keeps the aspect ratio); a VLM reads small numbers
            poorly on a 128 px image.
    """
    h, w = rgb.shape[:2]
    scale = size / w
    image = Image.fromarray(np.ascontiguousarray(rgb)).resize((size, max(1, round(h * scale))), Image.BICUBIC)
    draw = ImageDraw.Draw(image)
    radius = max(6, size // 45)
    font = ImageFont.load_default(size=int(radius * 1.4))
    for i, (u, v) in enumerate(np.asarray(pixels, dtype=np.float64).reshape(-1, 2)):
        cx, cy = (u + 0.5) * scale, (v + 0.5) * scale
        colour = MARKER_COLOURS[i % len(MARKER_COLOURS)]
        draw.ellipse(
            (cx - radius, cy - radius, cx + radius, cy + radius), fill=colour, outline=(255, 255, 255)
        )
        draw.text(
            (cx, cy),
            str(i + 1),
            fill=(255, 255, 255),
            font=font,
            anchor="mm",
            stroke_width=1,
            stroke_fill=(0, 0, 0),
        )
    return image


def png_bytes(image: Image.Image) -> bytes:
    """The image as PNG bytes."""
    buffer = io.BytesIO()
    image.save(buffer, format="PNG")
    return buffer.getvalue()
