"""Checkpoints saved with the flat config of lerobot_scvla 0.1 still load (their config.json is migrated)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

LEGACY = Path(__file__).parent / "legacy" / "config_flat_0_1.json"
"""The config.json of a checkpoint that `make demo` trained with lerobot_scvla 0.1 (flat fields)."""


def _folder_with(tmp_path: Path, config: dict) -> Path:
    folder = tmp_path / "ckpt"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "config.json").write_text(json.dumps(config))
    return folder


def test_flat_config_json_loads_into_the_blocks(tmp_path):
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    raw = json.loads(LEGACY.read_text())
    raw.update(max_corrections=2, lm_layers=3, lora_rank=4, expert="repeat", correct_with="candidate")
    raw.update(hf_revision="abc", detect_weight=0.5, lora_targets=["q_proj"], hf_lora_targets=["x"])
    cfg = SCVLAConfig.from_pretrained(_folder_with(tmp_path, raw))
    assert isinstance(cfg, SCVLAConfig)
    assert cfg.slow.max_corrections == 2 and cfg.tiny.lm_layers == 3 and cfg.adapters.rank == 4
    assert cfg.experts.name == "repeat" and cfg.ablations.correct_with == "candidate"
    assert cfg.hf.revision == "abc" and cfg.cofinetune.detect_weight == 0.5
    assert cfg.adapters.targets == ["q_proj"]  # the tiny backbone's list, not the HF one
    assert cfg.image_size == 96 and cfg.backbone == "tiny"


def test_hf_backbone_keeps_its_own_adapter_targets():
    from lerobot_scvla.policy.config_migration import migrate_flat_config

    raw = {"backbone": "some/model", "lora_targets": ["q_proj"], "hf_lora_targets": ["all-linear"]}
    assert migrate_flat_config(raw)["adapters"]["targets"] == ["all-linear"]


def test_every_flat_field_has_a_block_and_nested_files_are_untouched():
    from dataclasses import fields

    from lerobot_scvla.policy.config_migration import FLAT_TO_NESTED, LORA_TARGET_KEYS, migrate_flat_config
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    raw = json.loads(LEGACY.read_text())
    top = {f.name for f in fields(SCVLAConfig)}
    for key in raw:
        assert key in top or key in FLAT_TO_NESTED or key in LORA_TARGET_KEYS or key == "type", key
    for block, name in FLAT_TO_NESTED.values():
        assert name in {f.name for f in fields(getattr(SCVLAConfig(device="cpu"), block))}, (block, name)
    nested = {"slow": {"max_corrections": 1}, "image_size": 64}
    assert migrate_flat_config(nested) is nested


def test_cli_overrides_apply_on_top_of_a_migrated_file(tmp_path):
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    folder = _folder_with(tmp_path, json.loads(LEGACY.read_text()))
    cfg = SCVLAConfig.from_pretrained(folder, cli_overrides=["--slow.max_corrections=1"])
    assert cfg.slow.max_corrections == 1 and cfg.tiny.lm_hidden_size == 192


def test_migrate_checkpoint_rewrites_the_files_lerobot_clis_read(tmp_path):
    """After ``scvla-migrate-config`` LeRobot's own loader (what lerobot-eval runs) reads the checkpoint."""
    import draccus
    from lerobot.configs import PreTrainedConfig

    from lerobot_scvla.policy.config_migration import main

    legacy = json.loads(LEGACY.read_text())
    folder = _folder_with(tmp_path, legacy)
    (folder / "train_config.json").write_text(json.dumps({"policy": legacy, "steps": 3}))
    with pytest.raises(draccus.utils.DecodingError, match="max_corrections"):
        PreTrainedConfig.from_pretrained(folder)
    assert main([str(folder)]) == 0
    assert json.loads((folder / "config.flat.json").read_text()) == legacy
    cfg = PreTrainedConfig.from_pretrained(folder)
    assert cfg.slow.max_corrections == 3 and cfg.adapters.targets == legacy["lora_targets"]
    train = json.loads((folder / "train_config.json").read_text())
    assert train["policy"]["slow"] == {"max_corrections": 3, "detect_threshold": 0.5} and train["steps"] == 3
    assert main([str(folder)]) == 0  # a second run finds it nested and changes nothing
    assert json.loads((folder / "config.flat.json").read_text()) == legacy


@pytest.mark.slow
def test_a_checkpoint_saved_with_the_flat_config_loads(tmp_path):
    """Weights saved beside a flat config.json load into the same architecture, tensor for tensor."""
    import torch

    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    legacy = json.loads(LEGACY.read_text())
    legacy.update(vision_pretrained=False, device="cpu")
    folder = _folder_with(tmp_path / "src", legacy)
    torch.manual_seed(0)
    policy = SCVLAPolicy(SCVLAConfig.from_pretrained(folder))
    saved = tmp_path / "saved"
    policy.save_pretrained(saved)
    shutil.copy(folder / "config.json", saved / "config.json")  # as a 0.1 checkpoint has it
    loaded = SCVLAPolicy.from_pretrained(saved)
    assert loaded.config.tiny.lm_layers == 4 and loaded.config.slow.max_corrections == 3
    want, got = policy.state_dict(), loaded.state_dict()
    assert want.keys() == got.keys()
    assert all(torch.equal(want[k], got[k]) for k in want)
