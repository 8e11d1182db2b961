"""Reads and rewrites ``config.json`` files of SC-VLA checkpoints saved before the config was nested.

In lerobot_scvla 0.1, :class:`~lerobot_scvla.policy.configuration_scvla.SCVLAConfig` had 62 flat fields
(``lora_rank``, ``max_corrections``, ``hf_revision``, ...); they now live in blocks (``adapters.rank``,
``slow.max_corrections``, ``hf.revision``, ...). :func:`migrate_flat_config` moves every flat key of an old
file to its block.

* ``SCVLAPolicy.from_pretrained`` / ``SCVLAConfig.from_pretrained`` migrate an old file in memory on load.
* LeRobot's CLIs (``lerobot-eval --policy.path=...``, ``lerobot-train --policy.path=...``) parse
  ``config.json`` with draccus before any SC-VLA code runs, and draccus refuses a custom decoder on a policy
  type, so for them the checkpoint is migrated once on disk: ``scvla-migrate-config <checkpoint folder>``
  (:func:`migrate_checkpoint`; the old file is kept as ``config.flat.json``).

Fields added later whose default changes the weights (:data:`ADDED_FIELDS`, e.g. ``tiny.copy_head``) get, in a
file saved before them, the value that matches its weights; the same two paths apply
(:func:`migrate_config`).
"""

from __future__ import annotations

import argparse
import json
import logging
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from lerobot_scvla.dataset_io import write_json_atomic

TINY = "tiny"

FLAT_TO_NESTED: dict[str, tuple[str, str]] = {
    **{
        name: ("tiny", name)
        for name in (
            "vision_pretrained",
            "vision_trainable_stages",
            "image_grid",
            "vision_fine_features",
            "vision_change_features",
            "lm_hidden_size",
            "lm_layers",
            "lm_heads",
            "lm_kv_heads",
            "lm_intermediate_size",
            "lm_dropout",
            "max_seq_len",
        )
    },
    "lora_rank": ("adapters", "rank"),
    "lora_alpha": ("adapters", "alpha"),
    "lora_dropout": ("adapters", "dropout"),
    "finetune_mode": ("adapters", "finetune_mode"),
    "ema_decay": ("adapters", "ema_decay"),
    **{
        name: ("cofinetune", name)
        for name in (
            "fast_weight",
            "detect_weight",
            "cause_weight",
            "correct_weight",
            "detect_balance",
            "literal_loss_weight",
            "prompt_seed",
        )
    },
    "max_corrections": ("slow", "max_corrections"),
    "detect_threshold": ("slow", "detect_threshold"),
    "expert": ("experts", "name"),
    "expert_radius": ("experts", "radius"),
    "expert_path": ("experts", "path"),
    "depth_key": ("experts", "depth_key"),
    "depth_unit": ("experts", "depth_unit"),
    "intrinsics_key": ("experts", "intrinsics_key"),
    **{
        name: ("ablations", name)
        for name in (
            "slow_system",
            "resample_temperature",
            "expert_selection",
            "correct_with",
            "constrained_decoding",
            "max_new_tokens",
            "bin_label_sigma",
        )
    },
    "hf_trainable_modules": ("hf", "trainable_modules"),
    "torch_dtype": ("hf", "torch_dtype"),
    "trust_remote_code": ("hf", "trust_remote_code"),
    "hf_revision": ("hf", "revision"),
    "hf_chat_template": ("hf", "chat_template"),
    "hf_gradient_checkpointing": ("hf", "gradient_checkpointing"),
}
"""Flat field of the old config -> (block, field) of the nested one."""

ADDED_FIELDS: dict[tuple[str, str], Any] = {("tiny", "copy_head"): False}
"""(block, field) -> the value a config saved before the field existed had in effect. Each of these fields
adds weights when on, so an older checkpoint only loads with it off."""

LORA_TARGET_KEYS = ("lora_targets", "hf_lora_targets")
"""The old config's two adapter target lists; the nested one keeps the list of the backbone it used."""


def migrate_flat_config(raw: dict[str, Any]) -> dict[str, Any]:
    """Moves the flat keys of an old SC-VLA config dict into their blocks (a new dict; nested keys win).

    Args:
        raw: the decoded ``config.json`` (without or with its ``type``), possibly already nested.

    Returns:
        The dict in the nested layout; a dict without flat keys comes back unchanged.
    """
    if not is_flat_config(raw):
        return raw
    flat = [k for k in raw if k in FLAT_TO_NESTED or k in LORA_TARGET_KEYS]
    out = {k: v for k, v in raw.items() if k not in flat}
    for key in flat:
        if key in LORA_TARGET_KEYS:
            continue
        block, name = FLAT_TO_NESTED[key]
        out.setdefault(block, {})
        out[block] = dict(out[block])
        out[block].setdefault(name, raw[key])
    used = "lora_targets" if raw.get("backbone", TINY) == TINY else "hf_lora_targets"
    if used in raw:
        out["adapters"] = dict(out.get("adapters", {}))
        out["adapters"].setdefault("targets", raw[used])
    logging.getLogger(__name__).info(
        "SC-VLA config in the flat layout of lerobot_scvla 0.1: moved %d keys into their blocks.", len(flat)
    )
    return out


def _missing_added_fields(nested: dict[str, Any]) -> list[tuple[str, str]]:
    """The :data:`ADDED_FIELDS` a nested tiny-backbone config lacks (``[]`` for other backbones)."""
    if nested.get("backbone", TINY) != TINY:
        return []
    return [(b, f) for b, f in ADDED_FIELDS if f not in (nested.get(b) or {})]


def needs_migration(raw: dict[str, Any]) -> bool:
    """Whether a saved config dict is flat or lacks a field of :data:`ADDED_FIELDS`."""
    return is_flat_config(raw) or bool(_missing_added_fields(raw))


def migrate_config(raw: dict[str, Any]) -> dict[str, Any]:
    """:func:`migrate_flat_config`, then each missing :data:`ADDED_FIELDS` entry at its old value."""
    out = migrate_flat_config(raw)
    for block, name in _missing_added_fields(out):
        out = {**out, block: {**(out.get(block) or {}), name: ADDED_FIELDS[(block, name)]}}
    return out


def is_flat_config(raw: dict[str, Any]) -> bool:
    """Whether a config dict has any field of the flat 0.1 layout."""
    return any(k in FLAT_TO_NESTED or k in LORA_TARGET_KEYS for k in raw)


def migrate_checkpoint(folder: str | Path) -> bool:
    """Rewrites a checkpoint's ``config.json`` (and ``train_config.json``'s policy) in the current layout.

    Args:
        folder: a ``pretrained_model`` folder (or one holding ``config.json``).

    Returns:
        Whether anything was rewritten (``False`` for a file already nested).

    Raises:
        FileNotFoundError: when the folder has no ``config.json``.
    """
    folder = Path(folder)
    config_file = folder / "config.json"
    if not config_file.is_file():
        raise FileNotFoundError(f"{config_file} does not exist: pass a checkpoint's pretrained_model folder.")
    raw = json.loads(config_file.read_text())
    changed = False
    if needs_migration(raw):
        backup = folder / ("config.flat.json" if is_flat_config(raw) else "config.orig.json")
        if not backup.exists():
            shutil.copy2(config_file, backup)
        write_json_atomic(config_file, migrate_config(raw))
        changed = True
    train_file = folder / "train_config.json"
    if train_file.is_file():
        train = json.loads(train_file.read_text())
        policy = train.get("policy")
        if isinstance(policy, dict) and needs_migration(policy):
            train["policy"] = migrate_config(policy)
            write_json_atomic(train_file, train)
            changed = True
    return changed


def main(argv: Sequence[str] | None = None) -> int:
    """``scvla-migrate-config FOLDER...``: migrates checkpoints of lerobot_scvla 0.1 in place."""
    parser = argparse.ArgumentParser(
        prog="scvla-migrate-config",
        description="Rewrite the config.json of older SC-VLA checkpoints (the flat fields of lerobot_scvla "
        "0.1, or fields added since) in the current layout, so that lerobot-eval / lerobot-train "
        "--policy.path load them. The old file is kept as config.flat.json (or config.orig.json).",
    )
    parser.add_argument("folders", nargs="+", help="checkpoint pretrained_model folders")
    args = parser.parse_args(argv)
    for folder in args.folders:
        done = migrate_checkpoint(folder)
        print(f"{folder}: {'migrated' if done else 'already nested'}")
    return 0


__all__ = [
    "ADDED_FIELDS",
    "FLAT_TO_NESTED",
    "LORA_TARGET_KEYS",
    "is_flat_config",
    "main",
    "migrate_checkpoint",
    "migrate_config",
    "migrate_flat_config",
    "needs_migration",
]
