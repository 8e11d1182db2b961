"""The default backbone (``--policy.backbone=tiny``): trainable on 2 CPU cores in minutes.

* Vision: EfficientNet-Lite0 with ImageNet weights from PyPI (:mod:`.efficientnet`), frozen by default; its
  stride-32 feature map is pooled to ``image_grid`` x ``image_grid`` tokens, each also carrying its cell's
  stride-16 features (``vision_fine_features``).
* Projector: a two-layer MLP to the language model's width, plus a learned position per image token and a
  learned embedding per image role (front / end state). With ``vision_change_features``, each end-state
  token also gets a projection of its cell's feature change since the front image of the same prompt
  (what moved: the detection and cause prompts' evidence), through a second MLP that starts at zero.
* Language model: a small Llama built from a ``transformers`` config (no pretrained LM is available
  offline, so it is trained fully), with the policy's own LoRA adapters on its attention projections
  (:mod:`lerobot_scvla.policy.lora`).
* Copy head (``copy_head``): a pointer over the prompt's pose bins mixed into the next-token distribution
  (:mod:`.copy_head`), so a correction can take the expert's values and predict the rest.
* Tokenizer: :class:`~lerobot_scvla.policy.tokenizer.WordTokenizer`.

Sequence of one prompt: ``<bos> (<image> image tokens)* prompt tokens <answer> answer tokens <eos>``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, override

import torch
from torch import nn

from lerobot_scvla.policy.backbones.base import ImageList, VLMBackbone
from lerobot_scvla.policy.backbones.copy_head import PromptCopyHead
from lerobot_scvla.policy.backbones.efficientnet import Lite0Encoder
from lerobot_scvla.policy.decoding import single_bin_token_ids
from lerobot_scvla.policy.lora import inject_lora, lora_parameters
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.policy.tokenizer import WordTokenizer

if TYPE_CHECKING:
    from lerobot_scvla.policy.configuration_scvla import SCVLAConfig

IMAGE_ROLES: tuple[str, ...] = (prompts.FRONT_IMAGE, prompts.END_STATE_IMAGE)


POSITION_SCALE = 0.3


def sincos_2d(grid: int, width: int) -> torch.Tensor:
    """``(grid * grid, width)`` 2-D sine-cosine position codes (half the channels rows, half columns)."""
    quarter = max(1, width // 4)
    freqs = 1.0 / (100.0 ** (torch.arange(quarter, dtype=torch.float32) / quarter))
    pos = torch.arange(grid, dtype=torch.float32)
    rows, cols = torch.meshgrid(pos, pos, indexing="ij")

    def code(p: torch.Tensor) -> torch.Tensor:
        angles = p.reshape(-1, 1) * freqs[None] * (torch.pi / max(grid, 1))
        return torch.cat([angles.sin(), angles.cos()], dim=1)

    out = torch.cat([code(rows), code(cols)], dim=1)
    return nn.functional.pad(out, (0, width - out.shape[1]))[:, :width]


def build_language_model(config: SCVLAConfig, vocab_size: int, tokenizer: WordTokenizer) -> nn.Module:
    """A randomly initialized Llama causal LM sized by the policy config."""
    from transformers import LlamaConfig, LlamaForCausalLM

    lm_config = LlamaConfig(
        vocab_size=vocab_size,
        hidden_size=config.tiny.lm_hidden_size,
        intermediate_size=config.tiny.lm_intermediate_size,
        num_hidden_layers=config.tiny.lm_layers,
        num_attention_heads=config.tiny.lm_heads,
        num_key_value_heads=config.tiny.lm_kv_heads,
        max_position_embeddings=config.tiny.max_seq_len,
        attention_dropout=config.tiny.lm_dropout,
        rms_norm_eps=1e-5,
        tie_word_embeddings=False,
        pad_token_id=tokenizer.pad_id,
        bos_token_id=tokenizer.bos_id,
        eos_token_id=tokenizer.eos_id,
    )
    lm_config._attn_implementation = "sdpa"
    return LlamaForCausalLM(lm_config)


def _bin_token_ids(tokenizer: WordTokenizer) -> list[int]:
    """The pose bins' single tokens (the copy head's copyable ids)."""
    ids = single_bin_token_ids(tokenizer)
    if ids is None:
        raise ValueError("--policy.tiny.copy_head needs a tokenizer with one token per pose bin.")
    return ids


class _TinySession:
    """A Llama KV cache primed with a prompt."""

    def __init__(self, backbone: TinyBackbone, prefix: torch.Tensor, prompt_ids: Sequence[int]):
        from transformers import DynamicCache

        self._backbone = backbone
        self.cache = DynamicCache()
        self.length = prefix.shape[0]
        self._prompt_hidden: torch.Tensor | None = None
        self._prompt_ids = torch.as_tensor(list(prompt_ids), dtype=torch.long, device=backbone.device)
        self.logits = self._run(prefix[None], prompt_tokens=len(prompt_ids))

    def _run(self, embeds: torch.Tensor, prompt_tokens: int = 0) -> torch.Tensor:
        hidden = self._backbone.lm.model(
            inputs_embeds=embeds, past_key_values=self.cache, use_cache=True
        ).last_hidden_state
        if prompt_tokens:  # the prefix ends with the prompt's tokens and <answer>
            self._prompt_hidden = hidden[:, -1 - prompt_tokens : -1]
        last = hidden[:, -1:]
        logits = self._backbone.lm.lm_head(last)
        head = self._backbone.copy_head
        if head is not None and self._prompt_hidden is not None:
            logits = head(logits, last, self._prompt_hidden, self._prompt_ids[None])
        return logits[0, -1]

    def feed(self, ids: Sequence[int]) -> torch.Tensor:
        ids_t = torch.as_tensor(list(ids), dtype=torch.long, device=self._backbone.device)
        embeds = self._backbone.lm.get_input_embeddings()(ids_t)[None]
        self.length += len(ids)
        self.logits = self._run(embeds)
        return self.logits


class TinyBackbone(VLMBackbone):
    """EfficientNet-Lite0 + projector + small Llama.

    Args:
        config: the policy config (sizes, adapters).
        tokenizer: the word tokenizer (from a checkpoint, or the default).
    """

    def __init__(self, config: SCVLAConfig, tokenizer: WordTokenizer | None = None):
        super().__init__()
        self.tokenizer = tokenizer or WordTokenizer.default()
        width = config.tiny.lm_hidden_size
        self.vision = Lite0Encoder(
            pretrained=config.tiny.vision_pretrained,
            trainable_stages=config.tiny.vision_trainable_stages,
            grid=config.tiny.image_grid,
            fine=config.tiny.vision_fine_features,
        )
        self._trainable_vision = [p for p in self.vision.parameters() if p.requires_grad]
        self.projector = nn.Sequential(
            nn.LayerNorm(self.vision.out_channels),
            nn.Linear(self.vision.out_channels, width),
            nn.GELU(),
            nn.Linear(width, width),
        )
        # Start with a clear "where": 2-D sine-cosine positions, at the scale of the projected features.
        self.image_positions = nn.Parameter(POSITION_SCALE * sincos_2d(config.tiny.image_grid, width))
        self.image_roles = nn.Parameter(torch.randn(len(IMAGE_ROLES), width) * POSITION_SCALE)
        self.change_projector: nn.Module | None = None
        if config.tiny.vision_change_features:
            self.change_projector = nn.Sequential(
                nn.Linear(self.vision.out_channels, width), nn.GELU(), nn.Linear(width, width)
            )
            nn.init.zeros_(self.change_projector[-1].weight)
            nn.init.zeros_(self.change_projector[-1].bias)
        self.lm = build_language_model(config, self.tokenizer.vocab_size, self.tokenizer)
        self.adapter_names: list[str] = []
        if config.adapters.rank > 0:
            self.adapter_names = inject_lora(
                self.lm.model,
                config.adapters.targets,
                config.adapters.rank,
                config.adapters.alpha,
                config.adapters.dropout,
            )
        self.max_seq_len = config.tiny.max_seq_len
        self.copy_head: PromptCopyHead | None = None
        if config.tiny.copy_head:
            self.copy_head = PromptCopyHead(width, self.tokenizer.vocab_size, _bin_token_ids(self.tokenizer))

    @property
    def device(self) -> torch.device:
        """Where the weights are."""
        return self.image_positions.device

    # ------------------------------------------------------------------------------------------- pieces

    def _token_embeds(self, ids: Sequence[int]) -> torch.Tensor:
        ids_t = torch.as_tensor(list(ids), dtype=torch.long, device=self.device)
        return self.lm.get_input_embeddings()(ids_t)

    def encode_images(
        self,
        images: Sequence[torch.Tensor],
        roles: Sequence[str],
        changes: Sequence[tuple[int, int]] = (),
    ) -> torch.Tensor:
        """``n`` images -> ``(n, grid * grid, width)`` projected tokens with positions and roles.

        Args:
            images: ``(3, H, W)`` images.
            roles: each image's role (:data:`IMAGE_ROLES`).
            changes: ``(before, after)`` index pairs: image ``after``'s tokens also get the projected
                feature change from image ``before`` (with ``vision_change_features``; ignored otherwise).
        """
        x = torch.stack([img.to(self.device, torch.float32) for img in images])
        features = self.vision(x)
        tokens = self.projector(features) + self.image_positions
        role_ids = torch.as_tensor([IMAGE_ROLES.index(r) for r in roles], device=self.device)
        tokens = tokens + self.image_roles[role_ids][:, None, :]
        if self.change_projector is not None and changes:
            before, after = (torch.as_tensor(v, device=self.device) for v in zip(*changes, strict=True))
            delta = self.change_projector(features[after] - features[before])
            tokens = tokens.index_add(0, after, delta.to(tokens.dtype))
        return tokens

    def prefix_embeddings(
        self, images: Sequence[ImageList], prompt_ids: Sequence[Sequence[int]]
    ) -> list[torch.Tensor]:
        """Each sample's prefix embeddings (image tokens, then prompt tokens), encoded as one batch."""
        flat = [img for sample in images for _, img in sample]
        roles = [role for sample in images for role, _ in sample]
        changes, k = [], 0
        for sample in images:
            sample_roles = [role for role, _ in sample]
            if prompts.FRONT_IMAGE in sample_roles and prompts.END_STATE_IMAGE in sample_roles:
                front = k + sample_roles.index(prompts.FRONT_IMAGE)
                changes.append((front, k + sample_roles.index(prompts.END_STATE_IMAGE)))
            k += len(sample)
        encoded = self.encode_images(flat, roles, changes) if flat else None
        tok = self.tokenizer
        out, k = [], 0
        for sample, ids in zip(images, prompt_ids, strict=True):
            parts = [self._token_embeds([tok.bos_id])]
            for _ in sample:
                parts.append(self._token_embeds([tok.image_id]))
                parts.append(encoded[k])  # type: ignore[index]
                k += 1
            parts.append(self._token_embeds([*ids, tok.answer_id]))
            out.append(torch.cat(parts))
        return out

    # ---------------------------------------------------------------------------------------- interface

    @override
    def answer_logits(
        self,
        images: Sequence[ImageList],
        prompt_ids: Sequence[Sequence[int]],
        answer_ids: Sequence[Sequence[int]],
    ) -> torch.Tensor:
        prefixes = self.prefix_embeddings(images, prompt_ids)
        seqs, starts = [], []
        for prefix, ans in zip(prefixes, answer_ids, strict=True):
            # The last answer token is only a target: it is never fed.
            seqs.append(torch.cat([prefix, self._token_embeds(list(ans)[:-1])]))
            starts.append(prefix.shape[0] - 1)
        lengths = [s.shape[0] for s in seqs]
        if max(lengths) > self.max_seq_len:
            raise ValueError(f"A prompt is {max(lengths)} tokens long; max_seq_len is {self.max_seq_len}.")
        embeds = nn.utils.rnn.pad_sequence(seqs, batch_first=True)
        mask = torch.zeros(embeds.shape[:2], dtype=torch.long, device=self.device)
        for i, n in enumerate(lengths):
            mask[i, :n] = 1
        hidden = self.lm.model(inputs_embeds=embeds, attention_mask=mask).last_hidden_state
        width = max(len(a) for a in answer_ids)
        index = torch.zeros(len(seqs), width, dtype=torch.long, device=self.device)
        for i, (start, ans) in enumerate(zip(starts, answer_ids, strict=True)):
            index[i, : len(ans)] = torch.arange(start, start + len(ans), device=self.device)
        picked = hidden.gather(1, index[..., None].expand(-1, -1, hidden.shape[-1]))
        logits = self.lm.lm_head(picked)
        if self.copy_head is None:
            return logits
        # The prompt's tokens sit just before each prefix's <answer> token (at ``start``).
        span = max(len(ids) for ids in prompt_ids)
        where = torch.zeros(len(seqs), span, dtype=torch.long, device=self.device)
        tokens = torch.full((len(seqs), span), -1, dtype=torch.long, device=self.device)
        for i, (start, ids) in enumerate(zip(starts, prompt_ids, strict=True)):
            n = len(ids)
            if n:
                where[i, :n] = torch.arange(start - n, start, device=self.device)
                tokens[i, :n] = torch.as_tensor(list(ids), dtype=torch.long, device=self.device)
        prompt_hidden = hidden.gather(1, where[..., None].expand(-1, -1, hidden.shape[-1]))
        return self.copy_head(logits, picked, prompt_hidden, tokens)

    @override
    def start_session(self, images: ImageList, prompt_ids: Sequence[int]) -> _TinySession:
        prefix = self.prefix_embeddings([images], [prompt_ids])[0]
        return _TinySession(self, prefix, prompt_ids)

    @override
    def parameter_groups(self) -> dict[str, list[nn.Parameter]]:
        adapters = list(lora_parameters(self.lm))
        adapter_ids = {id(p) for p in adapters}
        return {
            "vision": list(self._trainable_vision),
            "projector": [
                *self.projector.parameters(),
                *(self.change_projector.parameters() if self.change_projector is not None else ()),
                self.image_positions,
                self.image_roles,
            ],
            "language_model": [
                *(p for p in self.lm.parameters() if id(p) not in adapter_ids),
                *(self.copy_head.parameters() if self.copy_head is not None else ()),
            ],
            "adapters": adapters,
        }

    @override
    def default_peft_targets(self) -> dict[str, object]:
        return {"target_modules": r".*backbone\.lm\.model\.layers\.\d+\.self_attn\.(q_proj|v_proj)\.base"}

    @override
    def save_assets(self, directory: Path) -> None:
        self.tokenizer.save(Path(directory))
