"""Elastic weight consolidation: the Fisher estimate and the penalty beside the policy."""

from __future__ import annotations

import pytest
import torch

from lerobot_scvla.policy.ewc import ANCHOR, FISHER, EWCPenalty, estimate_fisher
from tests.policy.conftest import frame_indices, make_small_policy, raw_batch


def test_fisher_and_penalty(dataset, tmp_path):
    from safetensors.torch import load_file

    policy, pre, _ = make_small_policy(dataset)
    idx = frame_indices(dataset)["success"]
    batches = [pre(raw_batch(dataset, idx[i : i + 2])) for i in (0, 2)]
    path = tmp_path / "ewc.safetensors"
    figures = estimate_fisher(policy, batches, path)
    assert figures["batches"] == 2 and figures["fisher_mean"] > 0
    saved = load_file(str(path))
    trainable = {n for n, p in policy.named_parameters() if p.requires_grad}
    assert {k[len(ANCHOR) :] for k in saved if k.startswith(ANCHOR)} == trainable
    assert all(float(saved[FISHER + n].min()) >= 0 for n in trainable)
    penalty = EWCPenalty(path)
    assert float(penalty(policy)) == pytest.approx(0.0, abs=1e-12)  # at the anchor
    name = next(iter(trainable))
    param = dict(policy.named_parameters())[name]
    with torch.no_grad():
        param.add_(0.1)
    value = penalty(policy)
    expected = float((saved[FISHER + name] * 0.01).sum())
    assert float(value) == pytest.approx(expected, rel=1e-3)
    value.backward()
    assert param.grad is not None and float(param.grad.abs().sum()) > 0 or expected == 0


def test_the_policy_adds_the_penalty_when_training(dataset, tmp_path):
    policy, pre, _ = make_small_policy(dataset)
    batch = pre(raw_batch(dataset, frame_indices(dataset)["success"][:2]))
    path = tmp_path / "ewc.safetensors"
    estimate_fisher(policy, [batch], path)
    with torch.no_grad():
        for p in policy.get_optim_params():
            p.add_(0.05)
    policy.train()

    def loss(weight: float) -> float:
        policy.config.cofinetune.ewc_weight = weight
        policy.config.cofinetune.ewc_state = str(path)
        policy.seed_family_sampling(0)
        with torch.no_grad():
            return float(policy.forward(batch)[0])

    base = loss(0.0)
    assert loss(1000.0) > base
    assert float(EWCPenalty(path)(policy)) * 1000.0 == pytest.approx(loss(1000.0) - base, rel=1e-3)


def test_ewc_needs_its_state_and_cpl_its_original_data():
    from lerobot_scvla.cpl.configuration_cpl import CPLConfig, CPLPolicyConfig
    from lerobot_scvla.policy.configuration_blocks import CoFinetuneConfig

    with pytest.raises(ValueError, match="ewc_state"):
        CoFinetuneConfig(ewc_weight=1.0)
    with pytest.raises(ValueError, match="replay_dataset"):
        CPLConfig(method="ewc", output_dir="x", policy=CPLPolicyConfig(path="y")).validate_paths()
    with pytest.raises(FileNotFoundError, match="ewc_state"):
        EWCPenalty("/nonexistent/ewc.safetensors")
