"""Registers SC-VLA's configs with LeRobot's draccus choice registries (idempotent)."""

from __future__ import annotations


def register_all() -> None:
    """Imports the config modules, whose decorators register SC-VLA's policy, baselines and env."""
    from lerobot_scvla.baselines import (  # noqa: F401
        configuration_constant_pose,
        configuration_demonstrator,
        configuration_experts_pose,
        configuration_replay_pose,
    )
    from lerobot_scvla.envs import configuration_keyframes, configuration_sapien  # noqa: F401
    from lerobot_scvla.policy import configuration_scvla  # noqa: F401
