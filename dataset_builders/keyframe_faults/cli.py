r"""``scvla-build-keyframe-faults``: perturbed keyframe demonstrations to a LeRobotDataset (draccus).

Every keyframe of every demonstration, clean and with each fault (position 2-5 cm, rotation 25-50 degrees,
the gripper command flipped), with what the simulator says of it: the keyframe's sub-goal, whether the task
still finishes uncorrected, and whether redoing the keyframe (or the one before and it) saves the episode.

Usage::

    # 20 training seeds of every task, every keyframe, every fault
    scvla-build-keyframe-faults --repo_id=me/scvla_keyframe_faults
    # held-out scenes to evaluate a detector on (never train on them)
    scvla-build-keyframe-faults --split=test --episodes_per_task=10 --root=outputs/kf_faults_test

The frames' layout is in docs/contracts.md ("Keyframe fault datasets").
"""

from __future__ import annotations

import logging
import sys

from dataset_builders.keyframe_faults.config import BuildKeyframeFaultsConfig
from lerobot_scvla.cli_parsing import parse_or_exit

PROG = "scvla-build-keyframe-faults"


def main(argv: list[str] | None = None) -> None:
    """Entry point: exits 2 with one line naming the problem for bad input."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("datasets", "httpx", "lerobot.datasets"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    cfg = parse_or_exit(BuildKeyframeFaultsConfig, PROG, argv)
    from dataset_builders.keyframe_faults.build import build_keyframe_faults
    from lerobot_scvla.render.device import NoRenderDeviceError

    try:
        root = build_keyframe_faults(cfg)
    except (FileExistsError, NoRenderDeviceError, RuntimeError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        sys.exit(2)
    print(root)
