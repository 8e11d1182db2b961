"""Loading a Hugging Face image-text-to-text model and its processor by Hub id or local folder.

:func:`load_hf_parts` is what :class:`~lerobot_scvla.policy.backbones.hf.HFBackbone` loads its base with;
:func:`resolve_dtype` picks the base weights' dtype for ``--policy.hf.torch_dtype``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
from torch import nn

from lerobot_scvla.policy.configuration_blocks import TORCH_DTYPES


class ModelNotFoundError(ValueError):
    """``--policy.backbone`` names no loadable model (not a folder, not a Hub id in reach)."""


def resolve_dtype(name: str, device: str | None) -> torch.dtype:
    """The base weights' dtype for ``--policy.hf.torch_dtype`` on ``device``.

    ``auto``: ``bfloat16`` on a CUDA GPU that supports it, ``float16`` on an older CUDA GPU, ``float32``
    elsewhere (CPU, MPS).

    Raises:
        ValueError: for a name outside :data:`TORCH_DTYPES`.
    """
    if name not in TORCH_DTYPES:
        raise ValueError(f"torch_dtype={name!r} is not one of {', '.join(TORCH_DTYPES)}.")
    if name != "auto":
        return getattr(torch, name)
    if device and str(device).startswith("cuda") and torch.cuda.is_available():
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    return torch.float32


def _looks_like_path(name: str) -> bool:
    return name.startswith(("/", "./", "../", "~")) or name.count("/") > 1 or Path(name).expanduser().exists()


def resolve_model_name(name: str) -> str:
    """A local folder made absolute (so a checkpoint's ``config.json`` finds it again), or the Hub id.

    Raises:
        ValueError: for a path that is not a folder.
    """
    path = Path(name).expanduser()
    if path.is_dir():
        return str(path.resolve())
    if _looks_like_path(name):
        raise ModelNotFoundError(
            f"--policy.backbone={name!r} looks like a local path but is not a folder (a model folder holds "
            "config.json, the weights and the processor files written by save_pretrained)."
        )
    return name


def load_hf_processor(
    name: str, trust_remote_code: bool = False, revision: str | None = None, model_type: str = "?"
) -> Any:
    """Loads an image-text-to-text model's processor (its image processor and tokenizer), with clear errors.

    Args:
        name: a Hub id or a local folder.
        trust_remote_code: let ``transformers`` run code shipped with the model (only when asked).
        revision: a Hub revision, ``None`` for the default.
        model_type: the model's type, for the messages.

    Raises:
        ValueError: if AutoProcessor cannot load one, or it lacks an image processor or a tokenizer.
    """
    from transformers import AutoProcessor

    hub = {"trust_remote_code": trust_remote_code, **({"revision": revision} if revision else {})}
    try:
        processor = AutoProcessor.from_pretrained(name, **hub)
    except (OSError, ValueError, TypeError) as err:
        raise ValueError(
            f"{name!r} ({model_type}) has no processor that AutoProcessor can load "
            f"(processor_config.json / preprocessor_config.json and the tokenizer files): {err}"
        ) from err
    if getattr(processor, "image_processor", None) is None or getattr(processor, "tokenizer", None) is None:
        raise ValueError(
            f"{name!r} ({model_type}): AutoProcessor gave a {type(processor).__name__}, not a processor with "
            "an image processor and a tokenizer; SC-VLA needs an image-text-to-text model's processor."
        )
    return processor


def load_hf_parts(
    name: str,
    dtype: torch.dtype,
    trust_remote_code: bool = False,
    revision: str | None = None,
) -> tuple[nn.Module, Any]:
    """Loads ``(model, processor)`` of an image-text-to-text model, with clear errors.

    Args:
        name: a Hub id or a local folder.
        dtype: the weights' dtype.
        trust_remote_code: let ``transformers`` run code shipped with the model (only when asked).
        revision: a Hub revision (branch, tag or commit), ``None`` for the default.

    Raises:
        ModelNotFoundError: if the model cannot be found.
        ValueError: if it is not an image-text-to-text model or has no processor with an image processor.
    """
    from transformers import AutoConfig, AutoModelForImageTextToText

    hub = {"trust_remote_code": trust_remote_code, **({"revision": revision} if revision else {})}
    try:
        model_config = AutoConfig.from_pretrained(name, **hub)
    except (OSError, ValueError) as err:
        raise ModelNotFoundError(
            f"--policy.backbone={name!r} is neither a registered backbone nor a loadable Hugging Face model "
            f"(a Hub id in the local cache when offline, or a folder written by save_pretrained): {err}"
        ) from err
    model_type = getattr(model_config, "model_type", "?")
    processor = load_hf_processor(name, trust_remote_code, revision, model_type)
    try:
        model = AutoModelForImageTextToText.from_pretrained(name, dtype=dtype, **hub)
    except ValueError as err:
        raise ValueError(
            f"{name!r} is a {model_type!r} model, which AutoModelForImageTextToText cannot load: SC-VLA "
            f"needs an image-text-to-text model (e.g. SmolVLM, Idefics3, Qwen2-VL, PaliGemma). {err}"
        ) from err
    return model, processor
