"""Hugging Face image-text-to-text backbones: tiny random models of three architectures, loaded by path.

Nothing is downloaded: :func:`lerobot_scvla.testing.hf_tiny.build_tiny_hf_model` trains a small
byte-level BPE tokenizer and writes a random Idefics3 (SmolVLM's architecture), Qwen2-VL or PaliGemma model
with its processor to a temporary folder.
"""

from __future__ import annotations

import json
import logging
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.policy.train import LAST_CHECKPOINT, offline_env, parse_train_log, train_command
from lerobot_scvla.testing import TINY_ARCHITECTURES, build_tiny_hf_model
from tests.conftest import REPO
from tests.policy.conftest import REPO_ID, env_observation, make_small_policy, raw_batch, small_config

ARCHS = list(TINY_ARCHITECTURES)
END_OF_TURN = {"idefics3": "<end_of_utterance>", "qwen2_vl": "<|im_end|>", "paligemma": "<eos>"}


@pytest.fixture(scope="session")
def tiny_models(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    """``architecture -> folder`` of a tiny random image-text-to-text model (weights + processor)."""
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("hf_models")
    return {arch: str(build_tiny_hf_model(arch, root / arch)) for arch in ARCHS}


def _backbone(path: str, **overrides):
    from lerobot_scvla.policy.backbones import make_backbone

    return make_backbone(small_config(backbone=path, **overrides))


def _images(seed: int, roles: tuple[str, ...]) -> list[tuple[str, torch.Tensor]]:
    gen = torch.Generator().manual_seed(seed)
    return [(role, torch.rand(3, 64, 64, generator=gen)) for role in roles]


# ------------------------------------------------------------------------------------------ loading


@pytest.mark.parametrize("arch", ARCHS)
def test_loads_by_path_with_frozen_base_and_lora(tiny_models, dataset, arch):
    from lerobot_scvla.policy.backbones.hf import HFBackbone

    policy, _, _ = make_small_policy(dataset, backbone=tiny_models[arch])
    backbone = policy.backbone
    assert isinstance(backbone, HFBackbone) and backbone.model_type == arch
    assert backbone.tokenizer.hf.convert_ids_to_tokens(backbone.tokenizer.eos_id) == END_OF_TURN[arch]
    trainable = [n for n, p in policy.named_parameters() if p.requires_grad]
    assert trainable and all("lora_" in n for n in trainable)
    # Adapters only on the language model's attention projections (not on the vision tower).
    assert all(
        re.search(r"(language_model|text_model)\.layers\.\d+\.self_attn\.", m) for m in backbone.lora_modules
    )
    assert len(backbone.lora_modules) == 4
    counts = policy.parameter_counts()
    fraction = counts["trainable"] / counts["total"]
    print(f"{arch}: trainable {counts['trainable']} / {counts['total']} = {fraction:.4%}")
    assert 0 < fraction < 1
    assert counts["adapters"] == counts["trainable"]


@pytest.mark.parametrize("arch", ARCHS)
def test_grammars_compile_to_the_models_tokenizer_with_multi_token_numbers(tiny_models, arch):
    from lerobot_scvla.policy.decoding import CompiledGrammar

    tok = _backbone(tiny_models[arch]).tokenizer
    lengths = {len(tok.encode(str(b))) for b in range(pose_text.BIN_MIN, pose_text.BIN_MAX + 1)}
    assert max(lengths) >= 2  # numbers split into several tokens, as with real tokenizers
    for grammar in prompts.FAMILY_GRAMMARS.values():
        compiled = CompiledGrammar.compile(grammar, tok)
        values = [slot.options[-1] for slot in grammar.slots]
        if len(values) == 9:
            values = [str(v) for v in (-49, 50, 7, -1, 0, 13, 42, -27, 9)]
        ids, generated = compiled.answer_ids(values)
        assert ids[-1] == tok.eos_id and not generated[-1]
        assert tok.decode(ids[:-1]) == grammar.render(values)


@pytest.mark.parametrize("arch", ARCHS)
def test_the_tokenize_step_loads_the_backbones_tokenizer_by_name(tiny_models, arch):
    """The pre-processor's step tokenizes as the backbone does, end token of the prompt format included."""
    from lerobot_scvla.policy.processor_tokenizer import TokenizePromptsStep

    backbone = _backbone(tiny_models[arch])
    step = TokenizePromptsStep(backbone=tiny_models[arch])
    assert step.fingerprint == backbone.tokenizer.fingerprint
    assert step.tokenizer.eos_id == backbone.tokenizer.eos_id
    text = prompts.render_fast_prompt("open the drawer")
    assert step.tokenizer.encode(text) == backbone.tokenizer.encode(text)
    values = prompts.pose_answer([3, -7, 12, 0, 1, -1, 49, -49, 50])
    ids, generated = step.answer_ids(prompts.FAST, values)
    from lerobot_scvla.policy.decoding import CompiledGrammar

    assert (ids, generated) == CompiledGrammar.compile(prompts.POSE_GRAMMAR, backbone.tokenizer).answer_ids(
        values
    )
    assert step.state_dict() == {}  # a Hugging Face tokenizer reloads by name, not from the state file


@pytest.mark.parametrize("arch", ARCHS)
def test_teacher_forced_logits_match_decoding(tiny_models, arch):
    """Training (left-padded batch, several images) and decoding (KV cache, fed tokens) agree."""
    from lerobot_scvla.policy.decoding import CompiledGrammar

    backbone = _backbone(tiny_models[arch]).eval()
    with torch.no_grad():
        for name, p in backbone.named_parameters():
            if "lora_B" in name:
                p.normal_(0.0, 0.5)  # adapters that change the output
    tok = backbone.tokenizer
    pose = CompiledGrammar.compile(prompts.POSE_GRAMMAR, tok)
    detect = CompiledGrammar.compile(prompts.FAMILY_GRAMMARS["detect"], tok)
    images = [_images(0, ("front",)), _images(1, ("front", "end_state"))]
    prompt_ids = [tok.encode(prompts.render_fast_prompt("open the drawer")), tok.encode("Is it open?")]
    answers = [
        pose.answer_ids([str(v) for v in (-49, 3, 50, 7, -7, 12, 0, 1, -2)])[0],
        detect.answer_ids(["no"])[0],
    ]
    with torch.no_grad():
        logits = backbone.answer_logits(images, prompt_ids, answers)
        for i, ans in enumerate(answers):
            session = backbone.start_session(images[i], prompt_ids[i])
            torch.testing.assert_close(session.logits, logits[i, 0], atol=1e-5, rtol=1e-4)
            for j in range(1, len(ans)):
                torch.testing.assert_close(session.feed([ans[j - 1]]), logits[i, j], atol=1e-5, rtol=1e-4)
            several = backbone.start_session(images[i], prompt_ids[i]).feed(ans[:-1])
            torch.testing.assert_close(several, logits[i, len(ans) - 1], atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("arch", ARCHS)
def test_policy_trains_adapters_and_decodes_parseable_poses(tiny_models, dataset, arch):
    policy, pre, post = make_small_policy(dataset, backbone=tiny_models[arch])
    policy.train()
    loss, info = policy.forward(pre(raw_batch(dataset, list(range(6)))))
    assert torch.isfinite(loss) and loss > 0 and "answer_loss" in info
    loss.backward()
    grads = [p.grad for p in policy.get_optim_params()]
    assert all(g is not None for g in grads) and any(float(g.abs().sum()) > 0 for g in grads)
    assert all(p.grad is None for p in policy.parameters() if not p.requires_grad)

    policy.eval()
    obs = pre(env_observation(dataset, [0, 1], attempt=0))
    text = obs["scvla.prompts"][0]["fast"]["text"]
    result = policy.ask(prompts.FAST, text, policy.family_images(obs, prompts.FAST, 0))
    assert result.parsed and len(result.values) == 9
    assert prompts.POSE_GRAMMAR.parse(result.text) == result.values
    action = post(policy.select_action(obs))
    assert action.shape == (2, 9) and torch.isfinite(action).all()


def test_bfloat16_base_with_float32_adapters(tiny_models, dataset):
    from lerobot_scvla.policy.backbones.hf_loading import resolve_dtype

    assert resolve_dtype("auto", "cpu") is torch.float32
    assert resolve_dtype("float16", "cpu") is torch.float16
    policy, pre, _ = make_small_policy(
        dataset, backbone=tiny_models["qwen2_vl"], hf={"torch_dtype": "bfloat16"}
    )
    base = [p for n, p in policy.backbone.named_parameters() if "lora_" not in n]
    assert all(p.dtype is torch.bfloat16 for p in base)
    assert all(p.dtype is torch.float32 for p in policy.get_optim_params())
    loss, _ = policy.forward(pre(raw_batch(dataset, [0, 1, 2])))
    loss.backward()
    assert torch.isfinite(loss) and all(p.grad is not None for p in policy.get_optim_params())
    with pytest.raises(ValueError, match="torch_dtype"):
        small_config(hf={"torch_dtype": "float8"})


def test_gradient_checkpointing_trains_the_same_adapters(tiny_models, dataset):
    losses, grads = [], []
    for checkpointing in (False, True):
        policy, pre, _ = make_small_policy(
            dataset, backbone=tiny_models["idefics3"], hf={"gradient_checkpointing": checkpointing}
        )
        policy.train()
        policy.seed_family_sampling(0)
        loss, _ = policy.forward(pre(raw_batch(dataset, [0, 1, 2, 3])))
        loss.backward()
        losses.append(loss.detach())
        grads.append(torch.cat([p.grad.flatten() for p in policy.get_optim_params()]))
    assert policy.backbone.model.is_gradient_checkpointing
    torch.testing.assert_close(losses[0], losses[1])
    torch.testing.assert_close(grads[0], grads[1], atol=1e-6, rtol=1e-4)


def test_finetune_modes_and_trained_modules(tiny_models, dataset):
    path = tiny_models["idefics3"]
    full, _, _ = make_small_policy(dataset, backbone=path, adapters={"finetune_mode": "full"})
    counts = full.parameter_counts()
    assert counts["trainable"] == counts["total"] - counts["adapters"]
    with_projector, _, _ = make_small_policy(dataset, backbone=path, hf={"trainable_modules": ["connector"]})
    names = {n for n, p in with_projector.named_parameters() if p.requires_grad}
    assert any(".connector." in n for n in names) and any("lora_" in n for n in names)
    assert not any("vision_model" in n for n in names)
    every, _, _ = make_small_policy(dataset, backbone=path, adapters={"targets": ["all-linear"]})
    assert len(every.backbone.lora_modules) == 7  # q, k, v, o, gate, up, down of the one layer


# -------------------------------------------------------------------------------------- checkpoints


def test_checkpoint_holds_only_trained_tensors_and_reloads(tiny_models, dataset, tmp_path):
    from safetensors import safe_open

    from lerobot_scvla.policy.backbones.hf import HF_BACKBONE_FILE
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    policy, pre, _ = make_small_policy(dataset, backbone=tiny_models["qwen2_vl"], adapters={"ema_decay": 0.9})
    with torch.no_grad():
        for p in policy.get_optim_params():
            p.add_(0.1 * torch.randn_like(p))
    policy.update()
    ckpt = tmp_path / "ckpt"
    policy.save_pretrained(ckpt)
    with safe_open(ckpt / "model.safetensors", "pt") as f:
        keys = list(f.keys())
    # The adapters and their EMA (plus its two counters); no base weight.
    assert keys and all("lora_" in k or k in ("ema.initialized", "ema.num_updates") for k in keys)
    assert any(k.startswith("ema.") and "lora_" in k for k in keys)
    config = json.loads((ckpt / "config.json").read_text())
    assert config["backbone"] == tiny_models["qwen2_vl"] and config["hf"]["trust_remote_code"] is False
    assert json.loads((ckpt / HF_BACKBONE_FILE).read_text())["model_type"] == "qwen2_vl"

    again = SCVLAPolicy.from_pretrained(ckpt)
    state, state_again = policy.state_dict(), again.state_dict()
    assert state.keys() == state_again.keys()
    assert all(torch.equal(state[k], state_again[k]) for k in state)
    obs = pre(env_observation(dataset, [0], attempt=0))
    policy.eval()
    action = policy.select_action(obs)
    torch.testing.assert_close(again.select_action(obs), action)

    # The base moved: point the config at its new folder (--policy.path=... --policy.backbone=...).
    from lerobot.configs import PreTrainedConfig

    moved = tmp_path / "moved_base"
    shutil.copytree(tiny_models["qwen2_vl"], moved)
    moved_config = PreTrainedConfig.from_pretrained(ckpt)
    moved_config.backbone = str(moved)
    torch.testing.assert_close(
        SCVLAPolicy.from_pretrained(ckpt, config=moved_config).select_action(obs), action
    )

    # A different base under the same name is refused with the reason.
    record = json.loads((ckpt / HF_BACKBONE_FILE).read_text())
    record["tokenizer_fingerprint"] = "0" * 64
    (ckpt / HF_BACKBONE_FILE).write_text(json.dumps(record))
    with pytest.raises(ValueError, match="different base"):
        SCVLAPolicy.from_pretrained(ckpt)


def test_full_finetuning_checkpoint_holds_the_whole_model(tiny_models, dataset, tmp_path):
    from safetensors import safe_open

    policy, _, _ = make_small_policy(
        dataset, backbone=tiny_models["idefics3"], adapters={"finetune_mode": "full"}
    )
    policy.save_pretrained(tmp_path / "ckpt")
    with safe_open(tmp_path / "ckpt" / "model.safetensors", "pt") as f:
        keys = set(f.keys())
    assert len(keys) == len(policy.state_dict())


# ----------------------------------------------------------------------------------- flags and errors


def test_trust_remote_code_is_off_unless_asked_and_reaches_from_pretrained(tiny_models, monkeypatch):
    import transformers

    seen: list[tuple[str, object]] = []
    for cls in (
        transformers.AutoConfig,
        transformers.AutoProcessor,
        transformers.AutoModelForImageTextToText,
    ):
        original = cls.from_pretrained.__func__

        def spy(klass, *args, _original=original, _name=cls.__name__, **kwargs):
            seen.append((_name, kwargs.get("trust_remote_code", "absent")))
            return _original(klass, *args, **kwargs)

        monkeypatch.setattr(cls, "from_pretrained", classmethod(spy))
    assert small_config().hf.trust_remote_code is False
    _backbone(tiny_models["idefics3"])
    names = {"AutoConfig", "AutoProcessor", "AutoModelForImageTextToText"}
    assert {n for n, _ in seen} == names and all(v is False for _, v in seen)
    seen.clear()
    _backbone(tiny_models["idefics3"], hf={"trust_remote_code": True})
    assert {n for n, _ in seen} == names and all(v is True for _, v in seen)


def test_clear_errors(tiny_models, tmp_path, monkeypatch):
    from transformers import AutoProcessor, LlamaConfig, LlamaForCausalLM

    from lerobot_scvla.policy.backbones import hf, hf_tokens

    with pytest.raises(ValueError, match=r"(?s)neither a registered backbone.*registered backbones: tiny"):
        _backbone("no-such-org/no-such-model")
    with pytest.raises(ValueError, match="not a folder"):
        _backbone(str(tmp_path / "missing" / "model"))

    # A model folder without processor files.
    bare = tmp_path / "bare"
    shutil.copytree(tiny_models["idefics3"], bare)
    for name in ("tokenizer.json", "tokenizer_config.json", "processor_config.json", "chat_template.jinja"):
        (bare / name).unlink(missing_ok=True)
    with pytest.raises(ValueError, match="processor"):
        _backbone(str(bare))

    # A text-only causal LM beside an image-text-to-text processor.
    text_only = tmp_path / "text_only"
    processor = AutoProcessor.from_pretrained(tiny_models["idefics3"])
    lm = LlamaForCausalLM(
        LlamaConfig(vocab_size=len(processor.tokenizer), hidden_size=32, intermediate_size=64,
                    num_hidden_layers=1, num_attention_heads=2)
    )  # fmt: skip
    lm.save_pretrained(text_only)
    processor.save_pretrained(text_only)
    with pytest.raises(ValueError, match="image-text-to-text"):
        _backbone(str(text_only))

    # An image-text-to-text model without a chat template: the processor's own format (its image token
    # before the prompt, the tokenizer's end token), unless a template is given.
    no_chat = tmp_path / "no_chat"
    shutil.copytree(tiny_models["qwen2_vl"], no_chat)
    (no_chat / "chat_template.jinja").unlink()
    plain = _backbone(str(no_chat)).eval()
    assert plain.prompt_format == hf_tokens.PROCESSOR_FORMAT
    assert plain.describe()["prompt_format"] == "processor"
    assert plain.image_token == "<|image_pad|>"
    assert plain.tokenizer.eos_id == plain.processor.tokenizer.eos_token_id
    with torch.no_grad():
        session = plain.start_session(_images(0, ("front",)), plain.tokenizer.encode("Is it open?"))
    assert bool(torch.isfinite(session.logits).all())
    from lerobot_scvla.testing.hf_tiny import QWEN2_VL_CHAT_TEMPLATE

    templated = _backbone(str(no_chat), hf={"chat_template": QWEN2_VL_CHAT_TEMPLATE})
    assert templated.chat_template and templated.prompt_format == hf_tokens.CHAT_TEMPLATE_FORMAT
    assert templated.tokenizer.hf.convert_ids_to_tokens(templated.tokenizer.eos_id) == "<|im_end|>"

    # A processor with neither a chat template nor an image token: an error naming the model and the flag.
    real_load = hf.load_hf_parts

    def without_image_token(*args, **kwargs):
        model, processor = real_load(*args, **kwargs)
        processor.image_token = None
        return model, processor

    monkeypatch.setattr(hf, "load_hf_parts", without_image_token)
    message = rf"(?s){re.escape(repr(str(no_chat)))}.*neither a chat template nor an image token"
    with pytest.raises(ValueError, match=message + r".*--policy\.hf\.chat_template"):
        _backbone(str(no_chat))
    assert (
        _backbone(str(no_chat), hf={"chat_template": QWEN2_VL_CHAT_TEMPLATE}).prompt_format == "chat_template"
    )
    monkeypatch.undo()

    with pytest.raises(ValueError, match="match no linear layer"):
        _backbone(tiny_models["qwen2_vl"], adapters={"targets": ["no_such_proj"]})
    with pytest.raises(ValueError, match="matches no module"):
        _backbone(tiny_models["qwen2_vl"], hf={"trainable_modules": ["no_such_module"]})
    with pytest.raises(ValueError, match="base is frozen"):
        _backbone(tiny_models["qwen2_vl"], adapters={"rank": 0})


# ------------------------------------------------------------------------ models without a chat template


def _paligemma_warnings(monkeypatch) -> list[str]:
    """Collects the warnings ``PaliGemmaProcessor`` logs (e.g. "You are passing both `text` and `images`")."""
    from transformers.models.paligemma import processing_paligemma

    seen: list[str] = []
    monkeypatch.setattr(processing_paligemma.logger, "warning", lambda msg, *a, **k: seen.append(str(msg)))
    return seen


def test_paligemma_without_chat_template_trains_and_reloads(tiny_models, dataset, tmp_path):
    from transformers import AutoProcessor

    from lerobot_scvla.policy.backbones.hf import HF_BACKBONE_FILE
    from lerobot_scvla.policy.backbones.hf_tokens import PROCESSOR_FORMAT
    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    base = tiny_models["paligemma"]
    saved = AutoProcessor.from_pretrained(base)
    assert saved.chat_template is None and not getattr(saved.tokenizer, "chat_template", None)
    assert not [p.name for p in Path(base).iterdir() if "chat_template" in p.name]

    policy, pre, _ = make_small_policy(dataset, backbone=base)
    assert policy.backbone.prompt_format == PROCESSOR_FORMAT
    assert policy.backbone.tokenizer.hf.convert_ids_to_tokens(policy.backbone.tokenizer.eos_id) == "<eos>"
    before = [p.detach().clone() for p in policy.get_optim_params()]
    optimizer = torch.optim.AdamW(policy.get_optim_params(), lr=1e-2)
    policy.train()
    for step in range(3):
        loss, _ = policy.forward(pre(raw_batch(dataset, [2 * step, 2 * step + 1, 2 * step + 7])))
        assert torch.isfinite(loss) and loss > 0
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    assert any(not torch.equal(a, b) for a, b in zip(before, policy.get_optim_params(), strict=True))

    ckpt = tmp_path / "ckpt"
    policy.save_pretrained(ckpt)
    record = json.loads((ckpt / HF_BACKBONE_FILE).read_text())
    assert record["model_type"] == "paligemma" and record["prompt_format"] == PROCESSOR_FORMAT
    again = SCVLAPolicy.from_pretrained(ckpt)
    assert again.backbone.prompt_format == PROCESSOR_FORMAT
    state, state_again = policy.state_dict(), again.state_dict()
    assert state.keys() == state_again.keys() and all(torch.equal(state[k], state_again[k]) for k in state)
    policy.eval()
    obs = pre(env_observation(dataset, [0, 1], attempt=0))
    action = policy.select_action(obs)
    torch.testing.assert_close(again.select_action(obs), action)
    text = obs["scvla.prompts"][0]["fast"]["text"]
    result = again.ask(prompts.FAST, text, again.family_images(obs, prompts.FAST, 0))
    assert result.parsed and prompts.POSE_GRAMMAR.parse(result.text) == result.values


def test_processor_format_input_ids_equal_paligemma_processors(tiny_models, monkeypatch, caplog):
    from transformers import AutoTokenizer, PaliGemmaProcessor

    from lerobot_scvla.policy.backbones.hf import to_uint8

    with caplog.at_level(logging.INFO):
        backbone = _backbone(tiny_models["paligemma"]).eval()
    formats = [r.getMessage() for r in caplog.records if "prompt format" in r.getMessage()]
    assert len(formats) == 1 and "'processor'" in formats[0] and "'<image>'" in formats[0]
    reference = PaliGemmaProcessor.from_pretrained(tiny_models["paligemma"])
    assert reference.chat_template is None
    tok = backbone.tokenizer
    bos, image_id = reference.tokenizer.bos_token_id, reference.image_token_id
    # The tokenizer files add bos, as Gemma's do; PaliGemmaProcessor turns that off (so: one bos below).
    assert AutoTokenizer.from_pretrained(tiny_models["paligemma"])("Is it open?")["input_ids"][0] == bos
    assert reference.tokenizer("Is it open?")["input_ids"][0] != bos
    warnings = _paligemma_warnings(monkeypatch)

    two = "Images in order: before the attempt, after the attempt. "  # the backbone's line for two images
    cases = [
        (_images(0, ("front",)), prompts.render_fast_prompt("open the drawer"), ""),
        (_images(1, ("front", "end_state")), "Is it open?", two),
    ]
    for images, prompt, line in cases:
        text = line + prompt
        prompt_ids = tok.encode(prompt)
        assert tok.decode(prompt_ids) == prompt
        ids, aligned, extras = backbone.process_inputs([images], [prompt_ids])
        assert not warnings  # the backbone places the image tokens itself
        pics = [to_uint8(img) for _, img in images]
        # What PaliGemma's processor builds on its own, default special tokens and all.
        ref = reference(text=text, images=[pics], return_tensors="pt")
        assert warnings and "passing both" in warnings[-1]
        warnings.clear()
        assert ids[0] == ref["input_ids"][0].tolist()
        assert aligned["token_type_ids"][0] == ref["token_type_ids"][0].tolist()
        torch.testing.assert_close(extras["pixel_values"], ref["pixel_values"], atol=0, rtol=0)
        # <image> x 16 per image, then one bos (no second one from the tokenizer), the text and "\n".
        n_image = reference.image_seq_length * len(images)
        expected = [image_id] * n_image + [bos] + reference.tokenizer.encode(text, add_special_tokens=False)
        assert ids[0] == expected + reference.tokenizer.encode("\n", add_special_tokens=False)
        assert ids[0].count(bos) == 1
        with torch.no_grad():
            session = backbone.start_session(images, prompt_ids)
        assert session.length == len(ids[0]) and not warnings


# ------------------------------------------------------------------------------------ lerobot-train


def _run(cmd: list[str]) -> str:
    proc = subprocess.run(cmd, capture_output=True, text=True, env=offline_env(), cwd=REPO, timeout=600)
    log = proc.stdout + proc.stderr
    assert proc.returncode == 0, log[-4000:]
    return log


@pytest.mark.slow
@pytest.mark.parametrize("arch", ARCHS)
def test_lerobot_train_then_policy_path(tiny_models, synthetic_root, dataset, tmp_path, arch):
    from lerobot.policies.factory import make_pre_post_processors

    from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

    flags = [f"--policy.backbone={tiny_models[arch]}", "--policy.image_size=64"]
    log = _run(train_command(synthetic_root, REPO_ID, tmp_path / "run", steps=4, batch_size=4, log_freq=2,
                             extra_args=flags))  # fmt: skip
    assert len(parse_train_log(log)) == 2
    learnable = int(re.search(r"num_learnable_params=(\d+)", log).group(1))
    total = int(re.search(r"num_total_params=(\d+)", log).group(1))
    assert f"trainable_fraction={learnable / total:.6f}" in log
    print(f"{arch}: lerobot-train trainable fraction {learnable}/{total} = {learnable / total:.4%}")
    assert 0 < learnable / total < 1

    ckpt = tmp_path / "run" / LAST_CHECKPOINT
    assert {"config.json", "model.safetensors", "scvla_hf_backbone.json"} <= {p.name for p in ckpt.iterdir()}
    prompt_format = "processor" if arch == "paligemma" else "chat_template"  # PaliGemma has no chat template
    assert json.loads((ckpt / "scvla_hf_backbone.json").read_text())["prompt_format"] == prompt_format
    assert f"prompt format {prompt_format!r}" in log
    assert (ckpt / "model.safetensors").stat().st_size < 64 * 1024  # the adapters, not the model

    # Fine-tune from the checkpoint with --policy.path alone (the base comes from the config's folder).
    second = _run(train_command(synthetic_root, REPO_ID, tmp_path / "second", steps=2, batch_size=4,
                                policy_path=ckpt, log_freq=1))  # fmt: skip
    assert len(parse_train_log(second)) == 2 and "Missing key" not in second

    policy = SCVLAPolicy.from_pretrained(ckpt)
    pre, post = make_pre_post_processors(policy.config, pretrained_path=str(ckpt))
    obs = pre(env_observation(dataset, [0, 1], attempt=0))
    assert (
        obs["scvla.tokenizer_fingerprint"] == policy.tokenizer_fingerprint
    )  # the saved step reloads by name
    for i in range(2):
        text = obs["scvla.prompts"][i]["fast"]["text"]
        assert obs["scvla.prompts"][i]["fast"]["prompt_ids"] == policy.tokenizer.encode(text)
        result = policy.ask(prompts.FAST, text, policy.family_images(obs, prompts.FAST, i))
        assert result.parsed and prompts.POSE_GRAMMAR.parse(result.text) == result.values
    action = post(policy.select_action(obs))
    assert action.shape == (2, 9) and bool(torch.isfinite(action).all())
    assert not np.isnan(action.numpy()).any()


@pytest.mark.slow
def test_benchmark_gpu_example_runs_on_cpu_with_a_tiny_model(tiny_models, tmp_path):
    out = tmp_path / "bench.json"
    cmd = [
        sys.executable, str(REPO / "examples" / "benchmark_gpu.py"), f"--backbone={tiny_models['idefics3']}",
        "--device=cpu", "--steps=2", "--warmup=1", "--batch_size=2", "--decode_samples=2", "--image_size=64",
        "--num_success=4", "--threads=1", f"--output_json={out}",
    ]  # fmt: skip
    log = _run(cmd)
    results = json.loads(out.read_text())
    assert results["model_type"] == "idefics3" and results["base_dtype"] == "float32"
    train, decode = results["train"], results["decode"]
    assert train["step_s"] > 0 and train["peak_memory_mb"] > 0 and 0 < train["trainable_fraction"] < 1
    assert decode["parsed"] == 1.0 and decode["generated_tokens"] >= 9 and decode["answer_tokens_per_s"] > 0
    assert "| step s |" in log
