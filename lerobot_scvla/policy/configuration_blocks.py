"""The blocks of :class:`~lerobot_scvla.policy.configuration_scvla.SCVLAConfig` (``--policy.<block>.<x>``).

* ``tiny``: the default backbone (EfficientNet-Lite0 + projector + a small Llama), read when
  ``--policy.backbone=tiny``;
* ``hf``: a Hugging Face image-text-to-text backbone, read when ``--policy.backbone`` names one;
* ``adapters``: the policy's own LoRA adapters, what trains, and the EMA of the trained weights;
* ``cofinetune``: the prompt families' sampling weights and loss terms;
* ``slow``: the slow system's budget and its detection threshold;
* ``augment``: training-time augmentation that moves the labels with the image;
* ``ablations``: switches that only experiments turn (each default is the paper's design).

The experts' block is :class:`lerobot_scvla.experts.configuration_experts.ExpertsConfig`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

FINETUNE_MODES = ("auto", "full", "adapters")
TORCH_DTYPES = ("auto", "bfloat16", "float16", "float32")
FAST_RESAMPLE = "fast_resample"
FAST_THEN_EXPERTS = "fast_then_experts"
SLOW_SYSTEMS = ("model", "oracle_gated", FAST_RESAMPLE, FAST_THEN_EXPERTS)
EXPERT_SELECTIONS = ("adaptive", "both")
CORRECT_WITH = ("model", "candidate")


def _default_lora_targets() -> list[str]:
    return ["q_proj", "k_proj", "v_proj", "o_proj"]


@dataclass
class TinyBackboneConfig:
    """The default backbone (``--policy.backbone=tiny``; fits 2 CPU cores).

    Attributes:
        vision_pretrained: load the EfficientNet-Lite0 ImageNet weights (they come from PyPI).
        vision_trainable_stages: train the last n of the encoder's 7 stages and its head (0 = frozen).
        image_grid: image tokens per side (the encoder's feature map is average-pooled to this grid).
        vision_fine_features: each image token also carries its cell's stride-16 encoder features (2 x 2
            sub-cells; spatial detail for the contact point at no extra tokens).
        vision_change_features: the detection and cause prompts' end-state tokens also carry each cell's
            encoder-feature change since the front image (what moved is the evidence of success).
        lm_hidden_size: width of the language model.
        lm_layers: decoder layers.
        lm_heads: attention heads.
        lm_kv_heads: key/value heads (grouped-query attention when fewer than ``lm_heads``).
        lm_intermediate_size: MLP width.
        lm_dropout: attention dropout.
        max_seq_len: longest sequence (image tokens + prompt + answer) the language model accepts.
        copy_head: a pointer head over the prompt's pose bins mixed into the answer's next-token
            distribution (pointer-generator), so a correction can copy the expert's values
            (:mod:`lerobot_scvla.policy.backbones.copy_head`).
    """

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
    copy_head: bool = True

    def __post_init__(self) -> None:
        if self.image_grid < 1 or self.lm_layers < 1 or self.lm_hidden_size % self.lm_heads:
            raise ValueError(
                "--policy.tiny: image_grid and lm_layers must be >= 1 and lm_hidden_size a multiple of "
                f"lm_heads; got image_grid={self.image_grid}, lm_layers={self.lm_layers}, "
                f"lm_hidden_size={self.lm_hidden_size}, lm_heads={self.lm_heads}."
            )


@dataclass
class HFBackboneConfig:
    """A Hugging Face image-text-to-text backbone (``--policy.backbone=<model id or folder>``).

    Attributes:
        trainable_modules: modules trained in full beside the adapters (e.g. ``multi_modal_projector``,
            ``connector``, ``visual.merger``); none by default.
        torch_dtype: dtype of the base weights: ``auto`` (``bfloat16`` on a CUDA GPU that supports it, else
            ``float16`` on CUDA, ``float32`` on the CPU), ``bfloat16``, ``float16``, ``float32``. Adapters
            always train in float32.
        trust_remote_code: let ``transformers`` run code shipped with the model; off unless asked.
        revision: the Hub revision (branch, tag or commit) of the base; empty = the default branch.
        chat_template: a Jinja chat template that overrides the model's; empty = the model's own, or, for a
            model without one (PaliGemma's checkpoints), the processor's own prompt format (its image token
            per image, then the text).
        gradient_checkpointing: recompute activations in the backward pass (less memory, slower steps).
    """

    trainable_modules: list[str] = field(default_factory=list)
    torch_dtype: str = "auto"
    trust_remote_code: bool = False
    revision: str = ""
    chat_template: str = ""
    gradient_checkpointing: bool = False

    def __post_init__(self) -> None:
        if self.torch_dtype not in TORCH_DTYPES:
            raise ValueError(
                f"--policy.hf.torch_dtype={self.torch_dtype!r} is not one of {', '.join(TORCH_DTYPES)}."
            )


@dataclass
class AdaptersConfig:
    """The policy's own LoRA adapters, what trains, and the EMA (all stored in ``model.safetensors``).

    Attributes:
        rank: LoRA rank (0 = no adapters).
        alpha: LoRA scaling numerator (the update is scaled by ``alpha / rank``).
        dropout: dropout on the adapters' input.
        targets: the language model's linear layers that carry adapters, by attribute name (``q_proj``);
            for a Hugging Face backbone also ``all-linear`` or a qualified name / regex matched anywhere in
            the model (e.g. to adapt the vision tower too).
        finetune_mode: ``full`` (language model + projector train, adapters frozen at zero), ``adapters``
            (only the adapters train; the paper's co-fine-tuning and CPL) or ``auto`` (the backbone's default:
            ``full`` for ``tiny``, whose language model starts random; ``adapters`` for a pretrained Hugging
            Face backbone, whose base stays frozen).
        ema_decay: keep an exponential moving average of the trainable weights (updated after every
            optimizer step, stored in ``model.safetensors`` and used for inference); 0 = off. The paper's CPL
            uses 0.999.
    """

    rank: int = 8
    alpha: float = 16.0
    dropout: float = 0.0
    targets: list[str] = field(default_factory=_default_lora_targets)
    finetune_mode: str = "auto"
    ema_decay: float = 0.0

    def __post_init__(self) -> None:
        if self.finetune_mode not in FINETUNE_MODES:
            raise ValueError(
                f"--policy.adapters.finetune_mode={self.finetune_mode!r} is not one of "
                f"{', '.join(FINETUNE_MODES)}."
            )
        if self.finetune_mode == "adapters" and self.rank <= 0:
            raise ValueError("--policy.adapters.finetune_mode=adapters needs --policy.adapters.rank > 0.")
        if not 0.0 <= self.ema_decay < 1.0:
            raise ValueError(f"--policy.adapters.ema_decay must be in [0, 1), got {self.ema_decay}.")


@dataclass
class CoFinetuneConfig:
    """Co-fine-tuning: one prompt family per frame, sampled with these weights among those the frame supports.

    Attributes:
        fast_weight: sampling weight of the fast (pose) prompt family.
        detect_weight: sampling weight of failure detection (yes / no).
        cause_weight: sampling weight of the failure cause (position / rotation / both).
        correct_weight: sampling weight of correction (failed pose + cause + candidate -> pose).
        detect_balance: weight each detection answer's loss by the inverse of how often its answer (yes or
            no) has come up so far in training, so that a dataset with more successes than failures does not
            teach the detector to say "done" (a wrong "done" costs the episode).
        cause_balance: weight each cause answer's loss likewise by the inverse of how often that cause has
            come up so far, so that the cause does not learn the failures' prior (the most common cause).
        literal_loss_weight: weight of the template's literal answer tokens (and the end token) in the loss,
            relative to the generated ones; constrained decoding forces literals, so they only matter for free
            generation.
        prompt_seed: seed of the per-frame prompt-family sampling (and of ``fast_resample``'s sampling).
        lwf_weight: weight of learning-without-forgetting distillation towards ``lwf_reference``'s answers
            (:mod:`lerobot_scvla.policy.distillation`; 0 = off, the default; CPL's ``--method=lwf`` sets it).
        lwf_reference: the frozen reference checkpoint of LwF.
        lwf_temperature: the distillation's softmax temperature.
        ewc_weight: weight λ of elastic weight consolidation, ``λ Σ F (θ − θ*)²``
            (:mod:`lerobot_scvla.policy.ewc`; 0 = off, the default; CPL's ``--method=ewc`` sets it).
        ewc_state: the file of θ* and the Fisher F (:func:`lerobot_scvla.policy.ewc.estimate_fisher`).
    """

    fast_weight: float = 1.0
    detect_weight: float = 1.0
    cause_weight: float = 1.0
    correct_weight: float = 1.0
    detect_balance: bool = True
    cause_balance: bool = False
    literal_loss_weight: float = 0.1
    prompt_seed: int = 0
    lwf_weight: float = 0.0
    lwf_reference: str = ""
    lwf_temperature: float = 2.0
    ewc_weight: float = 0.0
    ewc_state: str = ""

    @property
    def family_weights(self) -> dict[str, float]:
        """Sampling weight of each prompt family (``fast``, ``detect``, ``cause``, ``correct``)."""
        return {
            "fast": self.fast_weight,
            "detect": self.detect_weight,
            "cause": self.cause_weight,
            "correct": self.correct_weight,
        }

    def __post_init__(self) -> None:
        weights = self.family_weights
        if any(w < 0 for w in weights.values()) or not any(w > 0 for w in weights.values()):
            raise ValueError(
                f"--policy.cofinetune: family weights must be >= 0 and not all zero; got {weights}."
            )
        if self.lwf_weight < 0 or self.lwf_temperature <= 0:
            raise ValueError("--policy.cofinetune.lwf_weight must be >= 0 and lwf_temperature > 0.")
        if self.ewc_weight < 0 or (self.ewc_weight > 0 and not self.ewc_state):
            raise ValueError(
                "--policy.cofinetune.ewc_weight must be >= 0, and > 0 needs "
                "--policy.cofinetune.ewc_state=<file>."
            )
        if self.lwf_weight > 0 and not self.lwf_reference:
            raise ValueError(
                "--policy.cofinetune.lwf_weight > 0 needs --policy.cofinetune.lwf_reference=<checkpoint>."
            )
        if self.literal_loss_weight < 0:
            raise ValueError(
                f"--policy.cofinetune.literal_loss_weight must be >= 0, got {self.literal_loss_weight}."
            )


@dataclass
class SlowSystemConfig:
    """The slow system's budget and detection threshold.

    Attributes:
        max_corrections: slow-system corrections per episode after the first attempt; must not exceed the
            env's ``max_attempts - 1``.
        detect_threshold: the slow system judges the task done only when the model's probability of "yes"
            (renormalized over yes / no) is at least this; 0.5 = the most likely answer. Higher trades wrong
            "done"s (each one ends an episode that could still be rescued) for wasted retries after a real
            success (which a real robot pays with one more attempt).
    """

    max_corrections: int = 3
    detect_threshold: float = 0.5

    def __post_init__(self) -> None:
        if self.max_corrections < 0:
            raise ValueError(f"--policy.slow.max_corrections must be >= 0, got {self.max_corrections}.")
        if not 0.0 < self.detect_threshold < 1.0:
            raise ValueError(
                f"--policy.slow.detect_threshold must be in (0, 1), got {self.detect_threshold}."
            )


@dataclass
class AugmentConfig:
    """Training-time augmentation that moves the labels with the image (:mod:`.processor_augment`).

    Attributes:
        view_rotation_deg: each training frame's camera is turned about its optical centre by a random yaw,
            pitch and roll up to this many degrees (the image warped by the rotation's homography, every
            camera-frame pose, depth and the extrinsics turned with it); ``0``: off, the paper's training.
            Needs camera-frame poses and ``observation.camera.intrinsics`` (the library's builders store
            both).
    """

    view_rotation_deg: float = 0.0

    def __post_init__(self) -> None:
        check_view_rotation_deg(self.view_rotation_deg)


def check_view_rotation_deg(value: float) -> float:
    """Returns ``value`` if it is a valid ``--policy.augment.view_rotation_deg`` (in ``[0, 45)``).

    Raises:
        ValueError: otherwise.
    """
    if not 0.0 <= value < 45.0:
        raise ValueError(f"--policy.augment.view_rotation_deg must be in [0, 45), got {value}.")
    return value


@dataclass
class AblationsConfig:
    """Experiment switches; every default is the paper's design.

    Attributes:
        slow_system: ``model`` (detection, cause and correction asked of this model, candidates from the
            experts), ``oracle_gated`` (the env's ``oracle.success`` / ``oracle.cause`` replace detection
            and cause when present; for labelled ablations) or ``fast_resample`` (the "Fast x(n+1)" baseline:
            the fast prompt sampled again on each of the ``max_corrections`` later attempts, at
            ``resample_temperature``) or ``fast_then_experts`` (the fast pose, then the experts' candidates
            one per attempt: no detection, no cause, no correction prompt).
        resample_temperature: sampling temperature of ``fast_resample``.
        expert_selection: ``adaptive`` (only the experts the diagnosed cause calls for, the paper's design) or
            ``both`` (every failure asks the position and the rotation experts, as for the cause "both").
        correct_with: ``model`` (the correction prompt: failed pose + cause + candidate -> pose, the paper's
            design) or ``candidate`` (the expert's candidate is sent as it is).
        constrained_decoding: decode with the answer grammars (a pose always parses); ``false`` = free greedy
            generation, parsed afterwards.
        max_new_tokens: generation limit of free decoding.
        bin_label_sigma: if > 0, a generated pose bin's target is a Gaussian of this width (in bins) over
            the neighbouring bins instead of the one bin (an ordinal-aware cross-entropy); 0 = plain
            cross-entropy, as in the paper.
        keyframe_step: on keyframe data that carries ``observation.keyframe.index``, the fast prompt names
            the keyframe's step in the plan (RLBench keyframe agents' timestep); ``false``: the paper's fast
            prompt (the step is then seen only in the image).
        cause_surface: the cause prompt also quotes the direction the surface faces at the executed contact,
            the rotation expert's plane fit to the depth map there, in the bins of the pose's up direction
            (:mod:`lerobot_scvla.policy.contact_surface`); needs ``observation.images.depth`` and
            ``observation.camera.intrinsics``. Articulated tasks only (the keyframe cause prompt is
            unchanged). ``false``: the paper's cause prompt.
    """

    slow_system: str = "model"
    resample_temperature: float = 1.0
    expert_selection: str = "adaptive"
    correct_with: str = "model"
    constrained_decoding: bool = True
    max_new_tokens: int = 96
    bin_label_sigma: float = 0.0
    keyframe_step: bool = True
    cause_surface: bool = False

    def __post_init__(self) -> None:
        if self.slow_system not in SLOW_SYSTEMS:
            raise ValueError(
                f"--policy.ablations.slow_system={self.slow_system!r} is not one of "
                f"{', '.join(SLOW_SYSTEMS)}."
            )
        if self.expert_selection not in EXPERT_SELECTIONS:
            raise ValueError(
                f"--policy.ablations.expert_selection={self.expert_selection!r} is not one of "
                f"{', '.join(EXPERT_SELECTIONS)}."
            )
        if self.correct_with not in CORRECT_WITH:
            raise ValueError(
                f"--policy.ablations.correct_with={self.correct_with!r} is not one of "
                f"{', '.join(CORRECT_WITH)}."
            )
        if self.bin_label_sigma < 0:
            raise ValueError(f"--policy.ablations.bin_label_sigma must be >= 0, got {self.bin_label_sigma}.")
        if self.resample_temperature < 0:
            raise ValueError(
                f"--policy.ablations.resample_temperature must be >= 0, got {self.resample_temperature}."
            )
