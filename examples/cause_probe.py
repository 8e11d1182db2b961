r"""Is the failure cause learnable from what the slow system sees? A standalone probe, not SC-VLA (#17).

SC-VLA's cause answer is near chance on held-out failures (docs/evaluation.md). This probe asks whether the
inputs carry the cause at all: a small CNN (three conv layers, an MLP head; trained from scratch with Adam)
learns position / rotation / both from one failure's

* ``rgb``: the front and end-state images (what the cause prompt sees), 48 x 48, and the executed pose (nine
  floats, as the prompt quotes it), or
* ``rgb+depth``: the same and the depth image (relative to the contact's depth),

each either whole (``global``) or whole and cropped around the executed contact point (``crop+global``,
``--crop`` pixels of the 96-pixel image, resampled to 48). It trains on the failures of a train-split
dataset and reports accuracy per cause and the confusion matrix on the failures of a test-split dataset
(held-out shapes), each failure once. Example (what docs/evaluation.md reports)::

    scvla-build-dataset --task=StorageFurniture,Refrigerator,Microwave,Laptop,Box,TrashCan --split=train \
        --seed=7 --repo_id=local/fail6 --root=outputs/fail6 --num_success=0 --num_failure=1500 \
        --corrections_per_failure=1 --image_size=96
    python examples/cause_probe.py --train_root=outputs/fail6 --train_repo_id=local/fail6 \
        --test_root=outputs/test6 --test_repo_id=local/test6 --results_file=docs/results/cause_probe.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from lerobot_scvla import keys
from lerobot_scvla.results_file import provenance
from lerobot_scvla.schema import ANSWERED_CAUSES
from lerobot_scvla.video_decoding import open_dataset

SIZE = 48
VARIANTS = {
    "rgb, global": (False, False),
    "rgb, crop+global": (False, True),
    "rgb+depth, global": (True, False),
    "rgb+depth, crop+global": (True, True),
}
"""Name -> (with depth, with the contact crop)."""


def load_failures(repo_id: str, root: str, crop: float) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Every failure of a dataset once: ``(images (N, 14, 48, 48), poses (N, 9), cause index (N,))``.

    Channels: front, end state, depth (whole, 7), then the same cropped around the contact (7).
    """
    ds = open_dataset(repo_id, root=root, depth_output_unit="m")
    causes = [int(c) for c in ANSWERED_CAUSES]
    images, poses, labels, seen = [], [], [], set()
    for i in range(len(ds)):
        item = ds[i]
        fid = int(item[keys.FAILURE_ID])
        cause = int(item[keys.ATTEMPT_CAUSE])
        if fid < 0 or fid in seen or cause not in causes:
            continue
        seen.add(fid)
        pose = item[keys.ATTEMPT_POSE].numpy().astype(np.float64)
        k = item[keys.INTRINSICS].numpy().reshape(3, 3)
        u = k[0, 0] * pose[0] / pose[2] + k[0, 2]
        v = k[1, 1] * pose[1] / pose[2] + k[1, 2]
        front = item[keys.FRONT]
        depth = (item[keys.DEPTH].float().reshape(1, *front.shape[-2:]) - pose[2]) / 0.5
        stack = torch.cat([front, item[keys.END_STATE], depth], 0)[None]
        h = stack.shape[-1]
        ys = torch.linspace(v - crop / 2, v + crop / 2, SIZE)
        xs = torch.linspace(u - crop / 2, u + crop / 2, SIZE)
        gy, gx = torch.meshgrid(ys, xs, indexing="ij")
        grid = torch.stack([gx / (h - 1) * 2 - 1, gy / (h - 1) * 2 - 1], -1)[None].float()
        cropped = F.grid_sample(stack, grid, align_corners=True)[0]
        whole = F.interpolate(stack, size=SIZE, mode="bilinear", align_corners=False)[0]
        images.append(torch.cat([whole, cropped], 0))
        poses.append(torch.tensor(pose, dtype=torch.float32))
        labels.append(causes.index(cause))
    if not labels:
        raise ValueError(f"{root} holds no failure with an answered cause: build one with --num_failure > 0.")
    return torch.stack(images), torch.stack(poses), torch.tensor(labels)


def channels(depth: bool, crop: bool) -> list[int]:
    """The image channels a variant reads (whole: 0-6, crop: 7-13; depth is the 7th of each)."""
    whole = list(range(7 if depth else 6))
    return whole + ([7 + c for c in whole] if crop else [])


class CauseNet(nn.Module):
    """Three conv layers on the images, an MLP on their features and the normalized pose."""

    def __init__(self, in_channels: int, pose_mean: torch.Tensor, pose_std: torch.Tensor) -> None:
        super().__init__()
        self.register_buffer("pose_mean", pose_mean)
        self.register_buffer("pose_std", pose_std)
        self.conv = nn.Sequential(
            nn.Conv2d(in_channels, 32, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
            nn.Conv2d(32, 64, 3, padding=1), nn.ReLU(), nn.MaxPool2d(2),
            nn.Conv2d(64, 64, 3, padding=1), nn.ReLU(), nn.AdaptiveAvgPool2d(4), nn.Flatten(),
        )  # fmt: skip
        self.head = nn.Sequential(
            nn.Linear(64 * 16 + 9, 128), nn.ReLU(), nn.Linear(128, len(ANSWERED_CAUSES))
        )

    def forward(self, images: torch.Tensor, poses: torch.Tensor) -> torch.Tensor:
        """Cause logits."""
        return self.head(torch.cat([self.conv(images), (poses - self.pose_mean) / self.pose_std], 1))


def run_variant(
    train: tuple[torch.Tensor, ...], test: tuple[torch.Tensor, ...], chans: list[int], epochs: int, seed: int
) -> dict[str, Any]:
    """Trains one probe and returns its train accuracy, held-out accuracy per cause and confusion matrix."""
    (xtr, vtr, ytr), (xte, vte, yte) = train, test
    torch.manual_seed(seed)
    net = CauseNet(len(chans), vtr.mean(0), vtr.std(0) + 1e-6)
    opt = torch.optim.Adam(net.parameters(), 1e-3, weight_decay=1e-4)
    for _ in range(epochs):
        order = torch.randperm(len(ytr))
        for b in range(0, len(order), 32):
            idx = order[b : b + 32]
            loss = F.cross_entropy(net(xtr[idx][:, chans], vtr[idx]), ytr[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
    with torch.no_grad():
        pred = net(xte[:, chans], vte).argmax(1)
        train_acc = float((net(xtr[:, chans], vtr).argmax(1) == ytr).float().mean())
    words = [c.word for c in ANSWERED_CAUSES]
    confusion = {w: {a: 0 for a in words} for w in words}
    for t, p in zip(yte.tolist(), pred.tolist(), strict=True):
        confusion[words[t]][words[p]] += 1
    accuracy = {w: round(confusion[w][w] / max(1, sum(confusion[w].values())), 3) for w in words}
    return {"train_accuracy": round(train_acc, 3), "accuracy": accuracy, "confusion": confusion}


def main(argv: list[str] | None = None) -> int:
    """Trains every variant and writes the results; returns 0."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--train_root", required=True)
    parser.add_argument("--train_repo_id", required=True)
    parser.add_argument("--test_root", required=True)
    parser.add_argument("--test_repo_id", required=True)
    parser.add_argument("--crop", type=float, default=24.0, help="the crop's side in pixels of the image")
    parser.add_argument("--epochs", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--results_file", default=None)
    args = parser.parse_args(argv)
    prov = provenance()
    start = time.time()
    train = load_failures(args.train_repo_id, args.train_root, args.crop)
    test = load_failures(args.test_repo_id, args.test_root, args.crop)
    counts = {"train": torch.bincount(train[2]).tolist(), "test": torch.bincount(test[2]).tolist()}
    print(f"failures per cause (position / rotation / both): {counts}")
    variants = {}
    for name, (depth, crop) in VARIANTS.items():
        variants[name] = run_variant(train, test, channels(depth, crop), args.epochs, args.seed)
        acc = " / ".join(f"{a:.2f}" for a in variants[name]["accuracy"].values())
        print(f"{name:<24} held-out {acc} (train {variants[name]['train_accuracy']:.2f}); "
              f"{time.time() - start:.0f} s", flush=True)  # fmt: skip
    if args.results_file:
        prov["command"] = ["python", "examples/cause_probe.py", *(sys.argv[1:] if argv is None else argv)]
        record = {**prov, "failures": counts, "epochs": args.epochs, "crop": args.crop, "variants": variants}
        Path(args.results_file).write_text(json.dumps(record, indent=1) + "\n")
        print(f"results: {args.results_file}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
