"""Backbones of the SC-VLA policy, by name (``--policy.backbone``).

``tiny`` (default): EfficientNet-Lite0 (ImageNet weights from PyPI) + projector + a small Llama trained fully.
Any other value is a Hugging Face image-text-to-text model, by Hub id or local folder
(:class:`~lerobot_scvla.policy.backbones.hf.HFBackbone`: base frozen, LoRA adapters). Both sit behind the same
interface (:class:`~lerobot_scvla.policy.backbones.base.VLMBackbone`).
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


def _make_hf(config: SCVLAConfig, assets_dir: Path | None) -> VLMBackbone:
    from lerobot_scvla.policy.backbones.hf import HFBackbone
    from lerobot_scvla.policy.backbones.hf_loading import resolve_model_name

    # A local folder is made absolute here, so the checkpoint's config.json names it wherever it runs from.
    config.backbone = resolve_model_name(config.backbone)
    return HFBackbone(config, assets_dir)


BACKBONES: dict[str, Callable[[SCVLAConfig, Path | None], VLMBackbone]] = {"tiny": _make_tiny}
"""Backbone factories by name: ``(config, checkpoint folder or None) -> backbone``."""

ASSET_FILES: dict[str, tuple[str, ...]] = {"tiny": ("scvla_tokenizer.json",)}
"""Files beside ``model.safetensors`` a named backbone reads back from a checkpoint."""

HF_ASSET_FILES: tuple[str, ...] = ("scvla_hf_backbone.json",)
"""The same for a Hugging Face backbone (what the checkpoint's base must match)."""


def is_hf_backbone(name: str) -> bool:
    """Whether ``--policy.backbone=name`` means a Hugging Face model (any name that is not registered)."""
    return name not in BACKBONES


def asset_files(name: str) -> tuple[str, ...]:
    """The asset files a checkpoint of backbone ``name`` carries."""
    return ASSET_FILES.get(name, ()) if not is_hf_backbone(name) else HF_ASSET_FILES


def make_backbone(config: SCVLAConfig, assets_dir: str | Path | None = None) -> VLMBackbone:
    """Builds ``config.backbone``, reading its assets from a checkpoint folder when given.

    A registered name builds that backbone; any other name loads a Hugging Face image-text-to-text model.

    Raises:
        ValueError: if the name is neither registered nor a loadable Hugging Face model (a
            ``ModelNotFoundError`` naming the registered backbones), or the model does not fit.
    """
    factory = BACKBONES.get(config.backbone)
    assets = Path(assets_dir) if assets_dir is not None else None
    if factory is not None:
        return factory(config, assets)
    if not config.backbone.strip():
        raise ValueError(
            f"--policy.backbone is empty; known: {', '.join(BACKBONES)} or a Hugging Face model."
        )
    from lerobot_scvla.policy.backbones.hf_loading import ModelNotFoundError

    try:
        return _make_hf(config, assets)
    except ModelNotFoundError as err:
        raise ModelNotFoundError(f"{err} (registered backbones: {', '.join(BACKBONES)}).") from err


__all__ = [
    "ASSET_FILES",
    "BACKBONES",
    "HF_ASSET_FILES",
    "ImageList",
    "VLMBackbone",
    "asset_files",
    "is_hf_backbone",
    "make_backbone",
]
