r"""Console scripts: ``scvla-build-dataset``, ``scvla-push-dataset``, ``scvla-relabel-dataset`` (draccus).

No ``from __future__ import annotations`` here: draccus resolves the wrapped functions' annotations at run
time.

Usage::

    scvla-build-dataset --repo_id=me/scvla_train --num_success=12000 --num_failure=15000 --num_workers=16
    scvla-build-dataset --repo_id=me/tiny --root=/tmp/tiny --num_success=6 --num_failure=6 \
        --corrections_per_failure=2 --image_size=64 --shard_size=4
    scvla-push-dataset --repo_id=me/scvla_train --root=~/.cache/huggingface/lerobot/me/scvla_train
    scvla-relabel-dataset --src_repo_id=me/tiny --src_root=/tmp/tiny --repo_id=me/tiny_depth \
        --root=/tmp/tiny_depth --experts=depth
"""

import logging
import sys
from dataclasses import dataclass

import draccus

from dataset_builders.config import BuildDatasetConfig
from dataset_builders.hub import HubPushError
from dataset_builders.relabel import RelabelConfig


def _setup_logging() -> None:
    logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    for noisy in ("lerobot.datasets.aggregate", "lerobot.configs.video", "datasets", "httpx"):
        logging.getLogger(noisy).setLevel(logging.WARNING)


@draccus.wrap()
def build_main(cfg: BuildDatasetConfig) -> None:
    """``scvla-build-dataset``: builds (or resumes) a dataset; exits 1 on a failed upload, 2 on a conflict."""
    from dataset_builders.build import build_dataset

    try:
        root = build_dataset(cfg)
    except HubPushError as exc:
        print(f"scvla-build-dataset: {exc}", file=sys.stderr)
        sys.exit(1)
    except FileExistsError as exc:
        print(f"scvla-build-dataset: {exc}", file=sys.stderr)
        sys.exit(2)
    print(f"Dataset ready: {root}")


@dataclass
class PushDatasetConfig:
    """``scvla-push-dataset``: uploads a finished dataset (e.g. to retry a failed ``--push_to_hub``).

    Attributes:
        repo_id: the Hub dataset repository.
        root: the local dataset folder.
        private: create the repository as private.
        tags: extra Hub tags.
        branch: upload to this branch.
    """

    repo_id: str = ""
    root: str = ""
    private: bool = False
    tags: list[str] | None = None
    branch: str | None = None


@draccus.wrap()
def push_main(cfg: PushDatasetConfig) -> None:
    """``scvla-push-dataset``: exits 1 with the retry advice when the upload fails."""
    from dataset_builders.hub import push_dataset

    if not cfg.repo_id or not cfg.root:
        print("scvla-push-dataset: pass --repo_id and --root.", file=sys.stderr)
        sys.exit(2)
    try:
        url = push_dataset(cfg.root, cfg.repo_id, private=cfg.private, tags=cfg.tags, branch=cfg.branch)
    except HubPushError as exc:
        print(f"scvla-push-dataset: {exc}", file=sys.stderr)
        sys.exit(1)
    print(f"Uploaded: {url}")


@draccus.wrap()
def relabel_main(cfg: RelabelConfig) -> None:
    """``scvla-relabel-dataset``: expert candidates from real experts, corrections re-verified."""
    from dataset_builders.relabel import relabel_dataset

    try:
        root = relabel_dataset(cfg)
    except (FileExistsError, ValueError) as exc:
        print(f"scvla-relabel-dataset: {exc}", file=sys.stderr)
        sys.exit(2)
    print(f"Relabelled dataset ready: {root}")


def main() -> None:
    """Entry point of ``scvla-build-dataset``."""
    _setup_logging()
    build_main()


def push() -> None:
    """Entry point of ``scvla-push-dataset``."""
    _setup_logging()
    push_main()


def relabel() -> None:
    """Entry point of ``scvla-relabel-dataset``."""
    _setup_logging()
    relabel_main()
