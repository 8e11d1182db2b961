"""CPL's checkpoints: the round-0 checkpoint made from the base, the base's statistics, atomic installs.

* :func:`prepare_base_checkpoint` turns the base checkpoint into the one every fine-tune continues from:
  the weights the base runs inference with (its EMA's, when it has one) become the live weights; only the
  LoRA adapters train (``--policy.adapters.finetune_mode=adapters``); with ``method=ema`` a fresh EMA over
  the adapters is initialized *from those weights* (so the shadow starts at the base, not at the weights
  after the first optimizer step), and it lives on in every later checkpoint's ``model.safetensors``.
* :func:`normalizer_stats` reads the statistics the base's normalizer holds; :func:`write_dataset_stats`
  writes them into a dataset's ``meta/stats.json``, because ``lerobot-train --policy.path`` replaces the
  checkpoint's statistics with the dataset's (``lerobot_train.py``: ``preprocessor_overrides
  ["normalizer_processor"]["stats"] = dataset.meta.stats`` unless ``--resume``): a buffer's own min / max
  would change what every pose bin means.
* :func:`install_checkpoint` copies a finished checkpoint to its final place through a temporary folder and
  a rename: a checkpoint folder that exists is complete.
* :func:`blend_checkpoint` is the per-update EMA (``--ema_granularity=update``): a fine-tune's weights become
  ``α · before + (1 − α) · after``.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_scvla.dataset_io import replace_dir, write_json_atomic

NORMALIZER_STEP = "normalizer_processor"
PREPROCESSOR_FILE = "policy_preprocessor.json"
_MODEL_FILES = ("config.json", "model.safetensors")


def normalizer_stats(checkpoint: str | Path) -> dict[str, dict[str, list[Any]]]:
    """The statistics of a checkpoint's ``normalizer_processor`` step, as ``{feature: {stat: values}}``.

    Raises:
        FileNotFoundError: the checkpoint has no pre-processor with a normalizer state.
    """
    from safetensors.torch import load_file

    checkpoint = Path(checkpoint)
    config = json.loads((checkpoint / PREPROCESSOR_FILE).read_text())
    for step in config.get("steps", []):
        if step.get("registry_name") == NORMALIZER_STEP and step.get("state_file"):
            flat = load_file(str(checkpoint / step["state_file"]))
            break
    else:
        raise FileNotFoundError(f"{checkpoint / PREPROCESSOR_FILE} has no {NORMALIZER_STEP} state file.")
    out: dict[str, dict[str, list[Any]]] = {}
    for key, tensor in flat.items():
        feature, stat = key.rsplit(".", 1)
        out.setdefault(feature, {})[stat] = tensor.cpu().numpy().tolist()
    return out


def write_dataset_stats(dataset_root: str | Path, stats: dict[str, dict[str, list[Any]]]) -> list[str]:
    """Overwrites the entries of ``stats`` in ``<dataset_root>/meta/stats.json`` (for the dataset's features).

    Returns:
        The features written.
    """
    path = Path(dataset_root) / "meta" / "stats.json"
    info = json.loads((Path(dataset_root) / "meta" / "info.json").read_text())
    current = json.loads(path.read_text()) if path.is_file() else {}
    written = []
    for feature, values in stats.items():
        if feature in info["features"]:
            current[feature] = values
            written.append(feature)
    write_json_atomic(path, current)
    return sorted(written)


def same_stats(a: dict[str, dict[str, list[Any]]], b: dict[str, dict[str, list[Any]]], key: str) -> bool:
    """Whether feature ``key``'s ``min`` and ``max`` agree in two statistics (what MIN_MAX bins use)."""
    return all(np.allclose(np.asarray(a[key][s]), np.asarray(b[key][s]), atol=1e-6) for s in ("min", "max"))


def install_checkpoint(source: str | Path, final: str | Path) -> Path:
    """Copies the checkpoint folder ``source`` to ``final`` through a temporary folder and a rename."""
    source, final = Path(source).resolve(), Path(final)
    if not (source / "model.safetensors").is_file():
        raise FileNotFoundError(f"{source} is not a checkpoint (no model.safetensors).")
    tmp = final.with_name(f".{final.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(source, tmp)
    replace_dir(tmp, final)
    return final


def blend_checkpoint(before: str | Path, after: str | Path, alpha: float) -> int:
    """Rewrites ``after``'s ``model.safetensors`` as ``alpha · before + (1 − alpha) · after`` (float tensors).

    Tensors a fine-tune did not change (frozen weights) stay as they are; integer tensors are kept. The file
    is replaced atomically.

    Returns:
        How many tensors changed.

    Raises:
        ValueError: if the two checkpoints' tensors differ in names or shapes.
    """
    import os

    import torch
    from safetensors.torch import load_file, save_file

    before_t = load_file(str(Path(before) / "model.safetensors"))
    path = Path(after) / "model.safetensors"
    after_t = load_file(str(path))
    if set(before_t) != set(after_t) or any(before_t[k].shape != after_t[k].shape for k in after_t):
        raise ValueError(f"{before} and {after} are not the same model: a per-update EMA cannot blend them.")
    changed = 0
    for name, tensor in after_t.items():
        old = before_t[name]
        if tensor.is_floating_point() and not torch.equal(old, tensor):
            after_t[name] = torch.lerp(tensor.float(), old.float(), alpha).to(tensor.dtype).contiguous()
            changed += 1
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    save_file(after_t, str(tmp), metadata={"format": "pt"})
    os.replace(tmp, path)
    return changed


def prepare_base_checkpoint(base: str | Path, final: str | Path, use_ema: bool, ema_decay: float) -> Path:
    """Writes the checkpoint CPL's first fine-tune continues from (see the module's docstring).

    Args:
        base: the base checkpoint.
        final: where the round-0 checkpoint goes (written through a temporary folder and a rename).
        use_ema: keep an EMA of the adapters from here on.
        ema_decay: its α per optimizer step.

    Raises:
        ValueError: the base has no LoRA adapters (``--policy.adapters.rank=0``).
    """
    from lerobot_scvla.policy.ema import ParameterEMA
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    base, final = Path(base), Path(final)
    policy = SCVLAPolicy.from_pretrained(base)
    policy.config.pretrained_path = None
    if policy.config.adapters.rank <= 0:
        raise ValueError(
            f"{base} has no LoRA adapters (adapters.rank=0): CPL fine-tunes the adapters only. Train the "
            "base with --policy.adapters.rank > 0."
        )
    if policy.ema is not None and bool(policy.ema.initialized):
        policy.ema.copy_to_model()  # the weights the base ran inference with become the live ones
    policy.config.adapters.finetune_mode = "adapters"
    policy.config.adapters.ema_decay = ema_decay if use_ema else 0.0
    policy._apply_finetune_mode()
    if use_ema:
        trainable = [(n, p) for n, p in policy.named_parameters() if p.requires_grad]
        policy.ema = ParameterEMA(trainable, ema_decay)
        policy.ema.update()  # the first update copies: the shadow starts at the base's weights
        policy.ema.num_updates.zero_()
    else:
        policy.ema = None
    tmp = final.with_name(f".{final.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    policy.save_pretrained(tmp)
    for item in base.iterdir():  # the processors' files (the normalizer's statistics among them)
        if item.is_file() and item.name not in _MODEL_FILES and not (tmp / item.name).exists():
            shutil.copy2(item, tmp / item.name)
    replace_dir(tmp, final)
    return final


def checkpoint_ema(checkpoint: str | Path) -> dict[str, Any]:
    """The EMA state a checkpoint holds: ``{"decay", "initialized", "num_updates"}`` (decay 0 = none)."""
    from safetensors import safe_open

    checkpoint = Path(checkpoint)
    config = json.loads((checkpoint / "config.json").read_text())
    decay = float(config.get("adapters", {}).get("ema_decay", 0.0))
    out: dict[str, Any] = {"decay": decay, "initialized": False, "num_updates": 0}
    with safe_open(str(checkpoint / "model.safetensors"), framework="pt") as f:
        names = set(f.keys())
        if "ema.initialized" in names:
            out["initialized"] = bool(f.get_tensor("ema.initialized").item())
            out["num_updates"] = int(f.get_tensor("ema.num_updates").item())
    return out
