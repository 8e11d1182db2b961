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


def _saved_before_the_copy_head(tmp_path: Path) -> Path:
    """A nested config.json as saved before ``tiny.copy_head`` existed."""
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    folder = tmp_path / "ckpt"
    SCVLAConfig(device="cpu").save_pretrained(folder)
    raw = json.loads((folder / "config.json").read_text())
    del raw["tiny"]["copy_head"]
    (folder / "config.json").write_text(json.dumps(raw))
    return folder


def test_a_config_saved_before_the_copy_head_loads_with_it_off(tmp_path):
    from lerobot_scvla.policy.config_migration import migrate_config, needs_migration
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

    assert SCVLAConfig(device="cpu").tiny.copy_head  # on for new policies
    folder = _saved_before_the_copy_head(tmp_path)
    assert SCVLAConfig.from_pretrained(folder).tiny.copy_head is False
    flat = _folder_with(tmp_path / "flat", json.loads(LEGACY.read_text()))
    assert SCVLAConfig.from_pretrained(flat).tiny.copy_head is False
    saved_on = tmp_path / "on"
    SCVLAConfig(device="cpu").save_pretrained(saved_on)
    assert not needs_migration(json.loads((saved_on / "config.json").read_text()))
    assert SCVLAConfig.from_pretrained(saved_on).tiny.copy_head is True
    hf = {"backbone": "some/model", "tiny": {"lm_layers": 2}}
    assert not needs_migration(hf) and migrate_config(hf) == hf  # the field is the tiny backbone's


def test_migrate_checkpoint_turns_the_copy_head_off_for_lerobot_clis(tmp_path):
    from lerobot.configs import PreTrainedConfig

    from lerobot_scvla.policy.config_migration import migrate_checkpoint

    folder = _saved_before_the_copy_head(tmp_path)
    assert PreTrainedConfig.from_pretrained(folder).tiny.copy_head is True  # draccus: the new default
    assert migrate_checkpoint(folder) is True
    assert "copy_head" not in json.loads((folder / "config.orig.json").read_text())["tiny"]
    assert PreTrainedConfig.from_pretrained(folder).tiny.copy_head is False
    assert migrate_checkpoint(folder) is False


def test_weights_without_the_copy_head_name_the_fix(tmp_path, dataset):
    import copy

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
    from tests.policy.conftest import make_small_policy

    policy, _, _ = make_small_policy(dataset, tiny={"copy_head": False})
    policy.save_pretrained(tmp_path)
    on = copy.deepcopy(policy.config)
    on.tiny.copy_head = True
    with pytest.raises(RuntimeError, match="scvla-migrate-config"):
        SCVLAPolicy.from_pretrained(tmp_path, config=on)
    off = SCVLAPolicy.from_pretrained(tmp_path)  # its own config.json says copy_head=false
    assert off.backbone.copy_head is None
