"""``SCVLAPolicy``: one vision-language model, prompted as the fast system (a pose) or the slow system.

Training (``forward``): every frame's prompt families come rendered and tokenized by the pre-processor
(:class:`~lerobot_scvla.policy.processor_steps.PromptStep`, then
:class:`~lerobot_scvla.policy.processor_tokenizer.TokenizePromptsStep`: answers in the grammar's pieces); the
policy samples one family per frame with the config's weights among those the frame supports and computes
cross-entropy on answer tokens only: the generated (slot) tokens with weight 1, the forced literal tokens and
the end token with ``literal_loss_weight`` (they never matter for constrained decoding; a small weight keeps
free generation usable for comparison).

Inference (``select_action``): on an episode's first attempt (``observation.attempt.index`` 0 or absent) the
fast prompt; later, :meth:`lerobot_scvla.policy.slow_system.SlowSystem.step` (detection -> cause -> experts ->
correction). On keyframe tasks (a 7-DoF action, ``observation.keyframe.index``) the fast prompt gives every
keyframe and the slow system checks each one after it ran (:mod:`~lerobot_scvla.policy.keyframe_slow_system`).
Answers are decoded in the grammars; the output is the normalized pose (NaN rows: "stop", the stop pose).

Checkpoints are LeRobot's (``config.json`` + ``model.safetensors``, which holds the backbone, the policy's own
LoRA adapters and the EMA) plus the backbone's assets (the tokenizer file), written by ``_save_pretrained``
and read back by ``from_pretrained``.
"""

from __future__ import annotations

import builtins
import logging
import random
import time
from collections import Counter
from collections.abc import Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch
import torch.nn.functional as F  # noqa: N812
from lerobot.configs import PreTrainedConfig
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import Tensor

from lerobot_scvla import keys
from lerobot_scvla.experts.factory import make_expert
from lerobot_scvla.policy.answer_loss import answer_metrics, soft_bin_loss
from lerobot_scvla.policy.backbones import asset_files, make_backbone
from lerobot_scvla.policy.configuration_scvla import SCVLAConfig
from lerobot_scvla.policy.decoding import (
    CompiledGrammar,
    DecodeResult,
    constrained_decode,
    free_decode,
    single_bin_token_ids,
)
from lerobot_scvla.policy.distillation import ReferenceModel, distillation_loss
from lerobot_scvla.policy.ema import ParameterEMA
from lerobot_scvla.policy.ewc import EWCPenalty
from lerobot_scvla.policy.keyframe_decisions import decide_keyframe
from lerobot_scvla.policy.processor_steps import PROMPTS
from lerobot_scvla.policy.processor_tokenizer import (
    ANSWER_GENERATED,
    ANSWER_IDS,
    PROMPT_IDS,
    TOKENIZER_FINGERPRINT,
)
from lerobot_scvla.policy.rollout_logging import PolicyRolloutLog, batch_int
from lerobot_scvla.policy.slow_observation import observation_from_batch
from lerobot_scvla.policy.slow_system import (
    EpisodeState,
    SlowObservation,
    SlowSystem,
    SlowTrace,
    make_slow_system,
    pose_from_answer,
)
from lerobot_scvla.policy.text import prompts

T = TypeVar("T", bound="SCVLAPolicy")
IGNORE = -100
_HUB_KWARGS = (
    "force_download",
    "resume_download",
    "proxies",
    "token",
    "cache_dir",
    "local_files_only",
    "revision",
)


class SCVLAPolicy(PreTrainedPolicy):
    """SC-VLA: fast pose prediction and slow self-correction with one model (``--policy.type=scvla``).

    Args:
        config: the policy config.
        dataset_stats: the dataset's statistics (unused: the processor normalizes).
        assets_dir: a checkpoint folder to read the backbone's assets (tokenizer) from; set by
            :meth:`from_pretrained`.
        **kwargs: ignored (``dataset_meta`` arrives from LeRobot's factory).
    """

    config_class = SCVLAConfig
    name = "scvla"

    def __init__(
        self,
        config: SCVLAConfig,
        dataset_stats: dict[str, dict[str, Tensor]] | None = None,
        assets_dir: str | Path | None = None,
        **kwargs: Any,
    ):
        super().__init__(config)
        config.validate_features()
        self.config: SCVLAConfig = config
        self.backbone = make_backbone(config, assets_dir)
        self.tokenizer = self.backbone.tokenizer
        self.tokenizer_fingerprint = str(self.tokenizer.fingerprint)
        self.answer_grammars = prompts.family_grammars(config.with_gripper)
        self.grammars = {
            family: CompiledGrammar.compile(grammar, self.tokenizer)
            for family, grammar in self.answer_grammars.items()
        }
        self._apply_finetune_mode()
        self.ema: ParameterEMA | None = None
        if config.adapters.ema_decay > 0:
            trainable = [(n, p) for n, p in self.named_parameters() if p.requires_grad]
            self.ema = ParameterEMA(trainable, config.adapters.ema_decay)
        self._rng = random.Random(config.cofinetune.prompt_seed)
        self._lwf_reference: ReferenceModel | None = None
        self._ewc: EWCPenalty | None = None
        self._answer_counts: dict[str, Counter[str]] = {}
        self._bin_token_ids = single_bin_token_ids(self.tokenizer)
        self.slow_system: SlowSystem = make_slow_system(config, self, make_expert(config.experts))
        self.rollout_log = PolicyRolloutLog(config.rollout_log) if config.rollout_log else None
        self._warned_depth = False
        self.reset()

    # ------------------------------------------------------------------------------------ parameters

    def _apply_finetune_mode(self) -> None:
        groups = self.backbone.parameter_groups()
        for p in self.parameters():
            p.requires_grad_(False)
        mode = self.config.adapters.finetune_mode
        if mode == "auto":
            mode = self.backbone.default_finetune_mode
        if mode == "full":
            trainable = [*groups["vision"], *groups["projector"], *groups["language_model"]]
        else:
            trainable = list(groups["adapters"])
        for p in trainable:
            p.requires_grad_(True)
        n_train = sum(p.numel() for p in self.parameters() if p.requires_grad)
        n_total = sum(p.numel() for p in self.parameters())
        logging.info(
            "SC-VLA (%s, finetune_mode=%s): %d of %d parameters trainable (trainable_fraction=%.6f)",
            self.config.backbone,
            mode,
            n_train,
            n_total,
            n_train / max(n_total, 1),
        )

    def get_optim_params(self) -> list[torch.nn.Parameter]:
        """The trainable parameters (see ``finetune_mode``)."""
        return [p for p in self.parameters() if p.requires_grad]

    def parameter_counts(self) -> dict[str, int]:
        """Parameter counts per backbone group, trainable and total."""
        counts = {k: sum(p.numel() for p in v) for k, v in self.backbone.parameter_groups().items()}
        vision = getattr(self.backbone, "vision", None)
        if vision is not None:
            counts["vision_total"] = sum(p.numel() for p in vision.parameters())
        counts["trainable"] = sum(p.numel() for p in self.parameters() if p.requires_grad)
        counts["total"] = sum(p.numel() for p in self.parameters())
        return counts

    def update(self) -> None:
        """Called by LeRobot's train loop after every optimizer step: the EMA step (if enabled)."""
        if self.ema is not None:
            self.ema.update()

    @contextmanager
    def inference_weights(self) -> Iterator[None]:
        """The weights inference uses: the EMA's when enabled and initialized, else the live ones."""
        with self.ema.applied() if self.ema is not None else nullcontext():
            yield

    def _get_default_peft_targets(self) -> dict[str, Any] | None:
        return self.backbone.default_peft_targets() or None

    def _validate_peft_config(self, peft_config: Any) -> None:
        super()._validate_peft_config(peft_config)
        logging.warning(
            "SC-VLA carries its own LoRA adapters (--policy.adapters.finetune_mode=adapters keeps "
            "model.safetensors "
            "self-contained and reloadable with --policy.path); LeRobot's --peft wrapper writes an "
            "adapter-only checkpoint instead."
        )

    # ------------------------------------------------------------------------------------ checkpoints

    def _save_pretrained(self, save_directory: Path, state_dict: dict[str, Tensor] | None = None) -> None:
        # A backbone on a pretrained base (Hugging Face) rebuilds its frozen weights from that base: leave
        # them out, so model.safetensors holds what training changed (adapters, trained modules, EMA).
        frozen = {f"backbone.{k}" for k in self.backbone.base_state_keys(frozen_only=True)}
        if frozen:
            state = self.state_dict() if state_dict is None else state_dict
            state_dict = {k: v for k, v in state.items() if k not in frozen}
        super()._save_pretrained(save_directory, state_dict=state_dict)
        self.backbone.save_assets(Path(save_directory))

    @classmethod
    def _load_as_safetensor(cls, model: T, model_file: str, map_location: str, strict: bool) -> T:
        """LeRobot's loading, without warnings about base weights a checkpoint leaves out on purpose."""
        from lerobot.policies.utils import log_model_loading_keys
        from lerobot.utils.device_utils import resolve_safetensors_device
        from safetensors.torch import load_model as load_model_as_safetensor

        missing, unexpected = load_model_as_safetensor(
            model, model_file, strict=False, device=resolve_safetensors_device(map_location)
        )
        rebuilt = {f"backbone.{k}" for k in model.backbone.base_state_keys()}
        missing = [k for k in missing if k not in rebuilt]
        # Even when LeRobot loads non-strictly (its default): a random copy head would change every answer.
        if any(k.startswith("backbone.copy_head.") for k in missing):
            raise RuntimeError(
                f"{model_file} was saved without the copy head (before --policy.tiny.copy_head existed, or "
                "with it off), but the config turns it on. Run `scvla-migrate-config <its pretrained_model "
                "folder>` once (it writes copy_head=false into config.json), or pass "
                "--policy.tiny.copy_head=false."
            )
        if strict and (missing or unexpected):
            raise RuntimeError(f"Missing keys {missing}, unexpected keys {unexpected} in {model_file}.")
        log_model_loading_keys(missing, unexpected)
        return model

    @classmethod
    def from_pretrained(
        cls: builtins.type[T],
        pretrained_name_or_path: str | Path,
        *,
        config: PreTrainedConfig | None = None,
        **kwargs: Any,
    ) -> T:
        """LeRobot's loading, plus the backbone's assets (tokenizer) from the same folder or Hub repo."""
        hub = {k: kwargs[k] for k in _HUB_KWARGS if k in kwargs}
        if config is None:
            config = SCVLAConfig.from_pretrained(pretrained_name_or_path, **hub)
        kwargs.setdefault("assets_dir", _assets_dir(pretrained_name_or_path, config, hub))
        return super().from_pretrained(pretrained_name_or_path, config=config, **kwargs)  # type: ignore[misc]

    # -------------------------------------------------------------------------------------- training

    def family_images(self, batch: dict[str, Any], family: str, i: int) -> list[tuple[str, Tensor]] | None:
        """The images prompt ``family`` sees of frame ``i`` (``None`` when the batch lacks one)."""
        image_keys = {
            prompts.FRONT_IMAGE: self.config.front_key,
            prompts.END_STATE_IMAGE: self.config.end_state_key,
        }
        out = []
        for role in prompts.family_image_roles(family, self.config.with_gripper):
            img = batch.get(image_keys[role])
            if not isinstance(img, Tensor):
                return None
            out.append((role, img[i]))
        return out

    def seed_family_sampling(self, seed: int) -> None:
        """Restarts the prompt-family sampling from ``seed`` (``--policy.cofinetune.prompt_seed``)."""
        self._rng.seed(seed)

    @property
    def detect_answer_counts(self) -> Counter[str]:
        """How often each detection answer (``yes`` / ``no``) has been trained on (``detect_balance``)."""
        return Counter(self._answer_counts.get(prompts.DETECT, Counter()))

    def reset_detect_balance(self) -> None:
        """Forgets the answer counts that ``detect_balance`` and ``cause_balance`` weight by."""
        self._answer_counts = {}

    def check_tokenized(self, batch: dict[str, Any]) -> None:
        """Refuses ids that the pre-processor made with another vocabulary than the backbone's.

        Raises:
            ValueError: if the batch's tokenizer fingerprint is not this policy's.
        """
        fingerprint = batch.get(TOKENIZER_FINGERPRINT)
        if fingerprint is not None and fingerprint != self.tokenizer_fingerprint:
            raise ValueError(
                f"The pre-processor tokenized this batch with another vocabulary ({str(fingerprint)[:12]}) "
                f"than the policy's backbone ({self.tokenizer_fingerprint[:12]}): build the processors from "
                "the same checkpoint as the policy (lerobot-train / lerobot-eval do so with --policy.path)."
            )

    def prompt_ids(self, entry: dict[str, Any]) -> list[int]:
        """A rendered family's prompt ids: the pre-processor's, else the text tokenized here."""
        ids = entry.get(PROMPT_IDS)
        return list(ids) if ids is not None else self.tokenizer.encode(entry["text"])

    def _sample_family(self, rendered: dict[str, dict[str, Any]]) -> str | None:
        weights = self.config.family_weights
        options = [f for f in prompts.FAMILIES if f in rendered and rendered[f]["answer"] is not None]
        options = [f for f in options if weights[f] > 0]
        if not options:
            return None
        return self._rng.choices(options, weights=[weights[f] for f in options], k=1)[0]

    def forward(self, batch: dict[str, Any], reduction: str = "mean") -> tuple[Tensor, dict[str, Any]]:
        """Co-fine-tuning loss: one sampled prompt family per frame, cross-entropy on its answer.

        Args:
            batch: a pre-processed batch (it carries ``scvla.prompts``).
            reduction: ``mean`` (a scalar) or ``none`` (one loss per frame; frames without a family get 0).
        """
        rendered = batch.get(PROMPTS)
        if rendered is None:
            raise ValueError(
                "The batch has no rendered prompts: run it through SC-VLA's pre-processor first."
            )
        self.check_tokenized(batch)
        rows, families, images, prompt_ids, answers, generated = [], [], [], [], [], []
        for i, frame in enumerate(rendered):
            family = self._sample_family(frame)
            imgs = self.family_images(batch, family, i) if family else None
            if family is None or imgs is None:
                continue
            entry = frame[family]
            if ANSWER_IDS in entry:
                ids, gen = list(entry[ANSWER_IDS]), list(entry[ANSWER_GENERATED])
            else:  # a pre-processor saved before tokenization was its step
                ids, gen = self.grammars[family].answer_ids(entry["answer"])
            rows.append(i)
            families.append(family)
            images.append(imgs)
            prompt_ids.append(self.prompt_ids(entry))
            answers.append(ids)
            generated.append(gen)
        if not rows:
            zero = sum(p.sum() for p in self.get_optim_params()) * 0.0
            return (zero.expand(len(rendered)) if reduction == "none" else zero), {"loss": 0.0}
        logits = self.backbone.answer_logits(images, prompt_ids, answers)
        device = logits.device
        width = logits.shape[1]
        targets = torch.full((len(rows), width), IGNORE, dtype=torch.long, device=device)
        gen_mask = torch.zeros(len(rows), width, dtype=torch.bool, device=device)
        for j, (ids, gen) in enumerate(zip(answers, generated, strict=True)):
            targets[j, : len(ids)] = torch.as_tensor(ids, device=device)
            gen_mask[j, : len(gen)] = torch.as_tensor(gen, device=device)
        lit_mask = (targets != IGNORE) & ~gen_mask
        ce = F.cross_entropy(
            logits.flatten(0, 1).float(), targets.flatten(), ignore_index=IGNORE, reduction="none"
        )
        ce = ce.view(len(rows), width)
        if self.config.ablations.bin_label_sigma > 0 and self._bin_token_ids is not None:
            ce = soft_bin_loss(
                logits, targets, gen_mask, ce, self._bin_token_ids, self.config.ablations.bin_label_sigma
            )
        gen_loss = (ce * gen_mask).sum(1) / gen_mask.sum(1).clamp(min=1)
        lit_loss = (ce * lit_mask).sum(1) / lit_mask.sum(1).clamp(min=1)
        per_frame = gen_loss + self.config.cofinetune.literal_loss_weight * lit_loss
        if self.config.cofinetune.detect_balance and self.training:
            per_frame = per_frame * self._balance_weights(rendered, rows, families, prompts.DETECT, device)
        if self.config.cofinetune.cause_balance and self.training:
            per_frame = per_frame * self._balance_weights(rendered, rows, families, prompts.CAUSE, device)
        # Continual-learning terms (CPL's lwf / ewc), after the detection balance: it must not scale them.
        lwf = self.config.cofinetune
        if lwf.lwf_weight > 0 and self.training:
            if self._lwf_reference is None:
                self._lwf_reference = ReferenceModel(lwf.lwf_reference)  # a plain object: never saved
            reference = self._lwf_reference.answer_logits(device, images, prompt_ids, answers)
            per_frame = per_frame + lwf.lwf_weight * distillation_loss(
                logits, reference, gen_mask, lwf.lwf_temperature
            )
        if lwf.ewc_weight > 0 and self.training:
            if self._ewc is None:
                self._ewc = EWCPenalty(lwf.ewc_state)  # a plain object: never saved
            per_frame = per_frame + lwf.ewc_weight * self._ewc(self)
        info = answer_metrics(logits, targets, gen_mask, gen_loss, lit_loss, families, self._bin_token_ids)
        if reduction == "none":
            full = torch.zeros(len(rendered), device=device, dtype=per_frame.dtype)
            full[torch.as_tensor(rows, device=device)] = per_frame
            info["loss"] = float(per_frame.mean().detach())
            return full, info
        loss = per_frame.mean()
        info["loss"] = float(loss.detach())
        return loss, info

    def _balance_weights(
        self,
        rendered: list[dict[str, Any]],
        rows: list[int],
        families: list[str],
        family: str,
        device: torch.device,
    ) -> Tensor:
        """Per-row loss weights that give each answer of ``family`` (detection, cause) equal total weight.

        Each ``family`` row is weighted ``seen / (n * seen[answer])`` with the answer counts of every such row
        trained on so far (this batch included) and ``n`` the family's answers (2 for yes / no); other rows
        get 1.
        """
        answers = [
            rendered[i][f]["answer"][0] if f == family else None for i, f in zip(rows, families, strict=True)
        ]
        counts = self._answer_counts.setdefault(family, Counter())
        counts.update(a for a in answers if a is not None)
        total = sum(counts.values())
        n = len(self.grammars[family].grammar.slots[0].options)
        weights = [1.0 if a is None else total / (n * counts[a]) for a in answers]
        return torch.as_tensor(weights, device=device)

    # ------------------------------------------------------------------------------------- inference

    def reset(self) -> None:
        """Clears the per-episode slow-system state (LeRobot calls it when envs reset)."""
        self._episodes: dict[int, EpisodeState] = {}
        self._fast_gripper: dict[int, float] = {}
        self.keyframe_memory: dict[int, Any] = {}  # env -> keyframe_slow_system.KeyframeMemory

    def episode_state(self, env_index: int) -> EpisodeState | None:
        """The slow system's memory of env ``env_index``'s episode (``None`` before its first attempt)."""
        return self._episodes.get(env_index)

    def set_slow_system(self, system: SlowSystem) -> None:
        """Replaces the slow system (e.g. one with the real experts)."""
        self.slow_system = system

    @torch.no_grad()
    def ask(
        self,
        family: str,
        text: str,
        images: list[tuple[str, Tensor]],
        temperature: float = 0.0,
        prompt_ids: list[int] | None = None,
    ) -> DecodeResult:
        """Answers one prompt of ``family`` about ``images`` (constrained, unless the config says not).

        ``temperature > 0`` samples the answer in the grammar (the "Fast x(n+1)" baseline) instead of
        taking the most likely one. ``prompt_ids``: the pre-processor's ids of ``text`` (else it is
        tokenized here: the slow system's prompts, rendered at decision time).
        """
        ids = prompt_ids if prompt_ids is not None else self.tokenizer.encode(text)
        session = self.backbone.start_session(images, ids)
        if self.config.ablations.constrained_decoding:
            if temperature > 0 and not hasattr(self, "_sampler"):
                self._sampler = torch.Generator().manual_seed(self.config.cofinetune.prompt_seed)
            return constrained_decode(
                session, self.grammars[family], temperature, getattr(self, "_sampler", None)
            )
        return free_decode(
            session, self.tokenizer, self.answer_grammars[family], self.config.ablations.max_new_tokens
        )

    @torch.no_grad()
    def predict_action_chunk(self, batch: dict[str, Any], **kwargs: Any) -> Tensor:
        """``(B, 1, 9)`` (or ``(B, 1, 10)`` with the gripper): one pose per observation."""
        return self.select_action(batch, **kwargs)[:, None]

    @torch.no_grad()
    def select_action(self, batch: dict[str, Any], **kwargs: Any) -> Tensor:
        """The next attempt's pose per env, normalized; NaN rows mean "stop" (see the module docstring)."""
        self.eval()
        front = batch[self.config.front_key]
        n = front.shape[0] if front.ndim == 4 else 1
        out = torch.zeros(n, self.config.action_dim, dtype=torch.float32, device=front.device)
        with self.inference_weights():
            for i in range(n):
                out[i] = torch.as_tensor(self._decide(batch, i), dtype=torch.float32, device=front.device)
        return out

    def _decide(self, batch: dict[str, Any], i: int) -> np.ndarray:
        """Env ``i``'s pose: the fast system on the first attempt, :meth:`SlowSystem.step` on later ones."""
        if self.config.with_gripper and keys.OBS_KEYFRAME_INDEX in batch:
            return self._decide_keyframe(batch, i)
        start = time.perf_counter()
        attempt = batch_int(batch.get(keys.OBS_ATTEMPT_INDEX), i, 0)
        self._check_attempt_budget(batch_int(batch.get(keys.OBS_ATTEMPT_MAX), i, 0))
        trace = self.slow_system.begin()
        if attempt <= 0 or i not in self._episodes:
            self._episodes[i] = EpisodeState()
        if attempt <= 0:
            pose, system = self.fast_pose(batch, i, trace), "fast"
        else:
            decision = self.slow_system.step(self.slow_observation(batch, i, attempt), self._episodes[i])
            trace.decision = decision.reason
            if decision.pose is None:
                pose, system = np.full(self.config.action_dim, np.nan), "stop"
            else:
                pose, system = self._with_gripper(decision.pose, i), self.slow_system.name
        if self.rollout_log is not None:
            self.rollout_log.record(batch, i, attempt, system, trace, pose, time.perf_counter() - start)
        return pose

    def _decide_keyframe(self, batch: dict[str, Any], i: int) -> np.ndarray:
        """Env ``i``'s next keyframe (:func:`lerobot_scvla.policy.keyframe_decisions.decide_keyframe`)."""
        return decide_keyframe(self, batch, i)

    def _check_attempt_budget(self, budget: int) -> None:
        corrections = self.config.slow.max_corrections
        if budget > 0 and corrections > budget - 1:
            raise ValueError(
                f"--policy.slow.max_corrections={corrections} asks for more corrections than the env allows "
                f"(attempt.max={budget}: at most {budget - 1}); lower it or raise --env.max_attempts."
            )

    def fast_pose(self, batch: dict[str, Any], i: int, trace: SlowTrace, spent: int = 0) -> np.ndarray:
        """The fast system: the pose prompt about the front image, answered greedily."""
        text, ids = self._fast_prompt(batch, i, spent)
        images = self.family_images(batch, prompts.FAST, i) or []
        result = self.ask(prompts.FAST, text, images, prompt_ids=ids)
        trace.prompts[prompts.FAST] = text
        trace.answers[prompts.FAST] = result.text
        trace.decision = "fast pose"
        pose = pose_from_answer(result, self.config.action_dim)
        if self.config.with_gripper:
            self._fast_gripper[i] = float(pose[-1])
        return pose

    def _with_gripper(self, pose: np.ndarray, i: int) -> np.ndarray:
        """A slow system's 9-float pose with the gripper state of env ``i``'s fast answer (7-DoF action)."""
        if not self.config.with_gripper or len(pose) == self.config.action_dim:
            return pose
        return np.append(pose, self._fast_gripper.get(i, 1.0))

    def _fast_prompt(self, batch: dict[str, Any], i: int, spent: int = 0) -> tuple[str, list[int] | None]:
        """Env ``i``'s fast prompt and the pre-processor's ids of it (``None`` where it has none).

        A prompt that names the keyframe step names the plan's: the env's index less the keyframes ``spent``
        by this episode's corrections.
        """
        rendered, task = batch.get(PROMPTS), batch.get("task")
        task = task[i] if isinstance(task, list) else str(task)
        if rendered is not None and prompts.FAST in rendered[i]:
            self.check_tokenized(batch)
            entry = rendered[i][prompts.FAST]
            if entry.get("step") is not None and spent > 0:
                return prompts.render_fast_prompt(task, max(int(entry["step"]) - spent, 0)), None
            ids = entry.get(PROMPT_IDS)
            return entry["text"], (list(ids) if ids is not None else None)
        return prompts.render_fast_prompt(task), None

    def slow_observation(self, batch: dict[str, Any], i: int, attempt: int = 0) -> SlowObservation:
        """What the slow system and its experts see of env ``i`` (images, depth, camera, executed pose)."""
        obs = observation_from_batch(self.config, batch, i, attempt)
        if obs.depth is not None and not self._warned_depth and np.nanmedian(obs.depth) > 50.0:
            self._warned_depth = True
            logging.warning(
                "Depth looks like millimetres (median %.0f) but --policy.experts.depth_unit=%s: load "
                "datasets with --dataset.depth_output_unit=m or set --policy.experts.depth_unit=mm.",
                float(np.nanmedian(obs.depth)),
                self.config.experts.depth_unit,
            )
        return obs


def _assets_dir(
    pretrained_name_or_path: str | Path, config: PreTrainedConfig, hub: dict[str, Any]
) -> Path | None:
    """The folder with the backbone's asset files: the checkpoint folder, or their Hub download folder."""
    if Path(pretrained_name_or_path).is_dir():
        return Path(pretrained_name_or_path)
    files = asset_files(getattr(config, "backbone", ""))
    if not files:
        return None
    from huggingface_hub import hf_hub_download

    paths = [
        hf_hub_download(
            repo_id=str(pretrained_name_or_path),
            filename=f,
            **{k: v for k, v in hub.items() if v is not None},
        )
        for f in files
    ]
    return Path(paths[0]).parent
