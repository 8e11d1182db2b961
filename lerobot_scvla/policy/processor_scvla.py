"""``make_scvla_pre_post_processors``: SC-VLA's pre- and post-processors (LeRobot's factory finds it).

Pre-processing::

    rename_observations_processor -> to_batch_processor -> scvla_view_augment (training frames only)
    -> scvla_resize_images -> device_processor
    -> scvla_pack_poses -> normalizer_processor -> scvla_unpack_poses -> scvla_prompt_processor
    -> scvla_tokenize_prompts

Post-processing::

    unnormalizer_processor -> scvla_stop_pose -> device_processor (cpu)

The registry steps keep LeRobot's names (``--policy.path`` fine-tuning and lerobot-eval override them by
name).
The normalizer maps the ``action`` to [-1, 1] with MIN_MAX statistics and leaves
:data:`lerobot_scvla.schema.EXCLUDED_FROM_NORMALIZATION` (geometry, labels) alone; the attempt pose and the
expert candidates ride through it beside the action (see :mod:`lerobot_scvla.policy.processor_steps`), so
they are binned with the action statistics.
"""

from __future__ import annotations

from typing import Any

import torch
from lerobot.processor import (
    PolicyAction,
    PolicyProcessorPipeline,
    make_default_policy_processor_steps,
    make_policy_processor_pipelines,
)

from lerobot_scvla import schema
from lerobot_scvla.policy.configuration_scvla import SCVLAConfig
from lerobot_scvla.policy.processor_augment import ViewAugmentStep
from lerobot_scvla.policy.processor_steps import (
    PackPosesStep,
    PromptStep,
    ResizeImagesStep,
    StopPoseStep,
    UnpackPosesStep,
)
from lerobot_scvla.policy.processor_tokenizer import TokenizePromptsStep


def normalized_observation_keys(config: SCVLAConfig) -> set[str]:
    """Input features the normalizer may touch: all but geometry and labels."""
    return {k for k in config.input_features if k not in schema.EXCLUDED_FROM_NORMALIZATION}


def make_scvla_pre_post_processors(
    config: SCVLAConfig,
    dataset_stats: dict[str, dict[str, torch.Tensor]] | None = None,
    dataset_meta: Any | None = None,
    tokenizer: Any | None = None,
) -> tuple[
    PolicyProcessorPipeline[dict[str, Any], dict[str, Any]],
    PolicyProcessorPipeline[PolicyAction, PolicyAction],
]:
    """Builds SC-VLA's pre-processor and post-processor.

    Args:
        config: the policy config (its ``input_features`` / ``output_features`` are set by ``make_policy``).
        dataset_stats: the dataset's statistics (``action`` min / max are required for training).
        dataset_meta: the dataset's metadata (unused; accepted for LeRobot's factory).
        tokenizer: the tokenizer of ``scvla_tokenize_prompts`` (e.g. a policy's own); ``None`` loads the
            tokenizer a fresh ``config.backbone`` has.

    Returns:
        ``(preprocessor, postprocessor)``.
    """
    del dataset_meta
    steps = make_default_policy_processor_steps(config, dataset_stats)
    steps.normalize.normalize_observation_keys = normalized_observation_keys(config)
    rgb_keys = [k for k in (config.front_key, config.end_state_key) if k]
    input_steps = [
        steps.rename_observations,
        steps.add_batch_dim,
        ViewAugmentStep(
            max_deg=config.augment.view_rotation_deg,
            rgb_keys=rgb_keys,
            depth_key=config.experts.depth_key,
            intrinsics_key=config.experts.intrinsics_key,
        ),
        ResizeImagesStep(keys=rgb_keys, size=config.image_size),
        steps.to_device,
        PackPosesStep(action_dim=config.action_dim),
        steps.normalize,
        UnpackPosesStep(),
        PromptStep(
            end_state_key=config.end_state_key,
            keyframes=config.with_gripper,
            step_prompts=config.ablations.keyframe_step,
            cause_surface=config.ablations.cause_surface,
            depth_key=config.experts.depth_key,
            depth_unit=config.experts.depth_unit,
            intrinsics_key=config.experts.intrinsics_key,
        ),
        TokenizePromptsStep(
            backbone=config.backbone,
            chat_template=config.hf.chat_template,
            trust_remote_code=config.hf.trust_remote_code,
            revision=config.hf.revision,
            tokenizer=tokenizer,
        ),
    ]
    output_steps = [
        steps.unnormalize,
        StopPoseStep(),
        steps.to_cpu,
    ]
    return make_policy_processor_pipelines(input_steps=input_steps, output_steps=output_steps)
