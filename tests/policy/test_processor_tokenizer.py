"""``scvla_tokenize_prompts``: the pre-processor tokenizes exactly as the policy would, and says with what."""

from __future__ import annotations

import json

import pytest
import torch

from lerobot_scvla.policy.processor_steps import PROMPTS
from lerobot_scvla.policy.processor_tokenizer import (
    ANSWER_GENERATED,
    ANSWER_IDS,
    PROMPT_IDS,
    TOKENIZER_FINGERPRINT,
    TokenizePromptsStep,
)
from lerobot_scvla.policy.text import pose_text, prompts
from lerobot_scvla.policy.tokenizer import WordTokenizer
from tests.policy.conftest import env_observation, raw_batch

STEP_NAME = "scvla_tokenize_prompts"


def _strip_ids(batch: dict) -> dict:
    """The batch a pre-processor saved before the step existed would give the policy."""
    out = dict(batch)
    out.pop(TOKENIZER_FINGERPRINT, None)
    out[PROMPTS] = [
        {
            family: {k: v for k, v in entry.items() if k not in (PROMPT_IDS, ANSWER_IDS, ANSWER_GENERATED)}
            for family, entry in frame.items()
        }
        for frame in batch[PROMPTS]
    ]
    return out


def test_every_family_gets_the_policys_own_ids(small_policy, dataset):
    policy, pre, _ = small_policy
    batch = pre(raw_batch(dataset, list(range(len(dataset)))))
    assert batch[TOKENIZER_FINGERPRINT] == policy.tokenizer_fingerprint
    seen = set()
    for frame in batch[PROMPTS]:
        for family, entry in frame.items():
            seen.add(family)
            assert entry[PROMPT_IDS] == policy.tokenizer.encode(entry["text"])
            if entry["answer"] is None:
                assert ANSWER_IDS not in entry
                continue
            ids, generated = policy.grammars[family].answer_ids(entry["answer"])
            assert entry[ANSWER_IDS] == ids and entry[ANSWER_GENERATED] == generated
            assert ids[-1] == policy.tokenizer.eos_id and generated[-1] is False
    assert seen == {prompts.FAST, prompts.DETECT, prompts.CAUSE, prompts.CORRECT}


def test_the_loss_is_the_same_with_and_without_the_steps_ids(small_policy, dataset):
    policy, pre, _ = small_policy
    batch = pre(raw_batch(dataset, list(range(8))))
    policy.train()
    policy.seed_family_sampling(3)
    with_ids, _ = policy.forward(batch)
    policy.seed_family_sampling(3)
    without, _ = policy.forward(_strip_ids(batch))
    assert torch.equal(with_ids, without)


def test_the_fast_pose_is_the_same_with_and_without_the_steps_ids(small_policy, dataset):
    policy, pre, _ = small_policy
    obs = pre(env_observation(dataset, [0, 1], attempt=0))
    assert all(PROMPT_IDS in frame[prompts.FAST] for frame in obs[PROMPTS])
    policy.reset()
    a = policy.select_action(obs)
    policy.reset()
    b = policy.select_action(_strip_ids(obs))
    assert torch.equal(a, b)


def test_the_saved_step_carries_the_vocabulary(small_policy, dataset, tmp_path):
    """A reloaded pre-processor tokenizes with the saved vocabulary, not with the code's current default."""
    from lerobot.processor import PolicyProcessorPipeline

    _, pre, _ = small_policy
    pre.save_pretrained(tmp_path)
    saved = json.loads((tmp_path / "policy_preprocessor.json").read_text())
    entry = next(s for s in saved["steps"] if s["registry_name"] == STEP_NAME)
    assert entry["config"] == {
        "backbone": "tiny",
        "chat_template": "",
        "trust_remote_code": False,
        "revision": "",
    }
    assert entry.get("state_file")

    extra = WordTokenizer([*WordTokenizer.default().tokens, " zzzunseenword"])
    step = TokenizePromptsStep()
    step.load_state_dict(TokenizePromptsStep(tokenizer=extra).state_dict())
    assert step.tokenizer.encode(" zzzunseenword") == [extra.vocab_size - 1]

    reloaded = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    step2 = next(s for s in reloaded.steps if isinstance(s, TokenizePromptsStep))
    assert step2.tokenizer.tokens == WordTokenizer.default().tokens
    assert step2.fingerprint == next(s for s in pre.steps if isinstance(s, TokenizePromptsStep)).fingerprint


def test_ids_of_another_vocabulary_are_refused(small_policy, dataset):
    policy, pre, _ = small_policy
    other = TokenizePromptsStep(tokenizer=WordTokenizer([*WordTokenizer.default().tokens, " extra"]))
    batch = pre(raw_batch(dataset, [0, 1]))
    batch[TOKENIZER_FINGERPRINT] = other.fingerprint
    with pytest.raises(ValueError, match="another vocabulary.*same checkpoint"):
        policy.forward(batch)


def test_the_answer_layout_is_read_from_the_answer():
    """A 9-float checkpoint's step fine-tuned on 7-DoF data (``--policy.path``) tokenizes 10-value answers."""
    step = TokenizePromptsStep()
    nine = prompts.pose_answer([1] * 9)
    ten = prompts.pose_answer([1] * 9 + [pose_text.BIN_MAX])
    assert len(ten) == 10
    ids9, _ = step.answer_ids(prompts.FAST, list(nine))
    ids10, _ = step.answer_ids(prompts.FAST, list(ten))
    assert len(ids10) > len(ids9)
    gripper = prompts.family_grammars(True)[prompts.FAST]
    from lerobot_scvla.policy.decoding import CompiledGrammar

    assert ids10 == CompiledGrammar.compile(gripper, step.tokenizer).answer_ids(list(ten))[0]
    with pytest.raises(ValueError, match="has 3 values.*9 floats, or 10"):
        step.answer_ids(prompts.FAST, ["1", "2", "3"])


def test_an_old_pipeline_without_the_step_still_trains(small_policy, dataset, tmp_path):
    """Pre-processors saved before the step (every earlier checkpoint) load, and the policy tokenizes."""
    from lerobot.processor import PolicyProcessorPipeline

    policy, pre, _ = small_policy
    pre.save_pretrained(tmp_path)
    path = tmp_path / "policy_preprocessor.json"
    saved = json.loads(path.read_text())
    saved["steps"] = [s for s in saved["steps"] if s["registry_name"] != STEP_NAME]
    path.write_text(json.dumps(saved))
    old = PolicyProcessorPipeline.from_pretrained(tmp_path, config_filename="policy_preprocessor.json")
    batch = old(raw_batch(dataset, list(range(8))))
    assert TOKENIZER_FINGERPRINT not in batch
    policy.train()
    policy.seed_family_sampling(5)
    a, _ = policy.forward(batch)
    policy.seed_family_sampling(5)
    b, _ = policy.forward(pre(raw_batch(dataset, list(range(8)))))
    assert torch.equal(a, b)
