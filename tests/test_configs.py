import pytest
from lerobot.configs import FeatureType, NormalizationMode, PolicyFeature

from lerobot_scvla import keys
from lerobot_scvla.envs.configuration_sapien import SapienArticulatedEnvConfig
from lerobot_scvla.policy.configuration_scvla import SCVLAConfig


def test_scvla_config_registered_and_defaults():
    from lerobot.configs import PreTrainedConfig

    assert PreTrainedConfig.get_choice_class("scvla") is SCVLAConfig
    cfg = SCVLAConfig(device="cpu")
    assert cfg.type == "scvla"
    assert cfg.normalization_mapping["ACTION"] is NormalizationMode.MIN_MAX
    assert cfg.observation_delta_indices is None and cfg.action_delta_indices is None
    assert cfg.get_optimizer_preset().lr == cfg.optimizer_lr


@pytest.mark.parametrize(
    ("flags", "message"),
    [
        (("slow", {"detect_threshold": 1.0}), r"--policy\.slow\.detect_threshold"),
        (("slow", {"detect_threshold": 0.0}), r"--policy\.slow\.detect_threshold"),
        (("slow", {"max_corrections": -1}), r"--policy\.slow\.max_corrections"),
        (("ablations", {"expert_selection": "always"}), "adaptive, both"),
        (("ablations", {"slow_system": "nope"}), "model, oracle_gated, fast_resample"),
        (("adapters", {"finetune_mode": "adapters", "rank": 0}), r"--policy\.adapters\.rank > 0"),
        (("tiny", {"lm_hidden_size": 65}), "multiple of lm_heads"),
        (("hf", {"torch_dtype": "float8"}), r"--policy\.hf\.torch_dtype"),
        (("experts", {"name": "oracle"}), "depth, repeat, learned"),
        (
            ("cofinetune", {"fast_weight": 0, "detect_weight": 0, "cause_weight": 0, "correct_weight": 0}),
            "not all",
        ),
    ],
)
def test_scvla_block_flags_are_checked(flags, message):
    from lerobot_scvla.policy.configuration_scvla import config_blocks

    types = config_blocks()
    block, values = flags
    with pytest.raises(ValueError, match=message):
        SCVLAConfig(device="cpu", **{block: types[block](**values)})


def test_scvla_validate_features_names_the_problem():
    cfg = SCVLAConfig(device="cpu")
    cfg.input_features = {"observation.images.top": PolicyFeature(FeatureType.VISUAL, (3, 64, 64))}
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (9,))}
    with pytest.raises(ValueError, match="--policy.front_key"):
        cfg.validate_features()
    cfg.input_features = {keys.FRONT: PolicyFeature(FeatureType.VISUAL, (3, 64, 64))}
    cfg.validate_features()
    cfg.output_features = {"action": PolicyFeature(FeatureType.ACTION, (7,))}
    with pytest.raises(ValueError, match="9-float"):
        cfg.validate_features()


def test_env_config_shares_the_scene_flags():
    from lerobot.envs.configs import EnvConfig

    assert EnvConfig.get_choice_class("sapien_articulated") is SapienArticulatedEnvConfig
    cfg = SapienArticulatedEnvConfig(task="Box", split="test_b", max_attempts=3)
    assert cfg.categories == ["Box"]
    assert cfg.gym_kwargs["max_attempts"] == 3
    assert cfg.features_map[keys.PIXELS_FRONT] == keys.FRONT
    assert cfg.features_map[keys.RAW_DEPTH] == keys.DEPTH
    with pytest.raises(ValueError, match="split"):
        SapienArticulatedEnvConfig(split="validation")
    with pytest.raises(ValueError, match="max_attempts"):
        SapienArticulatedEnvConfig(max_attempts=0)


def test_env_config_parses_flags_like_the_cli():
    import draccus

    cfg = draccus.parse(
        SapienArticulatedEnvConfig,
        args=["--task=unseen", "--split=train", "--seed=3", "--oracle_labels=true"],
    )
    assert cfg.task == "unseen" and cfg.split == "train" and cfg.seed == 3 and cfg.oracle_labels
