"""The sample plan: which sample ``g`` of a build is, in which scene, with which target cause.

The plan is a pure function of the config's generation parameters, so a shard (a contiguous range of ``g``)
can be rebuilt alone from its seeds after a kill, and its content does not depend on the worker that builds
it or on the other shards.

* Successes and failures are interleaved evenly (Bresenham): sample ``g`` is a success iff
  ``floor((g + 1) S / N) > floor(g S / N)``. Its ordinal ``j`` counts samples of its kind before it.
* Category: round robin over the buildable categories by ordinal, ``categories[j % C]``.
* Scene: sample slot ``s = 2 (j // C) + kind`` (0 success, 1 failure: the two kinds never share a scene);
  scene index ``s · SCENE_SLOTS + m``, where ``m`` is 0 unless the sample moved (all its tries failed in
  slot ``m - 1``).
* Target cause of failure ``j``: position / rotation / both, cycling as ``(j % C + j // C) % 3``: within a
  round over the categories the causes alternate, and each category's cause advances every round, so every
  category gets every cause whatever ``C`` is. ``failure_id`` is ``j``, a global id.
"""

from __future__ import annotations

from dataclasses import dataclass

from dataset_builders.config import SCENE_SLOTS, BuildDatasetConfig
from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.schema import ANSWERED_CAUSES, FailureCause

SUCCESS = "success"
FAILURE = "failure"


@dataclass(frozen=True)
class SampleJob:
    """One sample to make.

    Attributes:
        g: the sample's global index in the build.
        kind: ``success`` or ``failure``.
        ordinal: its index among samples of its kind (a failure's ``failure_id``).
        category: the PartNet category of its scenes.
        split: the scene split.
        seed: the scene seed.
        slot: its scene slot (scene index ``slot * SCENE_SLOTS + move``).
        target_cause: the cause a failure is drawn for (``NONE`` for a success).
    """

    g: int
    kind: str
    ordinal: int
    category: str
    split: str
    seed: int
    slot: int
    target_cause: FailureCause

    def scene_key(self, move: int = 0) -> SceneKey:
        """The scene of this sample after ``move`` moves."""
        if not 0 <= move < SCENE_SLOTS:
            raise ValueError(f"move must be in [0, {SCENE_SLOTS}), got {move}.")
        return SceneKey(self.category, self.split, self.seed, self.slot * SCENE_SLOTS + move)

    def purpose(self, move: int, attempt: int, what: str = "") -> str:
        """The ``SceneKey.action_rng`` purpose of one random draw: names the sample, move, try and use."""
        base = f"{self.kind}/g{self.g}/m{move}/t{attempt}"
        return f"{base}/{what}" if what else base


def sample_kind(g: int, num_success: int, num_samples: int) -> tuple[str, int]:
    """``(kind, ordinal)`` of sample ``g`` (successes spread evenly among failures)."""
    before = g * num_success // num_samples
    after = (g + 1) * num_success // num_samples
    if after > before:
        return SUCCESS, before
    return FAILURE, g - before


def plan_job(cfg: BuildDatasetConfig, g: int, categories: list[str] | None = None) -> SampleJob:
    """The job of sample ``g``."""
    cats = categories if categories is not None else cfg.build_categories
    if not 0 <= g < cfg.num_samples:
        raise IndexError(f"Sample {g} is outside the build's {cfg.num_samples} samples.")
    kind, j = sample_kind(g, cfg.num_success, cfg.num_samples)
    c = len(cats)
    cause = FailureCause.NONE
    if kind == FAILURE:
        cause = ANSWERED_CAUSES[(j % c + j // c) % len(ANSWERED_CAUSES)]
    slot = 2 * (j // c) + (0 if kind == SUCCESS else 1)
    return SampleJob(g, kind, j, cats[j % c], cfg.split, cfg.seed, slot, cause)


def shard_range(cfg: BuildDatasetConfig, shard: int) -> range:
    """The samples of shard ``shard``."""
    if not 0 <= shard < cfg.num_shards:
        raise IndexError(f"Shard {shard} is outside the build's {cfg.num_shards} shards.")
    start = shard * cfg.shard_size
    return range(start, min(start + cfg.shard_size, cfg.num_samples))


def shard_jobs(cfg: BuildDatasetConfig, shard: int) -> list[SampleJob]:
    """The jobs of shard ``shard``, in order."""
    cats = cfg.build_categories
    return [plan_job(cfg, g, cats) for g in shard_range(cfg, shard)]
