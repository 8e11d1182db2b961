"""The position network's input: per-pixel RGB-D channels and the task's words.

Channels (:data:`INPUT_CHANNELS`), all at the network's square input size:

* ``r, g, b``: the image, standardized with ImageNet statistics;
* ``depth``: depth minus the median depth of the valid pixels, in object radii (the scenes normalize objects
  to one radius, so this is scale-free), 0 where invalid;
* ``nx, ny, nz``: the outward surface normal from the depth map (camera frame);
* ``valid``: 1 where depth is valid;
* ``u, v``: pixel coordinates in [-1, 1] (the camera looks at the object's centre).

A horizontal flip (training augmentation) mirrors the image, negates ``nx`` and ``u``
(:func:`flip_horizontal`). The task's words become a multi-hot vector over the vocabulary seen in training
(:func:`task_words`); words outside it are ignored.
"""

from __future__ import annotations

import re

import numpy as np
import torch
from torch.nn import functional as F

from lerobot_scvla.experts.views import RGBDView

INPUT_CHANNELS: tuple[str, ...] = ("r", "g", "b", "depth", "nx", "ny", "nz", "valid", "u", "v")
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
DEPTH_SCALE = 1.0
"""Depth offsets are divided by this (scene units; objects have radius 1)."""
STOP_WORDS = frozenset({"the", "a", "an", "of", "to"})
_NX = INPUT_CHANNELS.index("nx")
_U = INPUT_CHANNELS.index("u")


def task_words(task: str) -> list[str]:
    """The lower-case content words of a task (``open the drawer`` -> ``["open", "drawer"]``)."""
    return [w for w in re.findall(r"[a-z]+", task.lower()) if w not in STOP_WORDS]


def task_vector(task: str, vocab: list[str]) -> torch.Tensor:
    """``(len(vocab),)`` multi-hot vector of the task's words that are in ``vocab``."""
    out = torch.zeros(len(vocab))
    index = {w: i for i, w in enumerate(vocab)}
    for w in task_words(task):
        if w in index:
            out[index[w]] = 1.0
    return out


def network_input(view: RGBDView, size: int) -> torch.Tensor:
    """``(C, size, size)`` float32 input channels of ``view`` (see the module docstring)."""
    valid = view.valid
    depth = view.depth.astype(np.float64)
    offset = np.zeros_like(depth)
    if valid.any():
        offset = np.where(valid, (depth - np.median(depth[valid])) / DEPTH_SCALE, 0.0)
    rgb = torch.from_numpy(view.rgb).permute(2, 0, 1).float() / 255.0
    mean = torch.tensor(IMAGENET_MEAN).view(3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(3, 1, 1)
    rgb = (rgb - mean) / std
    geometry = torch.from_numpy(
        np.concatenate([offset[None], view.normals.transpose(2, 0, 1), valid[None].astype(np.float64)])
    ).float()
    smooth = F.interpolate(rgb[None], size=(size, size), mode="bilinear", align_corners=False, antialias=True)
    sharp = F.interpolate(geometry[None], size=(size, size), mode="nearest")
    lin = torch.linspace(-1.0, 1.0, size)
    vv, uu = torch.meshgrid(lin, lin, indexing="ij")
    return torch.cat([smooth[0], sharp[0], uu[None], vv[None]], dim=0).contiguous()


def flip_horizontal(x: torch.Tensor) -> torch.Tensor:
    """Mirrors ``(..., C, H, W)`` inputs left-right, negating the ``nx`` and ``u`` channels."""
    out = x.flip(-1).clone()
    out[..., _NX, :, :] *= -1.0
    out[..., _U, :, :] *= -1.0
    return out
