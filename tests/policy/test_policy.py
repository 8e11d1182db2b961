import json

import numpy as np
import pytest
import torch

from lerobot_scvla import pose as pose_lib
from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy
from lerobot_scvla.policy.text import prompts
from lerobot_scvla.policy.tokenizer import TOKENIZER_FILE
from lerobot_scvla.rollout_log import PolicyAttemptRecord, read_records
from tests.policy.conftest import env_observation, make_small_policy, raw_batch


def test_forward_loss_on_answer_tokens_and_backward(small_policy, dataset):
    policy, pre, _ = small_policy
    policy.train()
    batch = pre(raw_batch(dataset, list(range(8))))
    loss, info = policy.forward(batch)
    assert torch.isfinite(loss) and loss.requires_grad
    loss.backward()
    assert any(p.grad is not None for p in policy.get_optim_params())
    assert {"answer_loss", "literal_loss", "answer_token_acc"} <= set(info)
    per_frame, _ = policy.forward(batch, reduction="none")
    assert per_frame.shape == (8,)
    policy.zero_grad()


def test_family_weights_select_the_prompts(dataset):
    policy, pre, _ = make_small_policy(
        dataset, cofinetune={"detect_weight": 0, "cause_weight": 0, "correct_weight": 0}
    )
    batch = pre(raw_batch(dataset, list(range(len(dataset)))[-8:]))
    _, info = policy.forward(batch)
    assert "loss_fast" in info and not {"loss_detect", "loss_cause", "loss_correct"} & set(info)


def test_detect_balance_gives_yes_and_no_equal_weight(dataset):
    from collections import Counter

    from tests.policy.conftest import frame_indices

    policy, pre, _ = make_small_policy(
        dataset, cofinetune={"fast_weight": 0, "cause_weight": 0, "correct_weight": 0}
    )
    idx = frame_indices(dataset)
    failures = [i for k, v in idx.items() if k != "success" for i in v]
    batch = pre(raw_batch(dataset, idx["success"][:3] + failures[:1]))
    policy.train()
    policy.config.cofinetune.detect_balance = False
    plain, _ = policy.forward(batch, reduction="none")
    policy.config.cofinetune.detect_balance = True
    policy.reset_detect_balance()
    balanced, _ = policy.forward(batch, reduction="none")
    weights = torch.tensor([4 / 6, 4 / 6, 4 / 6, 4 / 2])  # 3 yes, 1 no: each class weighs half in total
    torch.testing.assert_close(balanced.detach(), plain.detach() * weights)
    assert policy.detect_answer_counts == Counter({prompts.YES: 3, prompts.NO: 1})


def test_cause_balance_gives_each_cause_equal_weight(dataset):
    from tests.policy.conftest import frame_indices

    policy, pre, _ = make_small_policy(
        dataset,
        cofinetune={"fast_weight": 0, "detect_weight": 0, "correct_weight": 0, "detect_balance": False},
    )
    idx = frame_indices(dataset)
    pick = idx["position"][:2] + idx["rotation"][:1]  # 2 position, 1 rotation: only cause rows
    batch = pre(raw_batch(dataset, pick))
    policy.train()
    plain, _ = policy.forward(batch, reduction="none")
    assert not policy.config.cofinetune.cause_balance  # off by default
    policy.config.cofinetune.cause_balance = True
    policy.reset_detect_balance()
    balanced, _ = policy.forward(batch, reduction="none")
    weights = torch.tensor([3 / 6, 3 / 6, 3 / 3])  # seen / (3 causes x seen[answer])
    torch.testing.assert_close(balanced.detach(), plain.detach() * weights)


def test_literal_tokens_only_weigh_in_with_their_weight(dataset):
    policy, pre, _ = make_small_policy(
        dataset,
        cofinetune={"literal_loss_weight": 0.0, "detect_weight": 0, "cause_weight": 0, "correct_weight": 0},
    )
    batch = pre(raw_batch(dataset, [0, 1]))
    loss, info = policy.forward(batch)
    assert loss.item() == pytest.approx(info["answer_loss"], rel=1e-5)


def test_finetune_modes_and_parameter_groups(dataset):
    full, _, _ = make_small_policy(dataset)
    counts = full.parameter_counts()
    assert counts["vision"] == 0 and counts["vision_total"] > 3_000_000  # the frozen ImageNet encoder
    trainable = {id(p) for p in full.get_optim_params()}
    groups = full.backbone.parameter_groups()
    assert all(id(p) not in trainable for p in groups["adapters"])
    assert all(id(p) in trainable for p in groups["language_model"])
    adapters, _, _ = make_small_policy(dataset, adapters={"finetune_mode": "adapters"})
    assert {id(p) for p in adapters.get_optim_params()} == {
        id(p) for p in adapters.backbone.parameter_groups()["adapters"]
    }


def test_select_action_fast_then_slow_then_stop(dataset, tmp_path):
    log = tmp_path / "policy.jsonl"
    policy, pre, post = make_small_policy(dataset, rollout_log=str(log), slow={"max_corrections": 2})
    obs0 = env_observation(dataset, [0, 1], attempt=0)
    a0 = policy.select_action(pre(obs0))
    assert a0.shape == (2, 9) and torch.isfinite(a0).all()
    assert not np.any(pose_lib.is_stop(post(a0).numpy()))
    # Force "not done" so the slow system corrects, then runs out of corrections.
    policy.slow_system.detect = lambda obs, pose: False  # type: ignore[method-assign]
    for attempt in (1, 2):
        obs = env_observation(dataset, [0, 1], attempt=attempt)
        obs["observation.attempt.pose"] = post(a0)
        act = policy.select_action(pre(obs))
        assert torch.isfinite(act).all()
    state = policy.episode_state(0)
    assert state is not None and state.corrections == 2 and state.cause is not None
    act = policy.select_action(pre(env_observation(dataset, [0, 1], attempt=3)))
    assert torch.isnan(act).all()
    assert torch.equal(post(act), torch.zeros(2, 9))
    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    assert [r.system for r in records] == ["fast"] * 2 + ["slow"] * 4 + ["stop"] * 2
    assert [r.decision for r in records] == (
        ["fast pose"] * 2 + ["correction 1"] * 2 + ["correction 2"] * 2 + ["out of corrections"] * 2
    )
    assert prompts.CORRECT in records[2].prompts and records[2].expert_calls
    policy.reset()
    assert policy.episode_state(0) is None


def test_fast_resample_samples_the_fast_prompt_within_the_budget(dataset, tmp_path):
    """The "Fast x(n+1)" baseline: no slow system, the fast prompt sampled again on each later attempt."""
    log = tmp_path / "policy.jsonl"
    policy, pre, _ = make_small_policy(
        dataset,
        rollout_log=str(log),
        ablations={"slow_system": "fast_resample", "resample_temperature": 5.0},
        slow={"max_corrections": 2},
    )
    policy.slow_system.detect = None  # type: ignore[method-assign]  (never asked)
    acts = [policy.select_action(pre(env_observation(dataset, [0], attempt=a))) for a in range(4)]
    assert all(torch.isfinite(a).all() for a in acts[:3]) and torch.isnan(acts[3]).all()
    assert len({tuple(a[0].tolist()) for a in acts[:3]}) >= 2  # sampled at temperature 5: poses differ
    records = [r for r in read_records(log) if isinstance(r, PolicyAttemptRecord)]
    assert [r.system for r in records] == ["fast", "fast_resample", "fast_resample", "stop"]
    assert [r.decision for r in records] == ["fast pose", "resample 1", "resample 2", "out of resamples"]
    assert all(set(r.prompts) == {prompts.FAST} for r in records[:3])


def test_detected_success_sends_the_stop_action(dataset):
    policy, pre, post = make_small_policy(dataset)
    policy.slow_system.detect = lambda obs, pose: True  # type: ignore[method-assign]
    act = policy.select_action(pre(env_observation(dataset, [3], attempt=1)))
    assert pose_lib.is_stop(post(act)[0].numpy())


def test_save_load_round_trip_gives_identical_outputs(dataset, tmp_path):
    policy, pre, _ = make_small_policy(dataset, adapters={"ema_decay": 0.9})
    policy.train()
    opt = torch.optim.AdamW(policy.get_optim_params(), lr=1e-3)
    batch = pre(raw_batch(dataset, list(range(8))))
    for _ in range(2):
        loss, _ = policy.forward(batch)
        loss.backward()
        opt.step()
        opt.zero_grad()
        policy.update()
    assert int(policy.ema.initialized) == 1 and int(policy.ema.num_updates) == 2
    policy.save_pretrained(tmp_path)
    assert (tmp_path / TOKENIZER_FILE).is_file() and (tmp_path / "model.safetensors").is_file()
    assert json.loads((tmp_path / "config.json").read_text())["type"] == "scvla"
    loaded = SCVLAPolicy.from_pretrained(tmp_path)
    assert loaded.tokenizer.fingerprint == policy.tokenizer.fingerprint
    for a, b in zip(policy.state_dict().values(), loaded.state_dict().values(), strict=True):
        torch.testing.assert_close(a, b)
    obs = pre(env_observation(dataset, [0, 1, 2], attempt=0))
    policy.reset()
    torch.testing.assert_close(policy.select_action(obs), loaded.select_action(obs))
    policy.eval()
    loaded.eval()
    policy.seed_family_sampling(0)
    loaded.seed_family_sampling(0)
    with torch.no_grad():
        torch.testing.assert_close(policy.forward(batch)[0], loaded.forward(batch)[0])


def test_ema_weights_are_used_for_inference(dataset):
    policy, pre, _ = make_small_policy(dataset, adapters={"ema_decay": 0.5})
    param = policy.get_optim_params()[0]
    policy.update()  # the first update copies
    with torch.no_grad():
        param.add_(1.0)
    before = param.detach().clone()
    with policy.inference_weights():
        assert not torch.equal(param, before)
    assert torch.equal(param, before)


def test_loaded_checkpoint_keeps_its_own_vocabulary(dataset, tmp_path, monkeypatch):
    from lerobot_scvla.policy import tokenizer as tokenizer_module

    policy, _, _ = make_small_policy(dataset)
    policy.save_pretrained(tmp_path)
    saved = policy.tokenizer.tokens
    # A later version of the word lists must not change an old checkpoint's ids.
    original = tokenizer_module.default_vocabulary
    monkeypatch.setattr(tokenizer_module, "default_vocabulary", lambda: [*original(), " zzzextra"])
    assert tokenizer_module.WordTokenizer.default().tokens != saved
    loaded = SCVLAPolicy.from_pretrained(tmp_path)
    assert loaded.tokenizer.tokens == saved
    data = json.loads((tmp_path / TOKENIZER_FILE).read_text())
    assert data["fingerprint"] == policy.tokenizer.fingerprint


def test_more_corrections_than_the_env_allows_is_an_error(dataset):
    policy, pre, _ = make_small_policy(dataset, slow={"max_corrections": 3})
    obs = env_observation(dataset, [0], attempt=0)
    obs["observation.attempt.max"] = torch.full((1, 1), 2.0)
    with pytest.raises(ValueError, match="max_corrections"):
        policy.select_action(pre(obs))


def test_from_pretrained_from_a_hub_repo_fetches_the_tokenizer(dataset, tmp_path, monkeypatch):
    """A Hub repo id (no local folder): every file, the tokenizer included, comes from hf_hub_download."""
    import huggingface_hub
    import lerobot.configs.policies
    import lerobot.policies.pretrained

    policy, pre, _ = make_small_policy(dataset)
    policy.save_pretrained(tmp_path / "repo")
    fetched = []

    def fake_download(repo_id, filename, **kwargs):
        assert repo_id == "someone/scvla-tiny"
        fetched.append(filename)
        return str(tmp_path / "repo" / filename)

    for module in (huggingface_hub, lerobot.configs.policies, lerobot.policies.pretrained):
        monkeypatch.setattr(module, "hf_hub_download", fake_download)
    loaded = SCVLAPolicy.from_pretrained("someone/scvla-tiny")
    assert set(fetched) == {"config.json", "model.safetensors", TOKENIZER_FILE}
    obs = pre(env_observation(dataset, [0], attempt=0))
    torch.testing.assert_close(policy.select_action(obs), loaded.select_action(obs))


def test_soft_bin_targets_reduce_to_cross_entropy_when_narrow(dataset):
    plain, pre, _ = make_small_policy(
        dataset, cofinetune={"detect_weight": 0, "cause_weight": 0, "correct_weight": 0}
    )
    narrow, _, _ = make_small_policy(
        dataset,
        cofinetune={"detect_weight": 0, "cause_weight": 0, "correct_weight": 0},
        ablations={"bin_label_sigma": 1e-3},
    )
    wide, _, _ = make_small_policy(
        dataset,
        cofinetune={"detect_weight": 0, "cause_weight": 0, "correct_weight": 0},
        ablations={"bin_label_sigma": 2.0},
    )
    batch = pre(raw_batch(dataset, [0, 1, 2]))
    with torch.no_grad():
        a, b, c = plain.forward(batch)[0], narrow.forward(batch)[0], wide.forward(batch)[0]
    torch.testing.assert_close(a, b)
    assert torch.isfinite(c) and not torch.isclose(a, c)


def test_select_action_with_ema_under_inference_mode(dataset):
    """lerobot-eval calls select_action inside torch.inference_mode()."""
    policy, pre, _ = make_small_policy(dataset, adapters={"ema_decay": 0.99})
    policy.update()
    obs = pre(env_observation(dataset, [0], attempt=0))
    with torch.inference_mode():
        act = policy.select_action(obs)
    assert torch.isfinite(act).all()
    policy.train()
    loss, _ = policy.forward(pre(raw_batch(dataset, [0, 1])))
    loss.backward()  # the weights are still ordinary (not inference) tensors
