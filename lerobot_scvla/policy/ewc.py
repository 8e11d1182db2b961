"""Elastic weight consolidation (EWC): a quadratic pull towards the old weights, weighted by their Fisher.

EWC (Kirkpatrick et al., 2017; one of the paper's Appendix D comparisons) estimates, on the *original*
training data, how much each trainable weight matters (the diagonal of the Fisher information: the mean
squared gradient of the loss), and adds ``Σ F_i (θ_i − θ*_i)²`` to every later fine-tune's loss, θ* the
weights before continual learning began. :func:`estimate_fisher` writes ``θ*`` and ``F`` of the trainable
parameters into one safetensors file; :class:`EWCPenalty` reads it back beside the policy (never into its
checkpoint).
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

ANCHOR = "anchor."
FISHER = "fisher."


def estimate_fisher(policy: Any, batches: Iterable[dict[str, Any]], path: str | Path) -> dict[str, float]:
    """Writes the trainable weights (θ*) and their diagonal Fisher on ``batches`` to ``path``.

    Args:
        policy: an SC-VLA policy in the training set-up the fine-tunes use (its trainable parameters are the
            ones EWC protects).
        batches: pre-processed batches of the original training data.
        path: the safetensors file to write.

    Returns:
        ``{"batches": n, "parameters": count, "fisher_mean": mean F}``.

    Raises:
        ValueError: if no batch gave a loss.
    """
    from safetensors.torch import save_file

    named = [(n, p) for n, p in policy.named_parameters() if p.requires_grad]
    fisher = {n: torch.zeros_like(p, dtype=torch.float32) for n, p in named}
    policy.train()
    count = 0
    for batch in batches:
        policy.zero_grad(set_to_none=True)
        loss, _ = policy.forward(batch)
        if not loss.requires_grad:
            continue
        loss.backward()
        for name, param in named:
            if param.grad is not None:
                fisher[name] += param.grad.detach().float().square()
        count += 1
    policy.zero_grad(set_to_none=True)
    if count == 0:
        raise ValueError("EWC's Fisher estimate got no loss from the original data (no trainable frame).")
    tensors = {FISHER + n: (f / count).contiguous() for n, f in fisher.items()}
    tensors.update({ANCHOR + n: p.detach().float().clone().contiguous() for n, p in named})
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(path))
    mean = float(torch.cat([f.flatten() for f in fisher.values()]).mean() / count) if fisher else 0.0
    return {"batches": count, "parameters": sum(p.numel() for _, p in named), "fisher_mean": mean}


class EWCPenalty:
    """``Σ F (θ − θ*)²`` over the parameters of an EWC file (see :func:`estimate_fisher`).

    Args:
        path: the file.

    Raises:
        FileNotFoundError: if it does not exist.
    """

    def __init__(self, path: str | Path):
        from safetensors.torch import load_file

        self.path = Path(path)
        if not self.path.is_file():
            raise FileNotFoundError(f"--policy.cofinetune.ewc_state={self.path} does not exist.")
        tensors = load_file(str(self.path))
        self.names = [k[len(ANCHOR) :] for k in tensors if k.startswith(ANCHOR)]
        self.anchor = {n: tensors[ANCHOR + n] for n in self.names}
        self.fisher = {n: tensors[FISHER + n] for n in self.names}

    def __call__(self, policy: Any) -> Tensor:
        """The penalty of ``policy``'s current weights (a scalar that carries gradients).

        Raises:
            KeyError: if the policy lacks a parameter of the file (another model).
        """
        params = dict(policy.named_parameters())
        missing = [n for n in self.names if n not in params]
        if missing:
            raise KeyError(f"{self.path} protects parameters this policy does not have: {missing[:3]} ...")
        total: Tensor | None = None
        for name in self.names:
            param = params[name]
            anchor = self.anchor[name].to(param.device)
            fisher = self.fisher[name].to(param.device)
            term = (fisher * (param.float() - anchor).square()).sum()
            total = term if total is None else total + term
        return total if total is not None else torch.zeros(())
