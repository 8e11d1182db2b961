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
        ({"detect_threshold": 1.0}, "detect_threshold"),
        ({"detect_threshold": 0.0}, "detect_threshold"),
        ({"expert_selection": "always"}, "adaptive, both"),
    ],
)
def test_scvla_slow_system_flags_are_checked(flags, message):
    with pytest.raises(ValueError, match=message):
        SCVLAConfig(device="cpu", **flags)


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
