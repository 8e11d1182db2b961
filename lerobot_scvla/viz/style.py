"""Colours and labels, shared by the Rerun recording and the PNG summary.

* The **up** arrow (and the contact point) is coloured by the attempt's **outcome**: green success, red
  failure, grey unknown or stopped.
* The **forward** arrow is coloured by the **system** that produced the pose: blue fast, purple slow,
  gold a dataset's verified action.
* Candidates are coloured by their score (low = pale yellow, high = orange-red).
"""

from __future__ import annotations

import numpy as np

RGB = tuple[int, int, int]

SUCCESS: RGB = (40, 180, 70)
FAILURE: RGB = (220, 40, 50)
UNKNOWN: RGB = (150, 150, 150)

FAST: RGB = (30, 120, 230)
SLOW: RGB = (150, 60, 200)
ACTION: RGB = (240, 180, 0)
OTHER: RGB = (120, 120, 120)

AFFORDANCE: RGB = (0, 220, 200)
CLOUD_FALLBACK: RGB = (170, 170, 180)

_SYSTEMS: dict[str, RGB] = {
    "fast": FAST, "fast_resample": FAST, "fast_then_experts": SLOW, "slow": SLOW, "action": ACTION,
    "stop": OTHER, "other": OTHER,
}  # fmt: skip
_MARKERS: dict[str, str] = {
    "fast": "o", "fast_resample": "^", "fast_then_experts": "v", "slow": "s", "action": "*", "stop": "x",
    "other": "D",
}  # fmt: skip


def outcome_colour(outcome: str) -> RGB:
    """The colour of ``success`` / ``failure`` / ``stopped`` / ``unknown``."""
    return {"success": SUCCESS, "failure": FAILURE}.get(outcome, UNKNOWN)


def system_colour(system: str) -> RGB:
    """The colour of ``fast`` / ``slow`` / ``action`` / anything else."""
    return _SYSTEMS.get(system, OTHER)


def system_marker(system: str) -> str:
    """A matplotlib marker per system (circle fast, square slow, star action)."""
    return _MARKERS.get(system, "D")


def score_colours(scores: np.ndarray) -> np.ndarray:
    """``(K, 3)`` uint8 colours from pale yellow (lowest score) to orange-red (highest)."""
    s = np.asarray(scores, dtype=np.float64).reshape(-1)
    if s.size == 0:
        return np.zeros((0, 3), dtype=np.uint8)
    span = s.max() - s.min()
    t = (s - s.min()) / span if span > 1e-12 else np.ones_like(s)
    lo, hi = np.array([255.0, 235.0, 120.0]), np.array([235.0, 70.0, 20.0])
    return (lo + t[:, None] * (hi - lo)).round().astype(np.uint8)


def unit(rgb: RGB) -> tuple[float, float, float]:
    """An RGB colour in matplotlib's [0, 1] range."""
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0)


def heatmap_rgba(heatmap: np.ndarray, alpha: float = 0.6) -> np.ndarray:
    """``(H, W, 4)`` uint8 overlay of a heat map (normalized to [0, 1]; transparent where it is 0)."""
    h = np.asarray(heatmap, dtype=np.float64)
    h = np.nan_to_num(h, nan=0.0)
    span = h.max() - h.min()
    t = (h - h.min()) / span if span > 1e-12 else np.zeros_like(h)
    # Black-body-like ramp: dark red -> orange -> yellow.
    r = np.clip(3.0 * t, 0.0, 1.0)
    g = np.clip(3.0 * t - 1.0, 0.0, 1.0)
    b = np.clip(3.0 * t - 2.0, 0.0, 1.0)
    a = alpha * t
    return (np.stack([r, g, b, a], axis=-1) * 255.0).round().astype(np.uint8)


def attempt_caption(system: str, outcome: str, cause: str, displacement: float | None) -> str:
    """``slow · failure (position) · Δq=0.02`` and the like."""
    text = f"{system} · {outcome}"
    if outcome == "failure" and cause not in ("", "none"):
        text += f" ({cause})"
    if displacement is not None and outcome != "stopped":
        text += f" · Δq={displacement:+.2f}"
    return text
