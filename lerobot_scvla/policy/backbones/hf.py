"""Any Hugging Face image-text-to-text model as SC-VLA's backbone (``--policy.backbone=<id or folder>``).

The model loads with ``AutoModelForImageTextToText`` and ``AutoProcessor`` from ``config.backbone`` (a Hub id,
found in the local Hugging Face cache when offline, or a local folder), its base frozen, with LoRA adapters
from ``peft`` on the language model's linear layers (:attr:`AdaptersConfig.targets`, rank / alpha /
dropout from ``lora_rank`` / ``lora_alpha`` / ``lora_dropout``) and, only where asked, whole modules trained
beside them (:attr:`HFBackboneConfig.trainable_modules`, e.g. the multimodal projector). No new head or token
is needed: the answer grammars compile to the model's own tokenizer
(:class:`~lerobot_scvla.policy.backbones.hf_tokens.HFTokenizer`), whose numbers may split into several tokens.

A prompt is written in one of two formats (``hf_tokens.PROMPT_FORMATS``, recorded in
:data:`HF_BACKBONE_FILE`):

* ``chat_template`` (a model with a chat template, or ``--policy.hf.chat_template``): the model's own chat,
  one user turn with the images (captioned when there are several) and the prompt text, rendered with the
  generation prompt; the answer ends with the chat's end-of-turn token (``hf_tokens.end_of_turn_id``).
* ``processor`` (a model without a chat template, e.g. PaliGemma's checkpoints): the processor's own prompt
  format, the processor's image token once per image before the prompt text (with one line naming the
  images in order when there are several); the processor builds the prefix from it (PaliGemma: the image
  tokens expanded, then ``bos``, the text and a newline), and the answer ends with the tokenizer's end token.

Either way the processor processes the text (image placeholders expanded, pixels resized and normalized
its way), and the answer tokens follow the prompt.

Reload route (the one documented in ``docs/backbones.md``): **the policy owns its adapters**. The policy's
``model.safetensors`` holds every tensor that is not a frozen base weight (the LoRA adapters, modules trained
in full, the EMA); ``config.json`` names the base (``backbone``: the Hub id, or the local folder made
absolute) and ``scvla_hf_backbone.json`` records what must match when it loads again (architecture,
tokenizer fingerprint, adapter layout). ``--policy.path=<checkpoint>`` alone rebuilds the base from that
name, offline when it is a local folder or in the Hugging Face cache, and puts the trained tensors back.
"""

from __future__ import annotations

import json
import logging
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, override

import torch
from torch import nn

from lerobot_scvla.policy.backbones.base import ImageList, VLMBackbone
from lerobot_scvla.policy.backbones.hf_loading import load_hf_parts, resolve_dtype
from lerobot_scvla.policy.backbones.hf_tokens import (
    PROCESSOR_FORMAT,
    PROMPT_SENTINEL,
    choose_prompt_format,
    make_hf_tokenizer,
    processor_image_token,
)
from lerobot_scvla.policy.text import prompts

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

HF_BACKBONE_FILE = "scvla_hf_backbone.json"
HF_BACKBONE_FORMAT = "scvla-hf-backbone"
HF_BACKBONE_VERSION = 1

ALL_LINEAR = "all-linear"
"""``hf_lora_targets`` entry: every linear layer of the language model."""


IMAGE_NAMES: dict[str, str] = {
    prompts.FRONT_IMAGE: "before the attempt",
    prompts.END_STATE_IMAGE: "after the attempt",
}
"""What each image of a prompt shows, by role (named only when a prompt has several images)."""
IMAGE_CAPTIONS: dict[str, str] = {role: f"Image {name}:" for role, name in IMAGE_NAMES.items()}
"""Chat format: text before each image of a prompt with several images (a single image goes uncaptioned)."""

# Parameter-name fragments that classify a base weight as vision tower / projector (for the counts only).
_PROJECTOR_PARTS = ("multi_modal_projector", "connector", "mm_projector", "merger", "aligner", "mlp1")
_VISION_PARTS = ("vision_tower", "vision_model", "visual", "vision_encoder", "image_encoder", "vision")
# Token-type values of appended answer tokens, per model type (PaliGemma: 1 = the causal suffix).
_ANSWER_TOKEN_TYPE = {"paligemma": 1}
_REGEX_CHARS = set("*+?[]()|^$\\")


# ---------------------------------------------------------------------------------------------- sessions


class _HFSession:
    """A Hugging Face model's KV cache primed with a processed prompt (batch of one)."""

    def __init__(self, backbone: HFBackbone, inputs: dict[str, torch.Tensor]):
        self._backbone = backbone
        out = backbone.model(**inputs, use_cache=True, logits_to_keep=1)
        self.cache = out.past_key_values
        self.length = int(inputs["input_ids"].shape[1])
        self.logits = out.logits[0, -1]

    def feed(self, ids: Sequence[int]) -> torch.Tensor:
        ids_t = torch.as_tensor([list(ids)], dtype=torch.long, device=self._backbone.device)
        out = self._backbone.model(
            input_ids=ids_t, past_key_values=self.cache, use_cache=True, logits_to_keep=1
        )
        self.cache = out.past_key_values
        self.length += len(ids)
        self.logits = out.logits[0, -1]
        return self.logits


# ---------------------------------------------------------------------------------------------- backbone


def _matches(module_name: str, entry: str) -> bool:
    if module_name == entry or module_name.endswith("." + entry):
        return True
    return bool(set(entry) & _REGEX_CHARS) and re.fullmatch(entry, module_name) is not None


class HFBackbone(VLMBackbone):
    """A Hugging Face image-text-to-text model with LoRA adapters; see the module docstring.

    Args:
        config: the policy config (``backbone`` names the model; ``hf_*``, ``lora_*``, ``torch_dtype``).
        assets_dir: a checkpoint folder whose :data:`HF_BACKBONE_FILE` the loaded base must match.

    Raises:
        ValueError: if the model cannot be loaded, has neither a chat template nor an image token, the
            adapters match no layer, or the base differs from the one a checkpoint was trained on.
    """

    default_finetune_mode = "adapters"

    def __init__(self, config: SCVLAConfig, assets_dir: Path | None = None):
        super().__init__()
        self.name = config.backbone
        self.dtype = resolve_dtype(config.hf.torch_dtype, config.device)
        model, processor = load_hf_parts(
            self.name, self.dtype, config.hf.trust_remote_code, config.hf.revision or None
        )
        self.model = model
        self.processor = processor
        self.model_type = str(getattr(model.config, "model_type", type(model).__name__))
        self.chat_template = config.hf.chat_template or None
        self.image_token = processor_image_token(processor)
        self.prompt_format = choose_prompt_format(processor, self.chat_template, self.name, self.model_type)
        self._answer_token_type = _ANSWER_TOKEN_TYPE.get(self.model_type, 0)
        self._templates: dict[tuple[str, ...], tuple[str, str]] = {}
        for p in self.model.parameters():
            p.requires_grad_(False)
        out_emb = self.model.get_output_embeddings()
        logit_width = out_emb.weight.shape[0] if out_emb is not None else len(processor.tokenizer)
        self.tokenizer = make_hf_tokenizer(processor, self.chat_template, self.prompt_format, logit_width)
        self.lora_modules: list[str] = []
        if config.adapters.rank > 0:
            self.lora_modules = self._inject_lora(config)
        self.trainable_modules = self._find_modules(config.hf.trainable_modules)
        if config.adapters.finetune_mode in ("auto", "adapters") and not (
            self.lora_modules or self.trainable_modules
        ):
            raise ValueError(
                "An HF backbone's base is frozen: give it adapters (--policy.adapters.rank > 0) or modules "
                "to train (--policy.hf.trainable_modules), or train it all with "
                "--policy.adapters.finetune_mode=full."
            )
        if config.hf.gradient_checkpointing:
            self.model.gradient_checkpointing_enable(gradient_checkpointing_kwargs={"use_reentrant": False})
        if assets_dir is not None and (Path(assets_dir) / HF_BACKBONE_FILE).is_file():
            self._check_against(Path(assets_dir) / HF_BACKBONE_FILE)

    @property
    def device(self) -> torch.device:
        """Where the weights are."""
        return next(self.model.parameters()).device

    # ------------------------------------------------------------------------------------- adapters

    def _language_model_prefix(self) -> str | None:
        try:
            decoder = self.model.get_decoder()
        except (AttributeError, ValueError, NotImplementedError):
            return None
        for name, module in self.model.named_modules():
            if module is decoder:
                return name
        return None

    @staticmethod
    def _in_language_model(name: str, prefix: str | None) -> bool:
        """Whether module ``name`` is part of the language model (found by ``get_decoder``, else by name)."""
        if prefix is not None:
            return not prefix or name.startswith(prefix + ".")
        parts = name.split(".")
        return not any(p in name for p in _PROJECTOR_PARTS) and not any(p in parts for p in _VISION_PARTS)

    def _inject_lora(self, config: SCVLAConfig) -> list[str]:
        from peft import LoraConfig, inject_adapter_in_model

        prefix = self._language_model_prefix()
        linear = [(n, m) for n, m in self.model.named_modules() if isinstance(m, nn.Linear)]
        out_emb = self.model.get_output_embeddings()
        targets: list[str] = []
        for name, module in linear:
            if module is out_emb:
                continue
            in_lm = self._in_language_model(name, prefix)
            for entry in config.adapters.targets:
                if set(entry) & _REGEX_CHARS or "." in entry:
                    hit = _matches(name, entry)  # a qualified name or a regex: anywhere in the model
                elif entry == ALL_LINEAR:
                    hit = in_lm
                else:
                    hit = in_lm and name.rsplit(".", 1)[-1] == entry
                if hit:
                    targets.append(name)
                    break
        if not targets:
            where = f"under {prefix!r}" if prefix is not None else "(found by name: no get_decoder())"
            lm_linear = [n for n, _ in linear if self._in_language_model(n, prefix)]
            raise ValueError(
                f"--policy.adapters.targets={list(config.adapters.targets)} match no linear layer of the "
                f"{self.model_type} language model {where}; its linear layers are named "
                f"{sorted({n.rsplit('.', 1)[-1] for n in lm_linear})[:16]}."
            )
        lora = LoraConfig(
            r=config.adapters.rank,
            lora_alpha=config.adapters.alpha,
            lora_dropout=config.adapters.dropout,
            target_modules=targets,
            bias="none",
        )
        inject_adapter_in_model(lora, self.model)
        for name, param in self.model.named_parameters():
            if "lora_" in name:
                param.data = param.data.float()  # adapters train in float32 over a bf16 / fp16 base
        return targets

    def _find_modules(self, entries: Sequence[str]) -> list[str]:
        names = [n for n, _ in self.model.named_modules() if n]
        found: list[str] = []
        for entry in entries:
            hits = [n for n in names if _matches(n, entry)]
            if not hits:
                raise ValueError(
                    f"--policy.hf.trainable_modules entry {entry!r} matches no module of {self.name!r}; "
                    f"top-level modules: {sorted({n.split('.')[0] for n in names})}, e.g. "
                    f"{[n for n in names if n.count('.') == 1][:12]}."
                )
            # Keep the outermost matches only.
            found.extend(h for h in hits if not any(h.startswith(o + ".") for o in hits if o != h))
        return sorted(set(found))

    def _is_trained_module(self, param_name: str) -> bool:
        return any(param_name.startswith(m + ".") for m in self.trainable_modules)

    # ----------------------------------------------------------------------------------------- inputs

    def _template(self, roles: tuple[str, ...]) -> tuple[str, str]:
        """The text before and after the prompt text, for a prompt with images of ``roles``.

        In the chat format, the chat template's rendering of one user turn (with the generation prompt); in
        the processor format, the image token once per image (and, for several images, a line naming them in
        order), nothing after: the processor adds what its model expects (PaliGemma: ``bos`` after the image
        tokens, a newline at the end).
        """
        if roles not in self._templates and self.prompt_format == PROCESSOR_FORMAT:
            before = str(self.image_token) * len(roles)
            if len(roles) > 1:
                names = ", ".join(IMAGE_NAMES.get(role, role) for role in roles)
                before += f"Images in order: {names}. "
            self._templates[roles] = (before, "")
        if roles not in self._templates:
            content: list[dict[str, str]] = []
            for role in roles:
                if len(roles) > 1:
                    content.append({"type": "text", "text": IMAGE_CAPTIONS.get(role, f"{role}:")})
                content.append({"type": "image"})
            content.append({"type": "text", "text": PROMPT_SENTINEL})
            messages = [{"role": "user", "content": content}]
            text = self.processor.apply_chat_template(
                messages, add_generation_prompt=True, tokenize=False, chat_template=self.chat_template
            )
            if text.count(PROMPT_SENTINEL) != 1:
                raise ValueError(f"The chat template of {self.name!r} does not render the user's text once.")
            before, after = text.split(PROMPT_SENTINEL)
            self._templates[roles] = (before, after)
        return self._templates[roles]

    def process_inputs(
        self, images: Sequence[ImageList], prompt_ids: Sequence[Sequence[int]]
    ) -> tuple[list[list[int]], dict[str, list[list[int]]], dict[str, torch.Tensor]]:
        """Runs the processor on whole prompts.

        Returns:
            ``(ids, aligned, extras)``: per prompt its token ids (no padding), per token-aligned field
            (``token_type_ids`` ...) its values, and the image tensors (``pixel_values`` ...) for the batch.
        """
        counts = {len(sample) for sample in images}
        if 0 in counts and len(counts) > 1:
            raise ValueError("An HF backbone batch mixes prompts with and without images.")
        texts = []
        for sample, ids in zip(images, prompt_ids, strict=True):
            before, after = self._template(tuple(role for role, _ in sample))
            texts.append(before + self.tokenizer.decode(ids, skip_special=False) + after)
        pics = [[to_uint8(img) for _, img in sample] for sample in images]
        # A chat template writes its own special tokens; the processor format keeps the processor's defaults.
        special = {} if self.prompt_format == PROCESSOR_FORMAT else {"add_special_tokens": False}
        enc = self.processor(
            text=texts, images=pics if 0 not in counts else None, return_tensors="pt", padding=True, **special
        )
        mask = enc["attention_mask"].bool()
        ids_out = [enc["input_ids"][i][mask[i]].tolist() for i in range(len(texts))]
        aligned: dict[str, list[list[int]]] = {}
        extras: dict[str, torch.Tensor] = {}
        for key, value in enc.items():
            if key in ("input_ids", "attention_mask", "labels") or not isinstance(value, torch.Tensor):
                continue
            if key.endswith("token_type_ids"):
                aligned[key] = [value[i][mask[i]].tolist() for i in range(len(texts))]
            else:
                value = value.to(self.device)
                extras[key] = value.to(self.dtype) if value.is_floating_point() else value
        return ids_out, aligned, extras

    # ---------------------------------------------------------------------------------------- interface

    @override
    def answer_logits(
        self,
        images: Sequence[ImageList],
        prompt_ids: Sequence[Sequence[int]],
        answer_ids: Sequence[Sequence[int]],
    ) -> torch.Tensor:
        ids, aligned, extras = self.process_inputs(images, prompt_ids)
        # Left padding: every answer ends at the last position, so the logits of the last `width`
        # positions hold every answer (logits_to_keep works for every causal LM head).
        rows = [p + list(a)[:-1] for p, a in zip(ids, answer_ids, strict=True)]
        length = max(len(r) for r in rows)
        width = max(len(a) for a in answer_ids)
        pad = self.tokenizer.pad_id
        input_ids = torch.full((len(rows), length), pad, dtype=torch.long)
        attention = torch.zeros(len(rows), length, dtype=torch.long)
        fields = {k: torch.zeros(len(rows), length, dtype=torch.long) for k in aligned}
        for i, row in enumerate(rows):
            n = len(row)
            input_ids[i, length - n :] = torch.as_tensor(row)
            attention[i, length - n :] = 1
            for key, values in aligned.items():
                fill = self._answer_token_type if key == "token_type_ids" else 0
                full = values[i] + [fill] * (n - len(values[i]))
                fields[key][i, length - n :] = torch.as_tensor(full)
        device = self.device
        out = self.model(
            input_ids=input_ids.to(device),
            attention_mask=attention.to(device),
            **{k: v.to(device) for k, v in fields.items()},
            **extras,
            use_cache=False,
            logits_to_keep=width,
        )
        logits = out.logits
        index = torch.full((len(rows), width), width - 1, dtype=torch.long, device=logits.device)
        for i, ans in enumerate(answer_ids):
            index[i, : len(ans)] = torch.arange(width - len(ans), width, device=logits.device)
        return logits.gather(1, index[..., None].expand(-1, -1, logits.shape[-1]))

    @override
    def start_session(self, images: ImageList, prompt_ids: Sequence[int]) -> _HFSession:
        ids, aligned, extras = self.process_inputs([images], [prompt_ids])
        device = self.device
        inputs = {"input_ids": torch.as_tensor(ids, dtype=torch.long, device=device)}
        inputs["attention_mask"] = torch.ones_like(inputs["input_ids"])
        inputs.update({k: torch.as_tensor(v, dtype=torch.long, device=device) for k, v in aligned.items()})
        inputs.update(extras)
        return _HFSession(self, inputs)

    @override
    def parameter_groups(self) -> dict[str, list[nn.Parameter]]:
        groups: dict[str, list[nn.Parameter]] = {
            "vision": [],
            "projector": [],
            "language_model": [],
            "adapters": [],
        }
        for name, param in self.model.named_parameters():
            if "lora_" in name or self._is_trained_module(name):
                groups["adapters"].append(param)
            elif any(part in name for part in _PROJECTOR_PARTS):
                groups["projector"].append(param)
            elif any(part in name.split(".") for part in _VISION_PARTS):
                groups["vision"].append(param)
            else:
                groups["language_model"].append(param)
        return groups

    def base_state_keys(self, frozen_only: bool = False) -> set[str]:
        """Keys (relative to this module) of tensors rebuilt from the pretrained base when the policy loads.

        Args:
            frozen_only: only those not trained now (what a checkpoint leaves out).
        """
        trainable = {n for n, p in self.model.named_parameters(remove_duplicate=False) if p.requires_grad}
        keys = set()
        for key in self.model.state_dict():
            if "lora_" in key:
                continue
            if frozen_only and key in trainable:
                continue
            keys.add(f"model.{key}")
        return keys

    def describe(self) -> dict[str, Any]:
        """What a checkpoint records of this backbone (:data:`HF_BACKBONE_FILE`)."""
        return {
            "format": HF_BACKBONE_FORMAT,
            "version": HF_BACKBONE_VERSION,
            "base": self.name,
            "model_type": self.model_type,
            "architectures": list(
                getattr(self.model.config, "architectures", None) or [type(self.model).__name__]
            ),
            "tokenizer_fingerprint": self.tokenizer.fingerprint,
            "vocab_size": self.tokenizer.vocab_size,
            "eos_id": self.tokenizer.eos_id,
            "prompt_format": self.prompt_format,
            "lora_modules": self.lora_modules,
            "trainable_modules": self.trainable_modules,
        }

    def _check_against(self, path: Path) -> None:
        saved = json.loads(path.read_text(encoding="utf-8"))
        if saved.get("format") != HF_BACKBONE_FORMAT:
            raise ValueError(f"{path} is not an SC-VLA HF backbone file.")
        now = self.describe()
        problems = [
            f"{key}: checkpoint {saved.get(key)!r}, base now {now[key]!r}"
            for key in ("model_type", "tokenizer_fingerprint", "lora_modules", "trainable_modules")
            if saved.get(key) != now[key]
        ]
        if problems:
            raise ValueError(
                f"The checkpoint was trained on a different base than {self.name!r} gives now "
                f"({'; '.join(problems)}). Point --policy.backbone at the base it was trained on."
            )
        if saved.get("prompt_format", now["prompt_format"]) != now["prompt_format"]:
            logging.warning(
                "The checkpoint %s was trained with the %r prompt format, %r uses %r now "
                "(--policy.hf.chat_template or the base's chat template changed).",
                path.parent,
                saved["prompt_format"],
                self.name,
                now["prompt_format"],
            )

    @override
    def save_assets(self, directory: Path) -> None:
        path = Path(directory) / HF_BACKBONE_FILE
        path.write_text(json.dumps(self.describe(), indent=1), encoding="utf-8")


def to_uint8(image: torch.Tensor) -> torch.Tensor:
    """A ``(3, H, W)`` image in [0, 1] as uint8 (every image processor takes it without rescaling doubts)."""
    return (image.detach().float().clamp(0, 1) * 255).round().to(torch.uint8).cpu()
