"""The answer loss's parts beside plain cross-entropy: soft pose-bin targets and the logged training metrics.

Both read ``(rows, answer length)`` tensors of the policy's teacher-forced answers: ``targets`` (token ids,
``IGNORE`` past an answer's end) and ``gen_mask`` (the generated slot tokens).
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from lerobot_scvla.policy.text import pose_text, prompts


def _bin_lookup(bin_token_ids: Sequence[int], width: int, fill: int, values: Tensor) -> Tensor:
    """A table ``token id -> values[k]`` for the bin tokens, ``fill`` elsewhere."""
    ids = torch.as_tensor(list(bin_token_ids), device=values.device)
    size = max(width, int(ids.max()) + 1)
    lookup = torch.full((size,), fill, dtype=torch.long, device=values.device)
    lookup[ids] = values
    return lookup


def soft_bin_loss(
    logits: Tensor, targets: Tensor, gen_mask: Tensor, ce: Tensor, bin_token_ids: Sequence[int], sigma: float
) -> Tensor:
    """Replaces the loss of generated bin tokens by cross-entropy against a Gaussian over nearby bins.

    Args:
        logits: ``(rows, length, vocab)``.
        targets: ``(rows, length)`` token ids.
        gen_mask: ``(rows, length)`` generated tokens.
        ce: ``(rows, length)`` per-token cross-entropy, returned with the bin tokens' entries replaced.
        bin_token_ids: the single token of each pose bin, ``BIN_MIN`` first.
        sigma: the Gaussian's width in bins (``--policy.ablations.bin_label_sigma``).
    """
    bin_ids = torch.as_tensor(list(bin_token_ids), device=logits.device)
    lookup = _bin_lookup(
        bin_token_ids, logits.shape[-1], -1, torch.arange(len(bin_ids), device=logits.device)
    )
    target_bin = lookup[targets.clamp(min=0)]
    sel = gen_mask & (target_bin >= 0)
    if not bool(sel.any()):
        return ce
    logp = torch.log_softmax(logits[sel].float(), dim=-1)[:, bin_ids]
    grid = torch.arange(len(bin_ids), device=logits.device, dtype=torch.float32)
    soft = torch.exp(-0.5 * ((grid[None] - target_bin[sel][:, None].float()) / sigma) ** 2)
    soft = soft / soft.sum(-1, keepdim=True)
    out = ce.clone()
    out[sel] = -(soft * logp).sum(-1)
    return out


def answer_metrics(
    logits: Tensor,
    targets: Tensor,
    gen_mask: Tensor,
    gen_loss: Tensor,
    lit_loss: Tensor,
    families: list[str],
    bin_token_ids: Sequence[int] | None,
) -> dict[str, float]:
    """``answer_loss``, ``literal_loss``, ``answer_token_acc``, ``loss_<family>`` and ``pose_bin_mae``.

    Args:
        logits: ``(rows, length, vocab)``.
        targets: ``(rows, length)`` token ids.
        gen_mask: ``(rows, length)`` generated tokens.
        gen_loss: ``(rows,)`` mean loss of the generated tokens.
        lit_loss: ``(rows,)`` mean loss of the literal tokens and the end token.
        families: each row's prompt family.
        bin_token_ids: the bins' single tokens (``None``: a tokenizer that splits bins; no ``pose_bin_mae``).
    """
    with torch.no_grad():
        pred = logits.argmax(-1)
        correct = (pred == targets) & gen_mask
        info: dict[str, float] = {
            "answer_loss": float(gen_loss.mean()),
            "literal_loss": float(lit_loss.mean()),
            "answer_token_acc": float(correct.sum() / gen_mask.sum().clamp(min=1)),
        }
        # Under DDP (accelerate launch) LeRobot reduces the logged metrics across ranks by position: every
        # rank must log the same keys in the same order, so an absent family logs 0 there.
        distributed = torch.distributed.is_available() and torch.distributed.is_initialized()
        for family in prompts.FAMILIES:
            sel = [j for j, f in enumerate(families) if f == family]
            if sel:
                info[f"loss_{family}"] = float(gen_loss[sel].mean())
            elif distributed:
                info[f"loss_{family}"] = 0.0
        pose_rows = [j for j, f in enumerate(families) if f in (prompts.FAST, prompts.CORRECT)]
        if distributed and not pose_rows and bin_token_ids is not None:
            info["pose_bin_mae"] = 0.0
        if pose_rows and bin_token_ids is not None:
            bin_ids = torch.as_tensor(list(bin_token_ids), device=logits.device)
            sub = logits[pose_rows][..., bin_ids].argmax(-1) + pose_text.BIN_MIN
            bins = torch.arange(pose_text.BIN_MIN, pose_text.BIN_MAX + 1, device=logits.device)
            lookup = _bin_lookup(bin_token_ids, logits.shape[-1], 0, bins)
            tgt_bins = lookup[targets[pose_rows].clamp(min=0)]
            mask = gen_mask[pose_rows]
            err = (sub - tgt_bins).abs().float()
            info["pose_bin_mae"] = float((err * mask).sum() / mask.sum().clamp(min=1))
    return info


__all__ = ["answer_metrics", "soft_bin_loss"]
