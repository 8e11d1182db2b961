"""A trained LeRobot policy with its own saved processors, loaded by LeRobot's factory (one home)."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def load_policy(policy_path: str | Path, device: str = "cpu") -> tuple[Any, Any, Any]:
    """``(policy, preprocessor, postprocessor)`` of a ``pretrained_model`` folder.

    The checkpoint's own statistics and layout are used (a 9-float or a 10-float action alike); SC-VLA's
    policies and any installed policy plugin are registered first.

    Raises:
        FileNotFoundError: when ``policy_path`` is not a checkpoint folder (no ``config.json``).
    """
    from lerobot.configs.policies import PreTrainedConfig
    from lerobot.policies.factory import get_policy_class, make_pre_post_processors
    from lerobot.utils.import_utils import register_third_party_plugins

    from lerobot_scvla.registry import register_all

    if not (Path(policy_path) / "config.json").is_file():
        raise FileNotFoundError(f"No policy checkpoint (config.json) at {policy_path} (--policy.path).")
    register_all()
    register_third_party_plugins()  # other installed policy plugins
    cfg = PreTrainedConfig.from_pretrained(str(policy_path))
    cfg.pretrained_path = Path(policy_path)
    cfg.device = device
    policy = get_policy_class(cfg.type).from_pretrained(str(policy_path), config=cfg)
    policy.eval()
    overrides = {"device_processor": {"device": device}}
    pre, post = make_pre_post_processors(
        cfg, pretrained_path=str(policy_path), preprocessor_overrides=overrides
    )
    return policy, pre, post
