r"""``scvla-build-keyframes``: a ``lerobot-record`` dataset to SC-VLA keyframe samples (draccus).

Usage::

    # the keyframes and their end-effector poses, from the parquet files only (no video decoded)
    scvla-build-keyframes --repo_id=me/so101_drawer --root=~/data/so101_drawer --dry_run=true
    # the keyframe dataset, poses in the camera frame
    scvla-build-keyframes --repo_id=me/so101_drawer --root=~/data/so101_drawer \
        --output_repo_id=me/so101_drawer_keyframes --camera_calibration=front_camera.json
"""

from __future__ import annotations

import logging
import sys

from dataset_builders.keyframes.config import BuildKeyframesConfig
from dataset_builders.keyframes.source import RecordingError
from lerobot_scvla.cli_parsing import parse_or_exit
from lerobot_scvla.robot.kinematics import KinematicsError

PROG = "scvla-build-keyframes"


def main(argv: list[str] | None = None) -> None:
    """Entry point: exits 2 with one line naming the problem and the flag for bad input."""
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("datasets", "httpx", "lerobot.datasets"):
        logging.getLogger(noisy).setLevel(logging.WARNING)
    cfg = parse_or_exit(BuildKeyframesConfig, PROG, argv)
    from dataset_builders.keyframes.build import build_keyframes

    try:
        build_keyframes(cfg)
    except (RecordingError, KinematicsError, FileNotFoundError, FileExistsError) as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        sys.exit(2)
