"""The scene specification shared by the env config and the dataset-builder config.

Both configs inherit :class:`SceneFlags`, so the flags have the same names everywhere (``--env.task`` /
``--task``, ``--env.split`` / ``--split``, ...). A scene is a pure function of
``(category, split, seed, index)``: ``index`` is the env's reset seed (so ``lerobot-eval --seed`` picks
scenes) and ``seed`` salts it.

* ``train`` and ``test`` draw disjoint shapes (the generators split shape ids by a seeded hash).
* ``test_b`` is ``test`` with the same shape, part and joint start, and a new object yaw and camera pose
  from a salted seed: the robot–object relative pose changes, nothing else.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from lerobot_scvla.categories import resolve_task

SPLITS = ("train", "test", "test_b")
PROCEDURAL = "procedural"


@dataclass
class SceneFlags:
    """Which scenes: the flags the env and the builders share.

    Attributes:
        task: ``seen`` | ``unseen`` | ``all`` | a PartNet category such as ``StorageFurniture``
            (comma-separated categories also work).
        split: ``train`` | ``test`` | ``test_b``.
        assets: ``procedural`` (built-in parametric objects) or a folder of PartNet-Mobility objects.
        seed: salts every scene's random draw; scene ``i`` depends on (category, split, seed, i) alone.
        split_file: with a PartNet-Mobility folder, the objects of each split: a text file of model ids (one
            per line, Where2Act's ``stats/*.txt``) listing the ``split`` flag's objects, or a JSON file
            ``{"train": [ids], "test": [ids]}``. Empty: the default split (docs/partnet.md). It is handed to
            every scene the env or builder draws (``World.load(..., split_file=...)``), and is recorded in a
            built dataset's ``meta/scvla_build.json``.
    """

    task: str = "seen"
    split: str = "test"
    assets: str = PROCEDURAL
    seed: int = 0
    split_file: str = ""

    def __post_init__(self) -> None:
        self.validate_scene_flags()

    def validate_scene_flags(self) -> None:
        """Checks the flags; raises ``ValueError`` naming the bad flag and its valid values."""
        if self.split not in SPLITS:
            raise ValueError(f"split={self.split!r} is not one of {', '.join(SPLITS)}.")
        resolve_task(self.task)
        if self.assets != PROCEDURAL and not Path(self.assets).expanduser().is_dir():
            raise ValueError(
                f"assets={self.assets!r} is neither 'procedural' nor an existing folder of "
                "PartNet-Mobility objects."
            )
        if self.split_file:
            path = Path(self.split_file).expanduser()
            if not path.is_file():
                raise ValueError(f"split_file={self.split_file!r} is not a file.")
            if self.assets == PROCEDURAL:
                raise ValueError("split_file lists PartNet-Mobility objects: pass --assets=<folder> with it.")
            self.split_file = str(path.resolve())  # the same file for workers and later readers of the record

    @property
    def categories(self) -> list[str]:
        """The categories the task flag names, in the benchmark's order."""
        return resolve_task(self.task)


def _stable_seed(*parts: object) -> int:
    """A 64-bit seed from a tuple of values, stable across processes and Python versions (unlike ``hash``)."""
    digest = hashlib.sha256("|".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:8], "little")


@dataclass(frozen=True)
class SceneKey:
    """One scene's identity."""

    category: str
    split: str
    seed: int
    index: int

    def __post_init__(self) -> None:
        if self.split not in SPLITS:
            raise ValueError(f"split={self.split!r} is not one of {', '.join(SPLITS)}.")
        if self.index < 0:
            raise ValueError(f"Scene index must be >= 0, got {self.index}.")

    @property
    def shape_split(self) -> str:
        """The split whose shapes this scene draws from (``test_b`` shares ``test``'s shapes)."""
        return "test" if self.split == "test_b" else self.split

    def object_rng(self) -> np.random.Generator:
        """Shape, target part and joint start: identical for ``test`` and ``test_b``."""
        return np.random.default_rng(
            _stable_seed("object", self.category, self.shape_split, self.seed, self.index)
        )

    def view_rng(self) -> np.random.Generator:
        """Object yaw, camera pose and lighting: salted anew for ``test_b``."""
        return np.random.default_rng(_stable_seed("view", self.category, self.split, self.seed, self.index))

    def action_rng(self, purpose: str) -> np.random.Generator:
        """A stream for anything else drawn per scene (builders' contact sampling, noise), by purpose."""
        return np.random.default_rng(
            _stable_seed("action", purpose, self.category, self.split, self.seed, self.index)
        )


def shape_in_split(category: str, shape_id: int, split: str, test_fraction: float = 0.3) -> bool:
    """Whether procedural shape ``shape_id`` of ``category`` is one of ``split``'s (a seeded hash split)."""
    u = _stable_seed("shape-split", category, shape_id) / 2.0**64
    is_test = u < test_fraction
    return is_test if split in ("test", "test_b") else not is_test
