"""Training of the position expert on builder datasets (``scvla-train-position-expert``).

Usage::

    scvla-build-dataset --repo_id=local/experts_train --root=outputs/data/experts_train --task=seen \
        --num_success=320 --num_failure=320 --corrections_per_failure=1
    scvla-train-position-expert --dataset.repo_id=local/experts_train \
        --dataset.root=outputs/data/experts_train --output_dir=outputs/experts/position --steps=600

The loss is a class-balanced binary cross-entropy over the valid pixels against the dense affordance labels
(each image's positives and negatives weigh half each), plus ``sparse_weight`` times the cross-entropy at the
executed contacts (:mod:`lerobot_scvla.experts.position_data`). Inputs are computed once per scene; each step
draws a batch, mirrors half of it left-right and jitters the colours. A held-out share of the scenes gives the
validation loss and top-1 / top-5 hit rates (the checkpoint is also saved at each validation, so an
interrupted run keeps its last one). The output folder holds the checkpoint (``config.json``,
``model.safetensors``), ``train_log.jsonl`` (one line per logged step) and ``train_info.json``.
"""

from __future__ import annotations

import json
import logging
import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.nn import functional as F

from lerobot_scvla.experts.configuration_position import PositionExpertConfig
from lerobot_scvla.experts.features import flip_horizontal, network_input, task_vector, task_words
from lerobot_scvla.experts.metrics import hit_rates
from lerobot_scvla.experts.position import PositionExpert
from lerobot_scvla.experts.position_data import PositionSample, load_position_samples

logger = logging.getLogger(__name__)


@dataclass
class PositionDatasetConfig:
    """Where the training data is.

    Attributes:
        repo_id: the builder dataset's id.
        root: its folder.
        dense_labels: also learn the regenerated affordance masks (privileged, training only).
        max_scenes: use at most this many scenes (``None`` = all).
        folds: split the scenes into this many cross-fitting folds by object shape
            (:mod:`lerobot_scvla.experts.folds`; 0 = no folds).
        holdout_fold: with ``folds >= 2``, train on every fold but this one (the expert that relabels this
            fold's failures, ``scvla-relabel-dataset --fold_expert_paths``).
    """

    repo_id: str = "local/scvla_sapien"
    root: str | None = None
    dense_labels: bool = True
    max_scenes: int | None = None
    folds: int = 0
    holdout_fold: int = -1

    def __post_init__(self) -> None:
        from lerobot_scvla.experts.folds import check_fold

        check_fold(self.folds, self.holdout_fold)


@dataclass
class TrainPositionExpertConfig:
    """``scvla-train-position-expert``.

    Attributes:
        dataset: the training data.
        model: the network (its ``task_vocab`` is filled from the data's tasks when empty).
        output_dir: where the checkpoint is written.
        overwrite: replace an existing checkpoint in ``output_dir``.
        steps: optimizer steps.
        batch_size: scenes per step.
        lr: peak learning rate (AdamW, cosine decay after a 5 % warm-up).
        weight_decay: AdamW weight decay.
        sparse_weight: weight of the executed-contact loss.
        val_fraction: share of the scenes held out for validation (0 = none).
        eval_every: validate every this many steps (and at the end).
        log_every: log the training loss every this many steps.
        seed: seeds the split, the batches and the augmentation.
        device: torch device.
        num_threads: torch CPU threads (0 = torch's default).
    """

    dataset: PositionDatasetConfig = field(default_factory=PositionDatasetConfig)
    model: PositionExpertConfig = field(default_factory=PositionExpertConfig)
    output_dir: str = "outputs/experts/position"
    overwrite: bool = False
    steps: int = 600
    batch_size: int = 16
    lr: float = 3e-3
    weight_decay: float = 1e-4
    sparse_weight: float = 1.0
    val_fraction: float = 0.1
    eval_every: int = 200
    log_every: int = 25
    seed: int = 0
    device: str = "cpu"
    num_threads: int = 0

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1:
            raise ValueError("steps and batch_size must be >= 1.")
        if not 0.0 <= self.val_fraction < 1.0:
            raise ValueError(f"val_fraction must be in [0, 1), got {self.val_fraction}.")


@dataclass
class TrainResult:
    """What a training run produced.

    Attributes:
        checkpoint: the checkpoint folder.
        first_loss: the training loss of the first step.
        last_loss: the mean training loss of the last ``log_every`` steps.
        val: the last validation metrics (empty without a validation split).
        seconds: wall time of the optimization.
    """

    checkpoint: Path
    first_loss: float
    last_loss: float
    val: dict[str, float]
    seconds: float


@dataclass
class _Tensors:
    """A set of scenes as stacked tensors at the network's input size."""

    x: torch.Tensor  # (N, C, S, S)
    words: torch.Tensor  # (N, V)
    target: torch.Tensor  # (N, S, S) in [0, 1]; NaN-free
    has_mask: torch.Tensor  # (N,) bool
    contacts: list[torch.Tensor]  # per scene (m, 3): row, col, label at input size


def _prepare(samples: list[PositionSample], cfg: PositionExpertConfig) -> _Tensors:
    s = cfg.input_size
    xs, words, targets, has_mask, contacts = [], [], [], [], []
    for sample in samples:
        view = sample.view
        xs.append(network_input(view, s))
        words.append(task_vector(view.task, cfg.task_vocab))
        if sample.mask is not None:
            m = torch.from_numpy(sample.mask.astype(np.float32))[None, None]
            targets.append(F.interpolate(m, size=(s, s), mode="area")[0, 0])
            has_mask.append(True)
        else:
            targets.append(torch.zeros(s, s))
            has_mask.append(False)
        c = sample.contacts.astype(np.float64)
        rows = np.clip(np.floor((c[:, 1] + 0.5) * s / view.height), 0, s - 1)
        cols = np.clip(np.floor((c[:, 0] + 0.5) * s / view.width), 0, s - 1)
        contacts.append(torch.from_numpy(np.stack([rows, cols, sample.labels], axis=1)).float())
    return _Tensors(
        torch.stack(xs), torch.stack(words), torch.stack(targets), torch.tensor(has_mask), contacts
    )


def position_loss(
    logits: torch.Tensor,
    valid: torch.Tensor,
    target: torch.Tensor,
    has_mask: torch.Tensor,
    contacts: list[torch.Tensor],
    sparse_weight: float,
) -> tuple[torch.Tensor, dict[str, float]]:
    """The class-balanced dense loss plus the weighted sparse contact loss (see the module docstring).

    Args:
        logits: ``(B, S, S)``.
        valid: ``(B, S, S)`` 1 on pixels with depth.
        target: ``(B, S, S)`` dense labels in [0, 1].
        has_mask: ``(B,)`` which scenes have dense labels.
        contacts: per scene ``(m, 3)`` rows of ``(row, col, label)``.
        sparse_weight: weight of the contact term.
    """
    bce = F.binary_cross_entropy_with_logits(logits, target, reduction="none")
    pos = (target > 0.5).float() * valid
    neg = (target <= 0.5).float() * valid
    w = 0.5 * pos / pos.sum(dim=(1, 2), keepdim=True).clamp(min=1.0)
    w = w + 0.5 * neg / neg.sum(dim=(1, 2), keepdim=True).clamp(min=1.0)
    dense_per = (bce * w).sum(dim=(1, 2))
    dense = (dense_per * has_mask.float()).sum() / has_mask.float().sum().clamp(min=1.0)
    terms = []
    for b, c in enumerate(contacts):
        if len(c):
            z = logits[b, c[:, 0].long(), c[:, 1].long()]
            terms.append(F.binary_cross_entropy_with_logits(z, c[:, 2], reduction="mean"))
    sparse = torch.stack(terms).mean() if terms else logits.sum() * 0.0
    loss = dense + sparse_weight * sparse
    return loss, {
        "loss": float(loss.detach()),
        "dense": float(dense.detach()),
        "sparse": float(sparse.detach()),
    }


def _augment(x: torch.Tensor, rng: torch.Generator) -> tuple[torch.Tensor, torch.Tensor]:
    """Mirrors each scene with probability 1/2 and jitters brightness and contrast; returns the flip mask."""
    flip = torch.rand(x.shape[0], generator=rng) < 0.5
    x = x.clone()
    if flip.any():
        x[flip] = flip_horizontal(x[flip])
    gain = 1.0 + 0.2 * (torch.rand(x.shape[0], 1, 1, 1, generator=rng) - 0.5)
    bias = 0.2 * (torch.rand(x.shape[0], 1, 1, 1, generator=rng) - 0.5)
    x[:, :3] = x[:, :3] * gain + bias
    return x, flip


def _flip_contacts(c: torch.Tensor, size: int) -> torch.Tensor:
    out = c.clone()
    out[:, 1] = size - 1 - out[:, 1]
    return out


@torch.no_grad()
def evaluate(expert: PositionExpert, samples: list[PositionSample], sparse_weight: float) -> dict[str, float]:
    """Validation loss and top-1 / top-5 hit rates on scenes with dense masks."""
    if not samples:
        return {}
    data = _prepare(samples, expert.config)
    expert.net.eval()
    dev = expert.device
    logits = expert.net(data.x.to(dev), data.words.to(dev))
    valid = data.x[:, 7].to(dev)
    _, info = position_loss(
        logits,
        valid,
        data.target.to(dev),
        data.has_mask.to(dev),
        [c.to(dev) for c in data.contacts],
        sparse_weight,
    )
    scored = [s for s in samples if s.mask is not None]
    if scored:
        picks = [expert.predict(s.view, 5).pixels for s in scored]
        rates = hit_rates(picks, [s.mask for s in scored], (1, 5))  # type: ignore[misc]
        info.update({"top1": rates[1], "top5": rates[5]})
    return {f"val_{k}": v for k, v in info.items()}


def train_position_expert(
    cfg: TrainPositionExpertConfig,
    samples: list[PositionSample] | None = None,
    on_step: Callable[[int], None] | None = None,
) -> TrainResult:
    """Trains and saves the position expert (see the module docstring).

    Args:
        cfg: the run.
        samples: use these instead of loading ``cfg.dataset`` (tests, benchmarks).
        on_step: called with ``1`` after each optimizer step (e.g. a progress bar's ``update``).

    Raises:
        FileExistsError: when ``output_dir`` holds a checkpoint and ``overwrite`` is off.
        ValueError: when the data has no scene with a label.
    """
    out = Path(cfg.output_dir).expanduser()
    if (out / "model.safetensors").exists() and not cfg.overwrite:
        raise FileExistsError(f"{out} already holds a position expert; pass --overwrite=true to replace it.")
    if cfg.num_threads > 0:
        torch.set_num_threads(cfg.num_threads)
    torch.manual_seed(cfg.seed)
    if samples is None:
        d = cfg.dataset
        samples = load_position_samples(
            d.repo_id, d.root, d.dense_labels, d.max_scenes, folds=d.folds, holdout_fold=d.holdout_fold
        )
    samples = [s for s in samples if s.mask is not None or len(s.labels)]
    if not samples:
        raise ValueError("No scene with a label: the dataset gives the position expert nothing to learn.")
    model_cfg = cfg.model
    if not model_cfg.task_vocab:
        model_cfg.task_vocab = sorted({w for s in samples for w in task_words(s.view.task)})
    order = np.random.default_rng(cfg.seed).permutation(len(samples))
    n_val = int(round(cfg.val_fraction * len(samples))) if len(samples) > 1 else 0
    val = [samples[i] for i in order[:n_val]]
    train = [samples[i] for i in order[n_val:]]
    expert = PositionExpert(model_cfg, device=cfg.device)
    data = _prepare(train, model_cfg)
    opt = torch.optim.AdamW(expert.net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    warmup = max(1, cfg.steps // 20)

    def lr_at(step: int) -> float:
        if step < warmup:
            return cfg.lr * (step + 1) / warmup
        t = (step - warmup) / max(1, cfg.steps - warmup)
        return cfg.lr * (0.02 + 0.98 * 0.5 * (1.0 + math.cos(math.pi * t)))

    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "train_log.jsonl"
    log_path.write_text("")
    rng = torch.Generator().manual_seed(cfg.seed)
    dev, size = expert.device, model_cfg.input_size
    first_loss, window, val_info = math.nan, [], {}
    start = time.perf_counter()
    for step in range(cfg.steps):
        expert.net.train()
        idx = torch.randint(0, len(train), (min(cfg.batch_size, len(train)),), generator=rng)
        x, flip = _augment(data.x[idx], rng)
        target = data.target[idx]
        target = torch.where(flip[:, None, None], target.flip(-1), target)
        contacts = [
            _flip_contacts(data.contacts[i], size) if f else data.contacts[i]
            for i, f in zip(idx.tolist(), flip.tolist(), strict=True)
        ]
        for group in opt.param_groups:
            group["lr"] = lr_at(step)
        logits = expert.net(x.to(dev), data.words[idx].to(dev))
        loss, info = position_loss(
            logits,
            x[:, 7].to(dev),
            target.to(dev),
            data.has_mask[idx].to(dev),
            [c.to(dev) for c in contacts],
            cfg.sparse_weight,
        )
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if step == 0:
            first_loss = info["loss"]
        window = [*window[-(cfg.log_every - 1) :], info["loss"]] if cfg.log_every > 1 else [info["loss"]]
        record: dict[str, Any] = {}
        if (step + 1) % cfg.log_every == 0 or step == 0:
            record = {"step": step + 1, **info, "lr": lr_at(step), "seconds": time.perf_counter() - start}
        if val and ((step + 1) % cfg.eval_every == 0 or step + 1 == cfg.steps):
            val_info = evaluate(expert, val, cfg.sparse_weight)
            record = {"step": step + 1, **info, **val_info, "seconds": time.perf_counter() - start}
            expert.save_pretrained(out)  # an interrupted run keeps its last validated checkpoint
        if record:
            logger.info("step %d: %s", step + 1, {k: round(v, 4) for k, v in record.items() if k != "step"})
            with open(log_path, "a") as f:
                f.write(json.dumps(record) + "\n")
        if on_step is not None:
            on_step(1)
    seconds = time.perf_counter() - start
    expert.net.eval()
    expert.save_pretrained(out)
    result = TrainResult(out, first_loss, float(np.mean(window)), val_info, seconds)
    info_out = {
        "dataset": asdict(cfg.dataset),
        "scenes": {"train": len(train), "val": len(val)},
        "steps": cfg.steps,
        "batch_size": cfg.batch_size,
        "first_loss": first_loss,
        "last_loss": result.last_loss,
        "val": val_info,
        "seconds": seconds,
    }
    (out / "train_info.json").write_text(json.dumps(info_out, indent=2))
    return result


def main() -> None:
    """Entry point of ``scvla-train-position-expert``; exits 2 on a refused output folder or bad data."""
    import sys

    import draccus

    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("datasets", "httpx", "lerobot.configs.video"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    try:
        cfg = draccus.parse(config_class=TrainPositionExpertConfig)
        result = train_position_expert(cfg)
    except (FileExistsError, FileNotFoundError, ValueError) as exc:
        print(f"scvla-train-position-expert: {exc}", file=sys.stderr)
        sys.exit(2)
    val = ", ".join(f"{k}={v:.3f}" for k, v in result.val.items())
    print(
        f"Position expert saved to {result.checkpoint} "
        f"(loss {result.first_loss:.3f} -> {result.last_loss:.3f}"
        f" in {result.seconds:.0f} s{'; ' + val if val else ''})."
    )
