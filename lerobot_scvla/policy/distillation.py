"""Learning without forgetting (LwF): the answers of a frozen reference model as soft targets.

Continual learning's LwF (Li & Hoiem, 2016; one of the paper's Appendix D comparisons) keeps a model close
to what it was by distilling the old model's outputs on the *new* data into the model being fine-tuned. Here
the reference is a saved SC-VLA checkpoint (CPL's round-0 model); on every training batch it scores the same
answers, and the loss adds ``T² · KL(softmax(ref / T) || softmax(logits / T))`` over the answer's generated
tokens (the numbers and words the model chooses), weighted by ``--policy.cofinetune.lwf_weight``.

The reference lives beside the policy, not inside it: it is never saved into the policy's checkpoint.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor


def distillation_loss(logits: Tensor, reference: Tensor, mask: Tensor, temperature: float) -> Tensor:
    """Per row: the mean over ``mask``'s positions of ``T² · KL(softmax(ref / T) || softmax(logits / T))``.

    Args:
        logits: ``(B, L, V)`` the model's logits.
        reference: ``(B, L, V)`` the reference's logits for the same tokens.
        mask: ``(B, L)`` the positions that count.
        temperature: T > 0.
    """
    t = float(temperature)
    log_p = F.log_softmax(logits.float() / t, dim=-1)
    log_q = F.log_softmax(reference.float() / t, dim=-1)
    kl = (log_q.exp() * (log_q - log_p)).sum(-1) * (t * t)
    mask = mask.to(kl.dtype)
    return (kl * mask).sum(1) / mask.sum(1).clamp(min=1)


class ReferenceModel:
    """A frozen SC-VLA checkpoint whose backbone scores answers (loaded on first use).

    Args:
        path: the reference ``pretrained_model`` folder; its inference weights (its EMA's, if it has one)
            are the ones distilled.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._backbone: Any = None

    def backbone(self, device: torch.device) -> Any:
        """The reference's backbone on ``device``, in eval mode, without gradients.

        Raises:
            FileNotFoundError: if the reference checkpoint does not exist.
        """
        if self._backbone is None:
            if not (self.path / "config.json").is_file():
                raise FileNotFoundError(
                    f"--policy.cofinetune.lwf_reference={self.path} is not a checkpoint (no config.json)."
                )
            from lerobot_scvla.policy.modeling_scvla import SCVLAPolicy

            reference = SCVLAPolicy.from_pretrained(self.path)
            if reference.ema is not None and bool(reference.ema.initialized):
                reference.ema.copy_to_model()
            reference.eval()
            for param in reference.parameters():
                param.requires_grad_(False)
            self._backbone = reference.backbone
        return self._backbone.to(device)

    @torch.no_grad()
    def answer_logits(self, device: torch.device, *args: Any) -> Tensor:
        """The reference's teacher-forced logits (the backbone's ``answer_logits`` arguments)."""
        return self.backbone(device).answer_logits(*args)
