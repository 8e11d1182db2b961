"""Shared fixtures of the builder tests: one tiny dataset per session, built once (importable elsewhere).

Other test folders can reuse it with ``from tests.builders.conftest import tiny_dataset  # noqa: F401`` in
their ``conftest.py`` (it depends on the ``render_device`` fixture of ``tests/conftest.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

TINY: dict[str, Any] = {
    "repo_id": "local/scvla_tiny",
    "task": "seen",
    "split": "train",
    "seed": 0,
    "num_success": 6,
    "num_failure": 6,
    "corrections_per_failure": 2,
    "image_size": 32,
    "shard_size": 2,
}
"""The tiny build: 6 successes + 6 failures x 2 corrections (18 frames), 32 px, 6 shards."""


@dataclass(frozen=True)
class TinyDataset:
    """A built tiny dataset.

    Attributes:
        repo_id: its id.
        root: its folder (load it with ``LeRobotDataset(repo_id, root=root)``).
        flags: the build flags (``TINY`` plus overrides).
    """

    repo_id: str
    root: Path
    flags: dict[str, Any]

    def cli_flags(self) -> list[str]:
        """The same build as ``scvla-build-dataset`` flags (without ``--root``)."""
        return [f"--{k}={v}" for k, v in self.flags.items()]


def build_tiny_dataset(root: Path, **overrides: Any) -> TinyDataset:
    """Builds the tiny dataset in this process (``num_workers=0``) at ``root``."""
    from dataset_builders.build import build_dataset
    from dataset_builders.config import BuildDatasetConfig

    flags = {**TINY, **overrides}
    cfg = BuildDatasetConfig(**flags, root=str(root), num_workers=0, progress=False)
    return TinyDataset(flags["repo_id"], build_dataset(cfg), flags)


@pytest.fixture(scope="session")
def tiny_dataset(render_device, tmp_path_factory) -> TinyDataset:
    """The tiny dataset, per the schema (built once per session)."""
    return build_tiny_dataset(tmp_path_factory.mktemp("scvla_tiny") / "dataset")


@pytest.fixture(scope="session")
def tiny_act_dataset(render_device, tmp_path_factory) -> TinyDataset:
    """The tiny dataset with the ``observation.state`` placeholder LeRobot's ACT needs."""
    return build_tiny_dataset(
        tmp_path_factory.mktemp("scvla_tiny_act") / "dataset",
        repo_id="local/scvla_tiny_act",
        state_placeholder=True,
    )


@dataclass(frozen=True)
class ResumedBuild:
    """What :func:`build_killed_after_one_shard` saw.

    Attributes:
        root: the finished dataset's folder (the second run's return value).
        shards_after_kill: the finished shard folders the killed run left, in order.
        root_after_kill: whether the dataset folder existed after the kill.
        resumed: ``(task, first episode)`` of every shard the second run recorded.
    """

    root: Path
    shards_after_kill: list[str]
    root_after_kill: bool
    resumed: list[tuple[str, int]]


def build_killed_after_one_shard(module: Any, build: str, cfg: Any) -> ResumedBuild:
    """Runs ``module.<build>(cfg)``, killed (``KeyboardInterrupt``) after its first shard, then to the end.

    ``module.build_shard(cfg, task, start, ...)`` is the shard recorder both keyframe-task builders call.
    """
    real = module.build_shard
    calls: list[tuple[str, int]] = []

    def dies_after_one(*args, **kwargs):
        if calls:
            raise KeyboardInterrupt("killed")
        calls.append((args[1], args[2]))
        return real(*args, **kwargs)

    def counting(*args, **kwargs):
        calls.append((args[1], args[2]))
        return real(*args, **kwargs)

    module.build_shard = dies_after_one
    try:
        with pytest.raises(KeyboardInterrupt):
            getattr(module, build)(cfg)
    finally:
        module.build_shard = real
    shards = sorted(p.name for p in (cfg.resolved_work_dir() / "shards").iterdir())
    root_after_kill = cfg.output_root().exists()
    calls.clear()
    module.build_shard = counting
    try:
        root = getattr(module, build)(cfg)
    finally:
        module.build_shard = real
    return ResumedBuild(root, shards, root_after_kill, list(calls))
