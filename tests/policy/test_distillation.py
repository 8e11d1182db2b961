"""Learning without forgetting: the distillation term and the frozen reference beside the policy."""

from __future__ import annotations

import pytest
import torch

from lerobot_scvla.policy.distillation import distillation_loss
from tests.policy.conftest import frame_indices, make_small_policy, raw_batch


def test_distillation_is_zero_for_equal_logits_and_positive_otherwise():
    logits = torch.randn(2, 5, 7)
    mask = torch.tensor([[1, 1, 0, 0, 0], [1, 1, 1, 1, 1]], dtype=torch.bool)
    torch.testing.assert_close(distillation_loss(logits, logits, mask, 2.0), torch.zeros(2))
    other = logits.clone()
    other[0, 3, 1] += 5.0  # outside row 0's mask: no effect there
    torch.testing.assert_close(distillation_loss(logits, other, mask, 2.0)[0], torch.tensor(0.0))
    other[1, 0, 2] += 5.0
    assert float(distillation_loss(logits, other, mask, 2.0)[1]) > 0


def test_lwf_pulls_towards_the_reference_and_is_never_saved(dataset, tmp_path):
    from safetensors.torch import load_file

    policy, pre, _ = make_small_policy(dataset)
    reference = tmp_path / "reference"
    policy.save_pretrained(reference)
    policy.config.cofinetune.lwf_weight = 1.0
    policy.config.cofinetune.lwf_reference = str(reference)
    batch = pre(raw_batch(dataset, frame_indices(dataset)["success"][:2]))
    policy.train()

    def loss(weight: float) -> float:
        policy.config.cofinetune.lwf_weight = weight
        policy.seed_family_sampling(0)
        with torch.no_grad():
            return float(policy.forward(batch)[0])

    # At the reference's own weights the distillation term is zero ...
    assert loss(1.0) == pytest.approx(loss(0.0), abs=1e-5)
    with torch.no_grad():
        for p in policy.get_optim_params():
            p.add_(0.05 * torch.randn_like(p))  # move away from the reference
    # ... and away from them it is positive.
    assert loss(1.0) > loss(0.0) + 1e-4
    policy.config.cofinetune.lwf_weight = 1.0
    policy.seed_family_sampling(0)
    loss, _ = policy.forward(batch)
    loss.backward()
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in policy.get_optim_params())
    policy.save_pretrained(tmp_path / "after")
    saved = load_file(str(tmp_path / "after" / "model.safetensors"))
    assert set(saved) == set(load_file(str(reference / "model.safetensors")))  # no reference tensors inside


def test_lwf_needs_a_reference():
    from lerobot_scvla.policy.configuration_blocks import CoFinetuneConfig

    with pytest.raises(ValueError, match="lwf_reference"):
        CoFinetuneConfig(lwf_weight=1.0)
