"""Configuration of the SC-VLA policy (``--policy.type=scvla``)."""

from __future__ import annotations

from dataclasses import dataclass, field

from lerobot.configs import FeatureType, NormalizationMode, PreTrainedConfig
from lerobot.optim import AdamWConfig, CosineDecayWithWarmupSchedulerConfig

from lerobot_scvla import keys
from lerobot_scvla.config_mixins import OneFrameOnePose
from lerobot_scvla.policy import processor_steps  # noqa: F401  (registers the processor steps by name)
from lerobot_scvla.pose import POSE_DIM

FINETUNE_MODES = ("auto", "full", "adapters")
TORCH_DTYPES = ("auto", "bfloat16", "float16", "float32")
FAST_RESAMPLE = "fast_resample"
SLOW_SYSTEMS = ("model", "oracle_gated", FAST_RESAMPLE)
EXPERT_SELECTIONS = ("adaptive", "both")


@PreTrainedConfig.register_subclass("scvla")
@dataclass
class SCVLAConfig(OneFrameOnePose, PreTrainedConfig):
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
        backbone: the vision-language backbone, by name (:data:`lerobot_scvla.policy.backbones.BACKBONES`);
            ``tiny`` = EfficientNet-Lite0 (ImageNet weights from PyPI) + projector + a small Llama built
            from a config and trained fully. Any other value is a Hugging Face image-text-to-text model (a
            Hub id or a local folder; :mod:`lerobot_scvla.policy.backbones.hf`, ``docs/backbones.md``).
        vision_pretrained: load the EfficientNet-Lite0 ImageNet weights (tiny backbone).
        vision_trainable_stages: train the last n of the encoder's 7 stages and its head (0 = frozen).
        image_grid: image tokens per side (the encoder's feature map is average-pooled to this grid).
        vision_fine_features: each image token also carries its cell's stride-16 encoder features (2 x 2
            sub-cells; spatial detail for the contact point at no extra tokens).
        vision_change_features: the detection and cause prompts' end-state tokens also carry each cell's
            encoder-feature change since the front image (tiny backbone; what moved is the evidence of
            success).
        lm_hidden_size: width of the language model.
        lm_layers: decoder layers.
        lm_heads: attention heads.
        lm_kv_heads: key/value heads (grouped-query attention when fewer than ``lm_heads``).
        lm_intermediate_size: MLP width.
        lm_dropout: attention dropout.
        max_seq_len: longest sequence (image tokens + prompt + answer) the language model accepts.
        lora_rank: rank of the policy's own LoRA adapters on the language model (0 = none).
        lora_alpha: LoRA scaling numerator (the update is scaled by ``alpha / rank``).
        lora_dropout: dropout on the adapters' input.
        lora_targets: names of the language model's linear layers that carry adapters.
        finetune_mode: ``full`` (language model + projector train, adapters frozen at zero), ``adapters``
            (only the LoRA adapters train; the paper's co-fine-tuning and CPL) or ``auto`` (the backbone's
            default: ``full`` for ``tiny``, whose language model starts random; ``adapters`` for a pretrained
            Hugging Face backbone, whose base stays frozen).
        ema_decay: keep an exponential moving average of the trainable weights (updated in ``update()``
            after every optimizer step, stored in ``model.safetensors`` and used for inference); 0 = off.
            The paper's CPL uses 0.999.
        fast_weight: sampling weight of the fast (pose) prompt family in co-fine-tuning.
        detect_weight: sampling weight of failure detection (yes / no).
        detect_balance: weight each detection answer's loss by the inverse of how often its answer (yes or
            no) has come up so far in training, so that a dataset with more successes than failures does not
            teach the detector to say "done" (a wrong "done" costs the episode).
        cause_weight: sampling weight of the failure cause (position / rotation / both).
        correct_weight: sampling weight of correction (failed pose + cause + candidate -> pose).
        literal_loss_weight: weight of the template's literal answer tokens (and the end token) in the loss,
            relative to the generated ones; constrained decoding forces literals, so they only matter for free
            generation.
        bin_label_sigma: if > 0, a generated pose bin's target is a Gaussian of this width (in bins) over
            the neighbouring bins instead of the one bin (an ordinal-aware cross-entropy); 0 = plain
            cross-entropy, as in the paper.
        prompt_seed: seed of the per-frame prompt-family sampling.
        constrained_decoding: decode with the answer grammars (a pose always parses); ``false`` = free greedy
            generation, parsed afterwards (for comparison).
        max_new_tokens: generation limit of free decoding.
        slow_system: ``model`` (detection, cause and correction asked of this model, candidates from
            ``expert``) or ``oracle_gated`` (the env's ``oracle.success`` / ``oracle.cause`` replace
            detection and cause when present; for labelled ablations) or ``fast_resample`` (no slow system:
            the fair "Fast x(n+1)" baseline samples the fast prompt again on each of the ``max_corrections``
            later attempts, at ``resample_temperature``).
        resample_temperature: sampling temperature of ``fast_resample``.
        detect_threshold: the slow system judges the task done only when the model's probability of "yes"
            (renormalized over yes / no) is at least this; 0.5 = the most likely answer. Higher trades
            wrong "done"s (each one ends an episode that could still be rescued) for wasted retries after a
            real success (which a real robot pays with one more attempt).
        expert_selection: ``adaptive`` (only the experts the diagnosed cause calls for, the paper's design)
            or ``both`` (every failure asks the position and the rotation experts, as for the cause "both";
            the comparison of expert calls per episode).
        correct_with: ``model`` (the correction prompt: failed pose + cause + candidate -> pose, the paper's
            design) or ``candidate`` (the expert's candidate is sent as it is; an ablation).
        expert: the candidate generator of the slow system (:data:`lerobot_scvla.experts.factory.EXPERTS`).
        expert_radius: ring spacing of the depth expert's candidate contact points, as a fraction of the
            image width.
        expert_path: the ``learned`` expert's folder (a position-expert checkpoint, optionally with
            ``experts.json``; :mod:`lerobot_scvla.experts.learned`).
        depth_key: the depth image the expert reads.
        depth_unit: unit of the loaded depth, ``m`` (``--dataset.depth_output_unit=m``) or ``mm``
            (LeRobot's default).
        intrinsics_key: the 3x3 camera matrix the expert reads.
        rollout_log: a JSON-lines file the policy appends one record per attempt to (off if empty).
        hf_lora_targets: Hugging Face backbones: linear layers of the language model that get LoRA adapters
            (rank, alpha, dropout from ``lora_*``), by attribute name (``q_proj``), ``all-linear``, or a
            qualified name / regex matched anywhere in the model (e.g. to adapt the vision tower too).
        hf_trainable_modules: Hugging Face backbones: modules trained in full beside the adapters (e.g.
            ``multi_modal_projector``, ``connector``, ``visual.merger``); none by default.
        torch_dtype: Hugging Face backbones: dtype of the base weights: ``auto`` (``bfloat16`` on a CUDA GPU
            that supports it, else ``float16`` on CUDA, ``float32`` on the CPU), ``bfloat16``, ``float16``,
            ``float32``. Adapters always train in float32.
        trust_remote_code: Hugging Face backbones: let ``transformers`` run code shipped with the model; off
            unless asked.
        hf_revision: Hugging Face backbones: the Hub revision (branch, tag or commit) of the base; empty =
            the default branch.
        hf_chat_template: Hugging Face backbones: a Jinja chat template that overrides the model's; empty =
            the model's own, or, for a model without one (PaliGemma's checkpoints), the processor's own
            prompt format (its image token per image, then the text).
        hf_gradient_checkpointing: Hugging Face backbones: recompute activations in the backward pass
            (less memory, slower steps).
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
    front_key: str = keys.FRONT
    end_state_key: str = keys.END_STATE
    max_corrections: int = 3

    optimizer_lr: float = 3e-4
    optimizer_betas: tuple[float, float] = (0.9, 0.999)
    optimizer_eps: float = 1e-8
    optimizer_weight_decay: float = 1e-4
    optimizer_grad_clip_norm: float = 1.0
    scheduler_warmup_steps: int = 100
    scheduler_decay_steps: int = 10_000
    scheduler_decay_lr: float = 1e-5

    # Backbone (the default "tiny" one fits 2 CPU cores).
    backbone: str = "tiny"
    vision_pretrained: bool = True
    vision_trainable_stages: int = 0
    image_grid: int = 4
    vision_fine_features: bool = True
    vision_change_features: bool = True
    lm_hidden_size: int = 192
    lm_layers: int = 4
    lm_heads: int = 4
    lm_kv_heads: int = 4
    lm_intermediate_size: int = 512
    lm_dropout: float = 0.0
    max_seq_len: int = 512

    # The policy's own adapters and EMA (both live in model.safetensors).
    lora_rank: int = 8
    lora_alpha: float = 16.0
    lora_dropout: float = 0.0
    lora_targets: list[str] = field(default_factory=lambda: ["q_proj", "k_proj", "v_proj", "o_proj"])
    finetune_mode: str = "auto"
    ema_decay: float = 0.0

    # Co-fine-tuning: one prompt family per frame, sampled with these weights among those the frame supports.
    fast_weight: float = 1.0
    detect_weight: float = 1.0
    detect_balance: bool = True
    cause_weight: float = 1.0
    correct_weight: float = 1.0
    literal_loss_weight: float = 0.1
    bin_label_sigma: float = 0.0
    prompt_seed: int = 0

    # Decoding.
    constrained_decoding: bool = True
    max_new_tokens: int = 96

    # Slow system.
    slow_system: str = "model"
    resample_temperature: float = 1.0
    detect_threshold: float = 0.5
    expert_selection: str = "adaptive"
    correct_with: str = "model"
    expert: str = "depth"
    expert_radius: float = 0.06
    expert_path: str = ""
    depth_key: str = keys.DEPTH
    depth_unit: str = "m"
    intrinsics_key: str = keys.INTRINSICS
    rollout_log: str = ""

    # Hugging Face backbones (--policy.backbone=<model id or folder>; docs/backbones.md).
    hf_lora_targets: list[str] = field(default_factory=lambda: ["q_proj", "k_proj", "v_proj", "o_proj"])
    hf_trainable_modules: list[str] = field(default_factory=list)
    torch_dtype: str = "auto"
    trust_remote_code: bool = False
    hf_revision: str = ""
    hf_chat_template: str = ""
    hf_gradient_checkpointing: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.image_size < 32:
            raise ValueError(f"image_size must be at least 32, got {self.image_size}.")
        if self.max_corrections < 0:
            raise ValueError(f"max_corrections must be >= 0, got {self.max_corrections}.")
        if self.finetune_mode not in FINETUNE_MODES:
            raise ValueError(
                f"finetune_mode={self.finetune_mode!r} is not one of {', '.join(FINETUNE_MODES)}."
            )
        if self.finetune_mode == "adapters" and self.lora_rank <= 0:
            raise ValueError("finetune_mode=adapters needs lora_rank > 0.")
        if self.torch_dtype not in TORCH_DTYPES:
            raise ValueError(f"torch_dtype={self.torch_dtype!r} is not one of {', '.join(TORCH_DTYPES)}.")
        if not 0.0 <= self.ema_decay < 1.0:
            raise ValueError(f"ema_decay must be in [0, 1), got {self.ema_decay}.")
        weights = self.family_weights
        if any(w < 0 for w in weights.values()) or not any(w > 0 for w in weights.values()):
            raise ValueError(f"Prompt-family weights must be >= 0 and not all zero; got {weights}.")
        if self.bin_label_sigma < 0:
            raise ValueError(f"bin_label_sigma must be >= 0, got {self.bin_label_sigma}.")
        if self.literal_loss_weight < 0:
            raise ValueError(f"literal_loss_weight must be >= 0, got {self.literal_loss_weight}.")
        if self.depth_unit not in ("m", "mm"):
            raise ValueError(f"depth_unit must be 'm' or 'mm', got {self.depth_unit!r}.")
        if self.correct_with not in ("model", "candidate"):
            raise ValueError(f"correct_with={self.correct_with!r} is not one of model, candidate.")
        if not 0.0 < self.detect_threshold < 1.0:
            raise ValueError(f"detect_threshold must be in (0, 1), got {self.detect_threshold}.")
        if self.expert_selection not in EXPERT_SELECTIONS:
            raise ValueError(
                f"expert_selection={self.expert_selection!r} is not one of {', '.join(EXPERT_SELECTIONS)}."
            )
        if self.slow_system not in SLOW_SYSTEMS:
            raise ValueError(f"slow_system={self.slow_system!r} is not one of {', '.join(SLOW_SYSTEMS)}.")
        if self.image_grid < 1 or self.lm_layers < 1 or self.lm_hidden_size % self.lm_heads:
            raise ValueError(
                "image_grid and lm_layers must be >= 1 and lm_hidden_size a multiple of lm_heads."
            )

    @property
    def family_weights(self) -> dict[str, float]:
        """Sampling weight of each prompt family (``fast``, ``detect``, ``cause``, ``correct``)."""
        return {
            "fast": self.fast_weight,
            "detect": self.detect_weight,
            "cause": self.cause_weight,
            "correct": self.correct_weight,
        }

    def validate_features(self) -> None:
        """Checks that the dataset provides the front image and a 9-float pose action."""
        if self.front_key not in self.input_features:
            raise ValueError(
                f"SC-VLA needs the RGB image {self.front_key!r}; "
                f"the inputs are {sorted(self.input_features)}. "
                "Build data with scvla-build-dataset, or name your camera: --policy.front_key="
                "observation.images.<yours> (a fresh policy; LeRobot's --rename_map only applies when "
                "fine-tuning a checkpoint given with --policy.path)."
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
