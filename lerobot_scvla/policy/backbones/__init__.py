"""Backbones of the SC-VLA policy, by name (``--policy.backbone``).

``tiny`` (default): EfficientNet-Lite0 (ImageNet weights from PyPI) + projector + a small Llama trained fully.
A later backbone wraps any Hugging Face image-text-to-text model by name or path behind the same interface
(:class:`~lerobot_scvla.policy.backbones.base.VLMBackbone`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from lerobot_scvla.policy.backbones.base import ImageList, VLMBackbone

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig


def _make_tiny(config: SCVLAConfig, assets_dir: Path | None) -> VLMBackbone:
    from lerobot_scvla.policy.backbones.tiny import TinyBackbone
    from lerobot_scvla.policy.tokenizer import TOKENIZER_FILE, WordTokenizer

    tokenizer = None
    if assets_dir is not None and (Path(assets_dir) / TOKENIZER_FILE).is_file():
        tokenizer = WordTokenizer.load(Path(assets_dir) / TOKENIZER_FILE)
    return TinyBackbone(config, tokenizer)


BACKBONES: dict[str, Callable[[SCVLAConfig, Path | None], VLMBackbone]] = {"tiny": _make_tiny}
"""Backbone factories: ``(config, checkpoint folder or None) -> backbone``."""

ASSET_FILES: dict[str, tuple[str, ...]] = {"tiny": ("scvla_tokenizer.json",)}
"""Files beside ``model.safetensors`` a backbone reads back from a checkpoint."""


def make_backbone(config: SCVLAConfig, assets_dir: str | Path | None = None) -> VLMBackbone:
    """Builds ``config.backbone``, reading its assets (tokenizer) from a checkpoint folder when given.

    Raises:
        ValueError: naming the known backbones.
    """
    factory = BACKBONES.get(config.backbone)
    if factory is None:
        raise ValueError(f"Unknown backbone {config.backbone!r}; known: {', '.join(BACKBONES)}.")
    return factory(config, Path(assets_dir) if assets_dir is not None else None)


__all__ = ["ASSET_FILES", "BACKBONES", "ImageList", "VLMBackbone", "make_backbone"]
