"""Tiny random Hugging Face image-text-to-text models, built offline, for tests and CPU smoke runs.

No pretrained weights or tokenizer files can be downloaded here, so :func:`build_tiny_hf_model` makes a whole
model folder from scratch: a byte-level BPE tokenizer trained with ``tokenizers`` on SC-VLA's own prompt
texts (so a pose bin such as ``-37`` may be one token or several, as with real tokenizers), the
architecture's own processor (image processor + tokenizer, with a chat template in the style of the real
checkpoints where they have one) and a randomly initialized model a few hundred kilobytes large, all written
with ``save_pretrained``. The folder loads like a real checkpoint: ``--policy.backbone=<folder>``.

Architectures (:data:`TINY_ARCHITECTURES`): ``idefics3`` (SmolVLM's architecture: SigLIP + pixel-shuffle
connector + Llama), ``qwen2_vl`` (Qwen2-VL: its own ViT + patch merger + Qwen2 with multimodal RoPE) and
``paligemma`` (SigLIP + linear projector + Gemma, prefix-LM attention; like the real checkpoints, no chat
template: its processor builds the prompt itself, and its saved tokenizer adds ``bos`` by default, as Gemma's
does, which ``PaliGemmaProcessor`` turns off when it loads).

Command line (a model folder for ``examples/benchmark_gpu.py --device=cpu``)::

    python -m lerobot_scvla.testing.hf_tiny qwen2_vl /tmp/tiny-qwen2-vl
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from lerobot_scvla import categories
from lerobot_scvla.policy.text import pose_text, prompts

TINY_ARCHITECTURES: tuple[str, ...] = ("idefics3", "qwen2_vl", "paligemma")

# Chat templates in the style of the real checkpoints' (HuggingFaceTB/SmolVLM-*-Instruct, Qwen/Qwen2-VL-*).
IDEFICS3_CHAT_TEMPLATE = (
    "<|im_start|>{% for message in messages %}{{ message['role'] | capitalize }}"
    "{% if message['content'][0]['type'] == 'image' %}{{ ':' }}{% else %}{{ ': ' }}{% endif %}"
    "{% for line in message['content'] %}{% if line['type'] == 'text' %}{{ line['text'] }}"
    "{% elif line['type'] == 'image' %}{{ '<image>' }}{% endif %}{% endfor %}<end_of_utterance>\n"
    "{% endfor %}{% if add_generation_prompt %}{{ 'Assistant:' }}{% endif %}"
)
QWEN2_VL_CHAT_TEMPLATE = (
    "{% for message in messages %}{% if loop.first and message['role'] != 'system' %}"
    "<|im_start|>system\nYou are a helpful assistant.<|im_end|>\n{% endif %}"
    "<|im_start|>{{ message['role'] }}\n{% if message['content'] is string %}{{ message['content'] }}"
    "<|im_end|>\n{% else %}{% for content in message['content'] %}"
    "{% if content['type'] == 'image' %}<|vision_start|><|image_pad|><|vision_end|>"
    "{% elif content['type'] == 'text' %}{{ content['text'] }}{% endif %}{% endfor %}<|im_end|>\n"
    "{% endif %}{% endfor %}{% if add_generation_prompt %}<|im_start|>assistant\n{% endif %}"
)


def _corpus() -> Iterator[str]:
    """Texts the tiny tokenizer is trained on: the prompt templates, tasks, categories and pose answers."""
    for _ in range(4):
        yield from prompts.template_texts()
    yield from (f"open the {w}" for w in ("drawer", "door", "lid", "cabinet", "oven", "fridge"))
    yield from categories.ALL_CATEGORIES
    for b in range(pose_text.BIN_MIN, pose_text.BIN_MAX + 1, 3):
        yield f"The contact point is [{b}, {-b // 2}, {b // 3}], the gripper up 3D direction is [{b}, 1, -2]."
    yield "yes no position rotation both Please answer"
    for _ in range(3):  # frequent enough that BPE merges some bins into one token (without split digits)
        yield " ".join(f"[{b}," for b in range(pose_text.BIN_MIN, pose_text.BIN_MAX + 1, 2))


def _train_tokenizer(vocab_size: int, special_tokens: list[str], split_digits: bool):
    """A byte-level BPE ``PreTrainedTokenizerFast`` with ``special_tokens`` first in its vocabulary."""
    from tokenizers import Tokenizer, decoders, models, pre_tokenizers, trainers
    from transformers import PreTrainedTokenizerFast

    tok = Tokenizer(models.BPE())
    byte_level = pre_tokenizers.ByteLevel(add_prefix_space=False)
    if split_digits:  # Qwen2-style: every digit its own pre-token
        tok.pre_tokenizer = pre_tokenizers.Sequence(
            [pre_tokenizers.Digits(individual_digits=True), byte_level]
        )
    else:
        tok.pre_tokenizer = byte_level
    tok.decoder = decoders.ByteLevel()
    trainer = trainers.BpeTrainer(
        vocab_size=vocab_size,
        special_tokens=special_tokens,
        initial_alphabet=pre_tokenizers.ByteLevel.alphabet(),
        show_progress=False,
    )
    tok.train_from_iterator(_corpus(), trainer=trainer)
    return PreTrainedTokenizerFast(tokenizer_object=tok)


def _tiny_vit(hidden: int, layers: int, image_size: int, patch: int, **extra: Any) -> dict[str, Any]:
    """A SigLIP-style vision tower's config (Idefics3, PaliGemma) at the tiny sizes."""
    return dict(
        hidden_size=hidden,
        intermediate_size=2 * hidden,
        num_hidden_layers=layers,
        num_attention_heads=2,
        image_size=image_size,
        patch_size=patch,
        **extra,
    )


def _tiny_lm(vocab: int, hidden: int, layers: int, heads: int, **extra: Any) -> dict[str, Any]:
    """A decoder language model's config at the tiny sizes (one key/value head, 1,024 positions)."""
    return dict(
        vocab_size=vocab,
        hidden_size=hidden,
        intermediate_size=2 * hidden,
        num_hidden_layers=layers,
        num_attention_heads=heads,
        num_key_value_heads=1,
        max_position_embeddings=1024,
        **extra,
    )


def _idefics3(hidden: int, layers: int, vocab_size: int):
    from transformers import (
        Idefics3Config,
        Idefics3ForConditionalGeneration,
        Idefics3ImageProcessor,
        Idefics3Processor,
    )

    rows = [f"<row_{i + 1}_col_{j + 1}>" for i in range(6) for j in range(6)]
    specials = ["<|endoftext|>", "<|im_start|>", "<image>", "<fake_token_around_image>", "<global-img>"]
    specials += ["<end_of_utterance>", *rows]
    tokenizer = _train_tokenizer(vocab_size, specials, split_digits=False)
    tokenizer.add_special_tokens(
        {
            "bos_token": "<|im_start|>",
            "eos_token": "<|endoftext|>",
            "pad_token": "<|endoftext|>",
            "additional_special_tokens": specials[2:],
        }
    )
    image_size, patch = 32, 8
    image_processor = Idefics3ImageProcessor(
        do_image_splitting=False,
        size={"longest_edge": image_size},
        max_image_size={"longest_edge": image_size},
    )
    seq_len = (image_size // patch) ** 2 // 4  # scale_factor 2: pixel shuffle merges 2 x 2 patches
    processor = Idefics3Processor(
        image_processor, tokenizer, image_seq_len=seq_len, chat_template=IDEFICS3_CHAT_TEMPLATE
    )
    config = Idefics3Config(
        vision_config=_tiny_vit(hidden, layers, image_size, patch),
        text_config=_tiny_lm(
            len(tokenizer),
            hidden,
            layers,
            2,
            model_type="llama",
            pad_token_id=tokenizer.pad_token_id,
            bos_token_id=tokenizer.bos_token_id,
            eos_token_id=tokenizer.convert_tokens_to_ids("<end_of_utterance>"),
            tie_word_embeddings=False,
        ),
        scale_factor=2,
        image_token_id=tokenizer.convert_tokens_to_ids("<image>"),
        pad_token_id=tokenizer.pad_token_id,
        tie_word_embeddings=False,
    )
    return Idefics3ForConditionalGeneration(config), processor


def _qwen2_vl(hidden: int, layers: int, vocab_size: int):
    from transformers import (
        Qwen2VLConfig,
        Qwen2VLForConditionalGeneration,
        Qwen2VLImageProcessor,
        Qwen2VLProcessor,
        Qwen2VLVideoProcessor,
    )

    specials = ["<|endoftext|>", "<|im_start|>", "<|im_end|>", "<|vision_start|>", "<|vision_end|>"]
    specials += ["<|image_pad|>", "<|video_pad|>"]
    tokenizer = _train_tokenizer(vocab_size, specials, split_digits=True)
    tokenizer.add_special_tokens(
        {
            "eos_token": "<|im_end|>",
            "pad_token": "<|endoftext|>",
            "additional_special_tokens": specials[1:],
        }
    )
    patch, merge = 8, 2
    pixels = 32 * 32
    image_processor = Qwen2VLImageProcessor(
        patch_size=patch, merge_size=merge, temporal_patch_size=2, min_pixels=pixels, max_pixels=pixels
    )
    video_processor = Qwen2VLVideoProcessor(patch_size=patch, merge_size=merge, temporal_patch_size=2)
    processor = Qwen2VLProcessor(
        image_processor=image_processor,
        tokenizer=tokenizer,
        video_processor=video_processor,
        chat_template=QWEN2_VL_CHAT_TEMPLATE,
    )
    heads = 2
    half_head = hidden // heads // 2
    section = [half_head - 2 * (half_head // 3), half_head // 3, half_head // 3]
    ids = tokenizer.convert_tokens_to_ids
    config = Qwen2VLConfig(
        vision_config=dict(
            depth=layers,
            embed_dim=hidden,
            hidden_size=hidden,
            num_heads=heads,
            mlp_ratio=2,
            patch_size=patch,
            spatial_merge_size=merge,
            temporal_patch_size=2,
        ),
        text_config=_tiny_lm(
            len(tokenizer),
            hidden,
            layers,
            heads,
            rope_parameters={"rope_type": "default", "rope_theta": 10000.0, "mrope_section": section},
            bos_token_id=ids("<|endoftext|>"),
            eos_token_id=ids("<|im_end|>"),
            pad_token_id=ids("<|endoftext|>"),
        ),
        image_token_id=ids("<|image_pad|>"),
        video_token_id=ids("<|video_pad|>"),
        vision_start_token_id=ids("<|vision_start|>"),
        vision_end_token_id=ids("<|vision_end|>"),
    )
    return Qwen2VLForConditionalGeneration(config), processor


def _paligemma(hidden: int, layers: int, vocab_size: int):
    from transformers import (
        PaliGemmaConfig,
        PaliGemmaForConditionalGeneration,
        PaliGemmaProcessor,
        SiglipImageProcessor,
    )

    specials = ["<pad>", "<eos>", "<bos>", "<unk>", "<image>"]
    tokenizer = _train_tokenizer(vocab_size, specials, split_digits=True)
    tokenizer.add_special_tokens(
        {
            "pad_token": "<pad>",
            "eos_token": "<eos>",
            "bos_token": "<bos>",
            "unk_token": "<unk>",
            "additional_special_tokens": ["<image>"],
        }
    )
    image_size, patch = 32, 8
    image_processor = SiglipImageProcessor(
        size={"height": image_size, "width": image_size},
        image_mean=[0.5, 0.5, 0.5],
        image_std=[0.5, 0.5, 0.5],
    )
    image_processor.image_seq_length = (image_size // patch) ** 2
    processor = PaliGemmaProcessor(image_processor, tokenizer)  # no chat template, as the real checkpoints
    # Gemma's tokenizer files add bos by default; PaliGemmaProcessor turns that off again when it loads them.
    processor.tokenizer.add_bos_token = True
    config = PaliGemmaConfig(
        vision_config=_tiny_vit(hidden, layers, image_size, patch, projection_dim=hidden),
        text_config=_tiny_lm(
            len(tokenizer),
            hidden,
            layers,
            2,
            model_type="gemma",
            head_dim=hidden // 2,
            pad_token_id=tokenizer.pad_token_id,
            bos_token_id=tokenizer.bos_token_id,
            eos_token_id=tokenizer.eos_token_id,
        ),
        image_token_id=tokenizer.convert_tokens_to_ids("<image>"),
        projection_dim=hidden,
        pad_token_id=tokenizer.pad_token_id,
    )
    return PaliGemmaForConditionalGeneration(config), processor


_BUILDERS = {"idefics3": _idefics3, "qwen2_vl": _qwen2_vl, "paligemma": _paligemma}


def build_tiny_hf_model(
    architecture: str,
    out_dir: str | Path,
    hidden_size: int = 32,
    layers: int = 1,
    vocab_size: int = 512,
    seed: int = 0,
) -> Path:
    """Writes a tiny random image-text-to-text model (weights, config, processor, tokenizer) to ``out_dir``.

    Args:
        architecture: one of :data:`TINY_ARCHITECTURES`.
        out_dir: the model folder (created).
        hidden_size: width of the vision and language towers (a multiple of 4).
        layers: layers of each tower.
        vocab_size: BPE vocabulary size of the trained tokenizer (special tokens included).
        seed: seed of the random weights.

    Returns:
        ``out_dir``, loadable with ``AutoModelForImageTextToText`` / ``AutoProcessor``.

    Raises:
        ValueError: for an unknown architecture.
    """
    import torch

    if architecture not in _BUILDERS:
        raise ValueError(
            f"Unknown tiny architecture {architecture!r}; known: {', '.join(TINY_ARCHITECTURES)}."
        )
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(seed)
    model, processor = _BUILDERS[architecture](hidden_size, layers, vocab_size)
    model.save_pretrained(out)
    processor.save_pretrained(out)
    return out


def main(argv: list[str] | None = None) -> None:
    """``python -m lerobot_scvla.testing.hf_tiny ARCH OUT_DIR``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("architecture", choices=TINY_ARCHITECTURES)
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--hidden-size", type=int, default=32)
    parser.add_argument("--layers", type=int, default=1)
    args = parser.parse_args(argv)
    path = build_tiny_hf_model(args.architecture, args.out_dir, args.hidden_size, args.layers)
    print(path)


if __name__ == "__main__":
    main()
