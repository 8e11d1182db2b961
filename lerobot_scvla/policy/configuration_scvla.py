"""Configuration of the SC-VLA policy (``--policy.type=scvla``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig, CosineDecayWithWarmupSchedulerConfig

from lerobot_scvla import schema
from lerobot_scvla.pose import POSE_DIM


@PreTrainedConfig.register_subclass("scvla")
@dataclass
class SCVLAConfig(PreTrainedConfig):
    """SC-VLA: one vision-language model whose prompt selects the fast system (pose) or the slow system.

    The action is the 9-float contact pose of :mod:`lerobot_scvla.pose`, normalized with MIN_MAX dataset
    statistics and written as text in 100 bins (:mod:`lerobot_scvla.pose_text`). Geometry and labels
    (:data:`lerobot_scvla.schema.EXCLUDED_FROM_NORMALIZATION`) are never normalized.

    Attributes:
        image_size: square size the processor resizes camera images to.
        front_key: the RGB image before the attempt (the fast and correction prompts' image).
        end_state_key: the RGB image after the attempt (the detection prompt's image).
        max_corrections: slow-system corrections per episode after the first attempt; must not exceed the
            env's ``max_attempts - 1``.
        optimizer_lr: learning rate of the trainable parameters.
        optimizer_weight_decay: AdamW weight decay.
        optimizer_grad_clip_norm: gradient clipping norm.
        scheduler_warmup_steps: cosine schedule warm-up.
        scheduler_decay_steps: cosine schedule length.
    """

    n_obs_steps: int = 1
    normalization_mapping: dict[str, NormalizationMode] = field(
        default_factory=lambda: {
            "VISUAL": NormalizationMode.IDENTITY,
            "STATE": NormalizationMode.IDENTITY,
            "ACTION": NormalizationMode.MIN_MAX,
        }
    )
    image_size: int = 128
    front_key: str = schema.FRONT
    end_state_key: str = schema.END_STATE
    max_corrections: int = 3

    optimizer_lr: float = 3e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 1e-4
    optimizer_grad_clip_norm: float = 1.0
    scheduler_warmup_steps: int = 100
    scheduler_decay_steps: int = 10_000
    scheduler_decay_lr: float = 1e-5

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.image_size < 32:
            raise ValueError(f"image_size must be at least 32, got {self.image_size}.")
        if self.max_corrections < 0:
            raise ValueError(f"max_corrections must be >= 0, got {self.max_corrections}.")

    def validate_features(self) -> None:
        """Checks that the dataset provides the front image and a 9-float pose action."""
        if self.front_key not in self.input_features:
            raise ValueError(
                f"SC-VLA needs the RGB image {self.front_key!r}; "
                f"the inputs are {sorted(self.input_features)}. "
                f"Build data with scvla-build-dataset, or map your camera with "
                f'--rename_map=\'{{"observation.images.<yours>": "{self.front_key}"}}\'.'
            )
        action = self.output_features.get("action")
        if action is None or action.type is not FeatureType.ACTION or tuple(action.shape) != (POSE_DIM,):
            shape = None if action is None else tuple(action.shape)
            raise ValueError(
                "SC-VLA's action is the 9-float contact pose [px, py, pz, ux, uy, uz, fx, fy, fz]; "
                f"got {shape}."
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

    @property
    def observation_delta_indices(self) -> None:
        """One frame per sample: no temporal context."""
        return None

    @property
    def action_delta_indices(self) -> None:
        """One pose per sample: no action chunk."""
        return None

    @property
    def reward_delta_indices(self) -> None:
        """No rewards."""
        return None
