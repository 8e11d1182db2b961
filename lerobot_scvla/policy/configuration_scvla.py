"""Configuration of the SC-VLA policy (``--policy.type=scvla``)."""

from __future__ import annotations

import json
import tempfile
from dataclasses import dataclass, field, fields, is_dataclass
from pathlib import Path
from typing import Any, get_type_hints

from huggingface_hub.constants import CONFIG_NAME
from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig, CosineDecayWithWarmupSchedulerConfig

from lerobot_scvla import keys
from lerobot_scvla.camera import DEFAULT_IMAGE_SIZE
from lerobot_scvla.config_mixins import OneFrameOnePose
from lerobot_scvla.experts.configuration_experts import ExpertsConfig
from lerobot_scvla.policy import (
    processor_augment,  # noqa: F401  (registers scvla_view_augment)
    processor_steps,  # noqa: F401  (registers the processor steps by name)
)
from lerobot_scvla.policy.config_migration import migrate_config, needs_migration
from lerobot_scvla.policy.configuration_blocks import (
    AblationsConfig,
    AdaptersConfig,
    AugmentConfig,
    CoFinetuneConfig,
    HFBackboneConfig,
    SlowSystemConfig,
    TinyBackboneConfig,
)
from lerobot_scvla.pose import POSE_DIM


@PreTrainedConfig.register_subclass("scvla")
@dataclass
class SCVLAConfig(OneFrameOnePose, PreTrainedConfig):
    """SC-VLA: one vision-language model whose prompt selects the fast system (pose) or the slow system.

    The action is the 9-float contact pose of :mod:`lerobot_scvla.pose`, normalized with MIN_MAX dataset
    statistics and written as text in 100 bins (:mod:`lerobot_scvla.policy.text.pose_text`); or the 7-DoF
    action of real robots and keyframe tasks, the pose and ``gripper_open`` (10 floats; docs/contracts.md).
    Geometry and labels (:data:`lerobot_scvla.schema.EXCLUDED_FROM_NORMALIZATION`) are never normalized.

    Settings of one part live in one block (:mod:`lerobot_scvla.policy.configuration_blocks`), and flags
    name them so: ``--policy.slow.max_corrections=3``, ``--policy.adapters.rank=16``,
    ``--policy.tiny.lm_layers=6``, ``--policy.hf.torch_dtype=bfloat16``, ``--policy.experts.name=learned``,
    ``--policy.ablations.correct_with=candidate``. A ``config.json`` in the flat layout of 0.1 is migrated by
    :meth:`from_pretrained` (and on disk by ``scvla-migrate-config``; :mod:`.config_migration`).

    Attributes:
        image_size: square size the processor resizes camera images to (the library-wide default,
            :data:`lerobot_scvla.camera.DEFAULT_IMAGE_SIZE`, is also the env's and the builders').
        front_key: the RGB image before the attempt (the fast and correction prompts' image).
        end_state_key: the RGB image after the attempt (the detection prompt's image).
        rollout_log: a JSON-lines file the policy appends one record per attempt to (off if empty).
        gripper_action: whether the action ends with ``gripper_open`` (the 7-DoF answer: "..., and the
            gripper is open."). None (the default) reads it from the dataset's action: 10 floats mean yes.
            LeRobot takes the action's shape from the dataset, so a 9-float simulation checkpoint fine-tuned
            on a keyframe dataset learns the 7-DoF answer.
        optimizer_lr: learning rate of the trainable parameters.
        optimizer_weight_decay: AdamW weight decay.
        optimizer_grad_clip_norm: gradient clipping norm.
        scheduler_warmup_steps: cosine schedule warm-up.
        scheduler_decay_steps: cosine schedule length.
        backbone: the vision-language backbone, by name (:data:`lerobot_scvla.policy.backbones.BACKBONES`);
            ``tiny`` = EfficientNet-Lite0 (ImageNet weights from PyPI) + projector + a small Llama built
            from a config and trained fully (its block: ``tiny``). Any other value is a Hugging Face
            image-text-to-text model, a Hub id or a local folder (its block: ``hf``;
            :mod:`lerobot_scvla.policy.backbones.hf`, ``docs/backbones.md``).
        tiny: the tiny backbone's architecture.
        hf: the Hugging Face backbone's loading and training settings.
        adapters: LoRA adapters, what trains (``finetune_mode``) and the EMA.
        cofinetune: the prompt families' sampling weights and loss terms.
        slow: the slow system's budget and detection threshold.
        augment: training-time augmentation that moves the labels with the image (off by default).
        experts: the slow system's experts and the observation keys they read.
        ablations: experiment switches (every default is the paper's design).
    """

    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )
    image_size: int = DEFAULT_IMAGE_SIZE
    front_key: str = keys.FRONT
    end_state_key: str = keys.END_STATE
    rollout_log: str = ""
    gripper_action: bool | None = None

    optimizer_lr: float = 3e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 1e-4
    optimizer_grad_clip_norm: float = 1.0
    scheduler_warmup_steps: int = 100
    scheduler_decay_steps: int = 10_000
    scheduler_decay_lr: float = 1e-5

    backbone: str = "tiny"
    tiny: TinyBackboneConfig = field(default_factory=TinyBackboneConfig)
    hf: HFBackboneConfig = field(default_factory=HFBackboneConfig)
    adapters: AdaptersConfig = field(default_factory=AdaptersConfig)
    cofinetune: CoFinetuneConfig = field(default_factory=CoFinetuneConfig)
    slow: SlowSystemConfig = field(default_factory=SlowSystemConfig)
    augment: AugmentConfig = field(default_factory=AugmentConfig)
    experts: ExpertsConfig = field(default_factory=ExpertsConfig)
    ablations: AblationsConfig = field(default_factory=AblationsConfig)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.image_size < 32:
            raise ValueError(f"--policy.image_size must be at least 32, got {self.image_size}.")

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, **kwargs: Any) -> SCVLAConfig:  # type: ignore[override]
        """LeRobot's loading of ``config.json``; an older file is migrated first.

        Older means the flat 0.1 layout or a file saved before a field of ``ADDED_FIELDS``
        (:func:`~lerobot_scvla.policy.config_migration.migrate_config`).
        """
        source = _config_file(pretrained_name_or_path, kwargs)
        raw = json.loads(source.read_text()) if source is not None else {}
        if not needs_migration(raw):
            return PreTrainedConfig.from_pretrained(pretrained_name_or_path, **kwargs)  # type: ignore[return-value]
        with tempfile.TemporaryDirectory() as tmp:
            (Path(tmp) / CONFIG_NAME).write_text(json.dumps(migrate_config(raw)))
            hub = {k: v for k, v in kwargs.items() if k == "cli_overrides"}
            return PreTrainedConfig.from_pretrained(tmp, **hub)  # type: ignore[return-value]

    @property
    def family_weights(self) -> dict[str, float]:
        """Sampling weight of each prompt family (``fast``, ``detect``, ``cause``, ``correct``)."""
        return self.cofinetune.family_weights

    @property
    def with_gripper(self) -> bool:
        """Whether the action is the 7-DoF one (the pose, then ``gripper_open``)."""
        if self.gripper_action is not None:
            return self.gripper_action
        action = self.output_features.get("action") if self.output_features else None
        return action is not None and tuple(action.shape) == (POSE_DIM + 1,)

    @property
    def action_dim(self) -> int:
        """9 (the pose) or 10 (the pose and ``gripper_open``)."""
        return POSE_DIM + int(self.with_gripper)

    def validate_features(self) -> None:
        """Checks that the dataset provides the front image and a 9-float pose (or 10-float 7-DoF) action."""
        if self.front_key not in self.input_features:
            raise ValueError(
                f"SC-VLA needs the RGB image {self.front_key!r}; "
                f"the inputs are {sorted(self.input_features)}. "
                "Build data with scvla-build-dataset, or name your camera: --policy.front_key="
                "observation.images.<yours> (a fresh policy; LeRobot's --rename_map only applies when "
                "fine-tuning a checkpoint given with --policy.path)."
            )
        action = self.output_features.get("action")
        expected = (self.action_dim,)
        if action is None or action.type is not FeatureType.ACTION or tuple(action.shape) != expected:
            shape = None if action is None else tuple(action.shape)
            gripper = " with --policy.gripper_action=true" if self.with_gripper else ""
            raise ValueError(
                "SC-VLA's action is the 9-float contact pose [px, py, pz, ux, uy, uz, fx, fy, fz], or those "
                f"and gripper_open (10 floats, the 7-DoF answer); expected {self.action_dim}{gripper}, got "
                f"{shape}."
            )

    def get_optimizer_preset(self) -> AdamWConfig:
        """AdamW over the trainable parameters."""
        return AdamWConfig(
            lr=self.optimizer_lr,
            betas=self.optimizer_betas,
            eps=self.optimizer_eps,
            weight_decay=self.optimizer_weight_decay,
            grad_clip_norm=self.optimizer_grad_clip_norm,
        )

    def get_scheduler_preset(self) -> CosineDecayWithWarmupSchedulerConfig:
        """Cosine decay with linear warm-up."""
        return CosineDecayWithWarmupSchedulerConfig(
            peak_lr=self.optimizer_lr,
            decay_lr=self.scheduler_decay_lr,
            num_warmup_steps=self.scheduler_warmup_steps,
            num_decay_steps=self.scheduler_decay_steps,
        )


def _config_file(pretrained_name_or_path: str | Path, hub: dict[str, Any]) -> Path | None:
    """The checkpoint's ``config.json``: in the folder, or from its Hub repo; ``None`` if absent."""
    folder = Path(pretrained_name_or_path)
    if folder.is_dir():
        path = folder / CONFIG_NAME
        return path if path.is_file() else None
    from huggingface_hub import hf_hub_download

    keys = ("revision", "cache_dir", "force_download", "proxies", "token", "local_files_only")
    return Path(
        hf_hub_download(
            repo_id=str(pretrained_name_or_path),
            filename=CONFIG_NAME,
            **{k: hub[k] for k in keys if hub.get(k) is not None},
        )
    )


def config_blocks() -> dict[str, type]:
    """``{block name: its dataclass}`` of :class:`SCVLAConfig` (``tiny``, ``hf``, ``adapters``, ...)."""
    hints = get_type_hints(SCVLAConfig)
    return {f.name: hints[f.name] for f in fields(SCVLAConfig) if is_dataclass(hints[f.name])}
