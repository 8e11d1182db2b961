r"""``scvla-build-keyframe-demos``: scripted keyframe demonstrations to a LeRobotDataset (draccus).

Usage::

    # the paper's 100 demonstrations of each of the five tasks (train split)
    scvla-build-keyframe-demos --repo_id=me/scvla_keyframe_demos
    # two tasks, 10 each, in a given folder
    scvla-build-keyframe-demos --task=close_box,take_usb_out --episodes_per_task=10 --root=outputs/kf_demos

Then ``lerobot-train --dataset.repo_id=me/scvla_keyframe_demos --policy.type=act ...`` and ``lerobot-eval
--env.type=sapien_keyframes`` (docs/keyframe_tasks.md).
"""

from __future__ import annotations

import logging
import sys

from dataset_builders.keyframe_demos.config import BuildKeyframeDemosConfig
from lerobot_scvla.cli_parsing import parse_or_exit

PROG = "scvla-build-keyframe-demos"


def main(argv: list[str] | None = None) -> None:
    """Entry point: exits 2 with one line naming the problem for bad input."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("datasets", "httpx", "lerobot.datasets"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    cfg = parse_or_exit(BuildKeyframeDemosConfig, PROG, argv)
    from dataset_builders.keyframe_demos.build import build_keyframe_demos
    from lerobot_scvla.render.device import NoRenderDeviceError

    try:
        root = build_keyframe_demos(cfg)
    except (FileExistsError, NoRenderDeviceError, RuntimeError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        sys.exit(2)
    print(root)
