"""Processors of the keyframe demonstrator: LeRobot's default pipeline (all identity normalization)."""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import PolicyAction, PolicyProcessorPipeline, make_default_pre_post_processors

from lerobot_scvla.baselines.configuration_demonstrator import KeyframeDemonstratorConfig


def make_scvla_demonstrator_pre_post_processors(
    config: KeyframeDemonstratorConfig, dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Rename -> batch -> device; -> cpu (no statistics needed)."""
    return make_default_pre_post_processors(config, dataset_stats, normalizer_device=config.device)
