"""The position expert (Where2Act's role): a learned actionability heat map and its top-k contact points.

:class:`PositionExpert` wraps :class:`~lerobot_scvla.experts.position_net.PositionNet` with its
:class:`~lerobot_scvla.experts.configuration_position.PositionExpertConfig`; a checkpoint is a folder with
``config.json`` and ``model.safetensors`` (:meth:`PositionExpert.save_pretrained`,
:meth:`PositionExpert.from_pretrained`). :meth:`PositionExpert.predict` sees only an
:class:`~lerobot_scvla.experts.views.RGBDView` and returns the heat map (the probability that pulling there
opens the target part) and the top-k contact points — pixels far enough apart (non-maximum suppression) with
their 3-D points back-projected from depth.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from numpy.typing import NDArray
from safetensors.torch import load_file, save_file
from torch.nn import functional as F

from lerobot_scvla.experts.configuration_position import WEIGHTS_NAME, PositionExpertConfig
from lerobot_scvla.experts.features import network_input, task_vector
from lerobot_scvla.experts.position_net import PositionNet
from lerobot_scvla.experts.views import RGBDView


@dataclass(frozen=True)
class ContactPoints:
    """Contact points, best first.

    Attributes:
        pixels: ``(k, 2)`` int ``(u, v)``.
        points: ``(k, 3)`` camera-frame points from depth.
        scores: ``(k,)`` heat-map values in [0, 1].
        heatmap: ``(H, W)`` the full heat map (0 where depth is invalid).
    """

    pixels: NDArray[np.int64]
    points: NDArray[np.float64]
    scores: NDArray[np.float64]
    heatmap: NDArray[np.float32]

    def __len__(self) -> int:
        return int(self.pixels.shape[0])

    def take(self, indices: list[int] | NDArray[np.int64]) -> ContactPoints:
        """The points at ``indices``, in that order (same heat map)."""
        idx = np.asarray(indices, dtype=np.int64)
        return ContactPoints(self.pixels[idx], self.points[idx], self.scores[idx], self.heatmap)


def top_k_pixels(
    heatmap: NDArray[np.floating], valid: NDArray[np.bool_], k: int, radius: float, min_score: float = 0.0
) -> NDArray[np.int64]:
    """``(m, 2)`` ``(u, v)`` of the ``m <= k`` best valid pixels, each at least ``radius`` px from the others.

    Pixels scoring below ``min_score`` are dropped, except the best one, so there is always one when any
    pixel is valid.
    """
    h, w = heatmap.shape
    score = np.where(valid, np.asarray(heatmap, dtype=np.float64), -np.inf)
    vv, uu = np.mgrid[0:h, 0:w]
    picks: list[tuple[int, int]] = []
    r2 = radius * radius
    for _ in range(max(k, 0)):
        flat = int(np.argmax(score))
        v, u = divmod(flat, w)
        best = score[v, u]
        if not np.isfinite(best) or (picks and best < min_score):
            break
        picks.append((u, v))
        score[(uu - u) ** 2 + (vv - v) ** 2 < max(r2, 0.25)] = -np.inf
    return np.asarray(picks, dtype=np.int64).reshape(-1, 2)


class PositionExpert:
    """The learned per-pixel actionability model and its contact-point picker.

    Args:
        config: the network's configuration.
        net: the network (a fresh one when ``None``).
        device: where it runs.
    """

    def __init__(self, config: PositionExpertConfig, net: PositionNet | None = None, device: str = "cpu"):
        self.config = config
        self.net = net or PositionNet(config.in_channels, config.widths, len(config.task_vocab))
        self.device = torch.device(device)
        self.net.to(self.device)

    # ------------------------------------------------------------------------------------- save / load
    def save_pretrained(self, directory: str | Path) -> Path:
        """Writes ``config.json`` and ``model.safetensors`` into ``directory`` and returns it."""
        directory = Path(directory)
        self.config.save_pretrained(directory)
        state = {k: v.detach().cpu().contiguous() for k, v in self.net.state_dict().items()}
        save_file(state, str(directory / WEIGHTS_NAME), metadata={"format": "pt"})
        return directory

    @classmethod
    def from_pretrained(cls, directory: str | Path, device: str = "cpu") -> PositionExpert:
        """Loads a checkpoint folder written by :meth:`save_pretrained` (strictly).

        Raises:
            FileNotFoundError: naming the missing file.
        """
        directory = Path(directory).expanduser()
        config = PositionExpertConfig.from_pretrained(directory)
        weights = directory / WEIGHTS_NAME
        if not weights.is_file():
            raise FileNotFoundError(f"No position expert weights at {weights}.")
        expert = cls(config, device=device)
        expert.net.load_state_dict(load_file(str(weights)), strict=True)
        expert.net.eval()
        return expert

    # ----------------------------------------------------------------------------------------- inference
    def words(self, task: str) -> torch.Tensor:
        """The task's multi-hot word vector over the config's vocabulary."""
        return task_vector(task, self.config.task_vocab)

    @torch.no_grad()
    def heatmap(self, view: RGBDView) -> NDArray[np.float32]:
        """``(H, W)`` actionability in [0, 1] at the view's resolution (0 where depth is invalid)."""
        self.net.eval()
        x = network_input(view, self.config.input_size)[None].to(self.device)
        words = self.words(view.task)[None].to(self.device)
        logits = self.net(x, words)[:, None]
        logits = F.interpolate(logits, size=(view.height, view.width), mode="bilinear", align_corners=False)
        prob = torch.sigmoid(logits)[0, 0].cpu().numpy().astype(np.float32)
        return np.where(view.valid, prob, 0.0).astype(np.float32)

    def predict(self, view: RGBDView, k: int = 5) -> ContactPoints:
        """The heat map and its top-``k`` contact points (see :func:`top_k_pixels`).

        Raises:
            ValueError: when the depth map has no valid pixel.
        """
        if not view.valid.any():
            raise ValueError("The depth map has no valid pixel: the position expert has nothing to point at.")
        heat = self.heatmap(view)
        radius = self.config.nms_radius * view.width
        pixels = top_k_pixels(heat, view.valid, k, radius, self.config.min_score)
        points = view.points[pixels[:, 1], pixels[:, 0]]
        scores = heat[pixels[:, 1], pixels[:, 0]].astype(np.float64)
        return ContactPoints(pixels, points, scores, heat)
