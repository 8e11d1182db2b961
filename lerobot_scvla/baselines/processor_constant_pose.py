"""Processors of the constant-pose baseline: LeRobot's default pipeline (MIN_MAX on the action)."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from lerobot_scvla.baselines.configuration_constant_pose import ConstantPoseConfig


def make_scvla_constant_pre_post_processors(
    config: ConstantPoseConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Rename -> batch -> device -> normalize; unnormalize -> cpu."""
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
