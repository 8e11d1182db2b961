"""Any Hugging Face image-text-to-text model as SC-VLA's backbone (``--policy.backbone=<id or folder>``).

The model loads with ``AutoModelForImageTextToText`` and ``AutoProcessor`` from ``config.backbone`` (a Hub id,
found in the local Hugging Face cache when offline, or a local folder), its base frozen, with LoRA adapters
from ``peft`` on the language model's linear layers (:attr:`SCVLAConfig.hf_lora_targets`, rank / alpha /
dropout from ``lora_rank`` / ``lora_alpha`` / ``lora_dropout``) and, only where asked, whole modules trained
beside them (:attr:`SCVLAConfig.hf_trainable_modules`, e.g. the multimodal projector). No new head or token
is needed: the answer grammars compile to the model's own tokenizer (:class:`HFTokenizer`), whose numbers may
split into several tokens.

A prompt is written in one of two formats (:data:`PROMPT_FORMATS`, recorded in :data:`HF_BACKBONE_FILE`):

* ``chat_template`` (a model with a chat template, or ``--policy.hf_chat_template``): the model's own chat,
  one user turn with the images (captioned when there are several) and the prompt text, rendered with the
  generation prompt; the answer ends with the chat's end-of-turn token (:func:`end_of_turn_id`).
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

import hashlib
import json
import logging
import re
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, override

import torch
from torch import nn

from lerobot_scvla import prompts
from lerobot_scvla.policy.backbones.base import ImageList, VLMBackbone
from lerobot_scvla.policy.configuration_scvla import TORCH_DTYPES

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

HF_BACKBONE_FILE = "scvla_hf_backbone.json"
HF_BACKBONE_FORMAT = "scvla-hf-backbone"
HF_BACKBONE_VERSION = 1

ALL_LINEAR = "all-linear"
"""``hf_lora_targets`` entry: every linear layer of the language model."""

CHAT_TEMPLATE_FORMAT = "chat_template"
"""Prompt format: one user turn rendered by the chat template (the model's or ``hf_chat_template``)."""
PROCESSOR_FORMAT = "processor"
"""Prompt format without a chat template: image tokens, then the text; the processor does the rest."""
PROMPT_FORMATS: tuple[str, ...] = (CHAT_TEMPLATE_FORMAT, PROCESSOR_FORMAT)

IMAGE_NAMES: dict[str, str] = {
    prompts.FRONT_IMAGE: "before the attempt",
    prompts.END_STATE_IMAGE: "after the attempt",
}
"""What each image of a prompt shows, by role (named only when a prompt has several images)."""
IMAGE_CAPTIONS: dict[str, str] = {role: f"Image {name}:" for role, name in IMAGE_NAMES.items()}
"""Chat format: text before each image of a prompt with several images (a single image goes uncaptioned)."""

_SENTINEL = "<<<SCVLA_PROMPT_TEXT>>>"
# Parameter-name fragments that classify a base weight as vision tower / projector (for the counts only).
_PROJECTOR_PARTS = ("multi_modal_projector", "connector", "mm_projector", "merger", "aligner", "mlp1")
_VISION_PARTS = ("vision_tower", "vision_model", "visual", "vision_encoder", "image_encoder", "vision")
# Token-type values of appended answer tokens, per model type (PaliGemma: 1 = the causal suffix).
_ANSWER_TOKEN_TYPE = {"paligemma": 1}
_REGEX_CHARS = set("*+?[]()|^$\\")


# ----------------------------------------------------------------------------------------------- loading


class ModelNotFoundError(ValueError):
    """``--policy.backbone`` names no loadable model (not a folder, not a Hub id in reach)."""


def resolve_dtype(name: str, device: str | None) -> torch.dtype:
    """The base weights' dtype for ``--policy.torch_dtype`` on ``device``.

    ``auto``: ``bfloat16`` on a CUDA GPU that supports it, ``float16`` on an older CUDA GPU, ``float32``
    elsewhere (CPU, MPS).

    Raises:
        ValueError: for a name outside :data:`TORCH_DTYPES`.
    """
    if name not in TORCH_DTYPES:
        raise ValueError(f"torch_dtype={name!r} is not one of {', '.join(TORCH_DTYPES)}.")
    if name != "auto":
        return getattr(torch, name)
    if device and str(device).startswith("cuda") and torch.cuda.is_available():
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else torch.float16
    return torch.float32


def _looks_like_path(name: str) -> bool:
    return name.startswith(("/", "./", "../", "~")) or name.count("/") > 1 or Path(name).expanduser().exists()


def resolve_model_name(name: str) -> str:
    """A local folder made absolute (so a checkpoint's ``config.json`` finds it again), or the Hub id.

    Raises:
        ValueError: for a path that is not a folder.
    """
    path = Path(name).expanduser()
    if path.is_dir():
        return str(path.resolve())
    if _looks_like_path(name):
        raise ModelNotFoundError(
            f"--policy.backbone={name!r} looks like a local path but is not a folder (a model folder holds "
            "config.json, the weights and the processor files written by save_pretrained)."
        )
    return name


def load_hf_parts(
    name: str,
    dtype: torch.dtype,
    trust_remote_code: bool = False,
    revision: str | None = None,
) -> tuple[nn.Module, Any]:
    """Loads ``(model, processor)`` of an image-text-to-text model, with clear errors.

    Args:
        name: a Hub id or a local folder.
        dtype: the weights' dtype.
        trust_remote_code: let ``transformers`` run code shipped with the model (only when asked).
        revision: a Hub revision (branch, tag or commit), ``None`` for the default.

    Raises:
        ModelNotFoundError: if the model cannot be found.
        ValueError: if it is not an image-text-to-text model or has no processor with an image processor.
    """
    from transformers import AutoConfig, AutoModelForImageTextToText, AutoProcessor

    hub = {"trust_remote_code": trust_remote_code, **({"revision": revision} if revision else {})}
    try:
        model_config = AutoConfig.from_pretrained(name, **hub)
    except (OSError, ValueError) as err:
        raise ModelNotFoundError(
            f"--policy.backbone={name!r} is neither a registered backbone nor a loadable Hugging Face model "
            f"(a Hub id in the local cache when offline, or a folder written by save_pretrained): {err}"
        ) from err
    model_type = getattr(model_config, "model_type", "?")
    try:
        processor = AutoProcessor.from_pretrained(name, **hub)
    except (OSError, ValueError, TypeError) as err:
        raise ValueError(
            f"{name!r} ({model_type}) has no processor that AutoProcessor can load "
            f"(processor_config.json / preprocessor_config.json and the tokenizer files): {err}"
        ) from err
    if getattr(processor, "image_processor", None) is None or getattr(processor, "tokenizer", None) is None:
        raise ValueError(
            f"{name!r} ({model_type}): AutoProcessor gave a {type(processor).__name__}, not a processor with "
            "an image processor and a tokenizer; SC-VLA needs an image-text-to-text model's processor."
        )
    try:
        model = AutoModelForImageTextToText.from_pretrained(name, dtype=dtype, **hub)
    except ValueError as err:
        raise ValueError(
            f"{name!r} is a {model_type!r} model, which AutoModelForImageTextToText cannot load: SC-VLA "
            f"needs an image-text-to-text model (e.g. SmolVLM, Idefics3, Qwen2-VL, PaliGemma). {err}"
        ) from err
    return model, processor


# --------------------------------------------------------------------------------------------- tokenizer


class HFTokenizer:
    """A Hugging Face tokenizer behind the :class:`~lerobot_scvla.policy.decoding.TextTokenizer` protocol.

    Args:
        tokenizer: the processor's tokenizer.
        eos_id: the token that ends an answer (the chat's end of turn).
        vocab_size: the model's logit width (at least ``len(tokenizer)``).
    """

    def __init__(self, tokenizer: Any, eos_id: int, vocab_size: int):
        self.hf = tokenizer
        self.eos_id = int(eos_id)
        self.vocab_size = max(int(vocab_size), len(tokenizer))
        pad = tokenizer.pad_token_id
        self.pad_id = int(pad if pad is not None else self.eos_id)

    def encode(self, text: str) -> list[int]:
        """Token ids of ``text`` without special tokens."""
        return list(self.hf.encode(text, add_special_tokens=False))

    def decode(self, ids: Sequence[int], skip_special: bool = True) -> str:
        """Text of ``ids`` (no clean-up of spaces, so that it re-encodes to the same text)."""
        return self.hf.decode(
            [int(i) for i in ids], skip_special_tokens=skip_special, clean_up_tokenization_spaces=False
        )

    @property
    def fingerprint(self) -> str:
        """SHA-256 of the vocabulary (token -> id), special tokens included."""
        vocab = sorted(self.hf.get_vocab().items(), key=lambda kv: kv[1])
        return hashlib.sha256(json.dumps(vocab, ensure_ascii=True).encode("utf-8")).hexdigest()

    def __repr__(self) -> str:
        return f"HFTokenizer({type(self.hf).__name__}, vocab_size={self.vocab_size}, eos_id={self.eos_id})"


def has_chat_template(processor: Any) -> bool:
    """Whether the processor (or its tokenizer) carries a chat template."""
    tokenizer = getattr(processor, "tokenizer", None)
    return bool(getattr(processor, "chat_template", None) or getattr(tokenizer, "chat_template", None))


def processor_image_token(processor: Any) -> str | None:
    """The image placeholder the processor expands (``processor.image_token``, else the tokenizer's)."""
    for owner in (processor, getattr(processor, "tokenizer", None)):
        token = getattr(owner, "image_token", None)
        if isinstance(token, str) and token:
            return token
    return None


def end_of_turn_id(processor: Any, chat_template: str | None, use_chat_template: bool = True) -> int:
    """The token that closes an assistant turn in the chat template (else the tokenizer's end token).

    Args:
        processor: the model's processor.
        chat_template: a template overriding the processor's (``None``: the processor's own).
        use_chat_template: ``False`` in the processor prompt format: the tokenizer's end token.

    Raises:
        ValueError: if neither exists.
    """
    tok = processor.tokenizer
    if not use_chat_template:
        if tok.eos_token_id is None:
            raise ValueError("The tokenizer has no end token to close an answer with.")
        return int(tok.eos_token_id)
    messages = [
        {"role": "user", "content": [{"type": "text", "text": "x"}]},
        {"role": "assistant", "content": [{"type": "text", "text": _SENTINEL}]},
    ]
    try:
        text = processor.apply_chat_template(messages, tokenize=False, chat_template=chat_template)
        tail = text.split(_SENTINEL, 1)[1]
        ids = tok.encode(tail, add_special_tokens=False)
        special = set(tok.all_special_ids) | {
            i for i, t in getattr(tok, "added_tokens_decoder", {}).items() if getattr(t, "special", False)
        }
        if ids and ids[0] in special:
            return int(ids[0])
    except Exception as err:  # noqa: BLE001  (a template without an assistant turn falls back below)
        logging.debug("No end-of-turn token from the chat template: %s", err)
    if tok.eos_token_id is None:
        raise ValueError("The tokenizer has no end token and the chat template no end-of-turn token.")
    return int(tok.eos_token_id)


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
        self.dtype = resolve_dtype(config.torch_dtype, config.device)
        model, processor = load_hf_parts(
            self.name, self.dtype, config.trust_remote_code, config.hf_revision or None
        )
        self.model = model
        self.processor = processor
        self.model_type = str(getattr(model.config, "model_type", type(model).__name__))
        self.chat_template = config.hf_chat_template or None
        self.image_token = processor_image_token(processor)
        self.prompt_format = self._choose_prompt_format()
        self._answer_token_type = _ANSWER_TOKEN_TYPE.get(self.model_type, 0)
        self._templates: dict[tuple[str, ...], tuple[str, str]] = {}
        for p in self.model.parameters():
            p.requires_grad_(False)
        out_emb = self.model.get_output_embeddings()
        logit_width = out_emb.weight.shape[0] if out_emb is not None else len(processor.tokenizer)
        eos_id = end_of_turn_id(processor, self.chat_template, self.prompt_format == CHAT_TEMPLATE_FORMAT)
        self.tokenizer = HFTokenizer(processor.tokenizer, eos_id, logit_width)
        self.lora_modules: list[str] = []
        if config.lora_rank > 0:
            self.lora_modules = self._inject_lora(config)
        self.trainable_modules = self._find_modules(config.hf_trainable_modules)
        if config.finetune_mode in ("auto", "adapters") and not (self.lora_modules or self.trainable_modules):
            raise ValueError(
                "An HF backbone's base is frozen: give it adapters (--policy.lora_rank > 0) or modules to "
                "train (--policy.hf_trainable_modules), or train it all with --policy.finetune_mode=full."
            )
        if config.hf_gradient_checkpointing:
            self.model.gradient_checkpointing_enable(gradient_checkpointing_kwargs={"use_reentrant": False})
        if assets_dir is not None and (Path(assets_dir) / HF_BACKBONE_FILE).is_file():
            self._check_against(Path(assets_dir) / HF_BACKBONE_FILE)

    @property
    def device(self) -> torch.device:
        """Where the weights are."""
        return next(self.model.parameters()).device

    def _choose_prompt_format(self) -> str:
        """The chat template (``hf_chat_template``, else the model's), else the processor's own format.

        Raises:
            ValueError: if the processor has neither a chat template nor an image token.
        """
        if self.chat_template is not None:
            fmt, why = CHAT_TEMPLATE_FORMAT, "the chat template of --policy.hf_chat_template"
        elif has_chat_template(self.processor):
            fmt, why = CHAT_TEMPLATE_FORMAT, "the model's chat template"
        elif self.image_token is not None:
            fmt = PROCESSOR_FORMAT
            why = (
                f"no chat template: {type(self.processor).__name__}'s own format, "
                f"{self.image_token!r} once per image before the prompt text"
            )
        else:
            raise ValueError(
                f"{self.name!r} ({self.model_type}) has neither a chat template nor an image token in its "
                f"processor ({type(self.processor).__name__}), so SC-VLA cannot place its images and prompt; "
                "pass a chat template with --policy.hf_chat_template='<jinja template>' (docs/backbones.md)."
            )
        logging.info("HF backbone %r (%s): prompt format %r (%s).", self.name, self.model_type, fmt, why)
        return fmt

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
            for entry in config.hf_lora_targets:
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
                f"--policy.hf_lora_targets={list(config.hf_lora_targets)} match no linear layer of the "
                f"{self.model_type} language model {where}; its linear layers are named "
                f"{sorted({n.rsplit('.', 1)[-1] for n in lm_linear})[:16]}."
            )
        lora = LoraConfig(
            r=config.lora_rank,
            lora_alpha=config.lora_alpha,
            lora_dropout=config.lora_dropout,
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
                    f"--policy.hf_trainable_modules entry {entry!r} matches no module of {self.name!r}; "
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
            content.append({"type": "text", "text": _SENTINEL})
            messages = [{"role": "user", "content": content}]
            text = self.processor.apply_chat_template(
                messages, add_generation_prompt=True, tokenize=False, chat_template=self.chat_template
            )
            if text.count(_SENTINEL) != 1:
                raise ValueError(f"The chat template of {self.name!r} does not render the user's text once.")
            before, after = text.split(_SENTINEL)
            self._templates[roles] = (before, after)
        return self._templates[roles]

    def _process(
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
        pics = [[_to_uint8(img) for _, img in sample] for sample in images]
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
        ids, aligned, extras = self._process(images, prompt_ids)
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
        ids, aligned, extras = self._process([images], [prompt_ids])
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
                "(--policy.hf_chat_template or the base's chat template changed).",
                path.parent,
                saved["prompt_format"],
                self.name,
                now["prompt_format"],
            )

    @override
    def save_assets(self, directory: Path) -> None:
        path = Path(directory) / HF_BACKBONE_FILE
        path.write_text(json.dumps(self.describe(), indent=1), encoding="utf-8")


def _to_uint8(image: torch.Tensor) -> torch.Tensor:
    """A ``(3, H, W)`` image in [0, 1] as uint8 (every image processor takes it without rescaling doubts)."""
    return (image.detach().float().clamp(0, 1) * 255).round().to(torch.uint8).cpu()
