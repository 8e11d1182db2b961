"""Which attempts of a fast + slow rollout become CPL samples: the corrections that succeeded.

A sample is a scene (its :class:`~lerobot_scvla.scenes.SceneKey`), the task and the verified pose: the pose
the env executed (after orthonormalization) on a later attempt (a slow-system correction) that opened the
part.
The front image is not logged; the scene key regenerates it (:mod:`lerobot_scvla.cpl.buffer`).

The env's and the policy's records are joined on (category, scene index, attempt): one ``lerobot-eval`` over
several categories reuses scene indices in each.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from lerobot_scvla.rollout_log import EnvAttemptRecord, PolicyAttemptRecord, Record, read_records
from lerobot_scvla.scenes import SceneKey

CORRECTION_SYSTEM = "slow"
"""The policy record's system of a slow-system correction (the only attempts CPL learns from)."""


@dataclass(frozen=True)
class CorrectedSample:
    """One successfully corrected attempt, the unit of the CPL buffer.

    Attributes:
        round: the CPL round whose rollouts produced it (1-based).
        category: the scene's category.
        split: its split.
        seed: its scene salt.
        scene_index: its index.
        attempt: the attempt (>= 1) whose correction succeeded.
        pose: the executed, verified 9-float pose (camera frame).
        task: the plain task.
    """

    round: int
    category: str
    split: str
    seed: int
    scene_index: int
    attempt: int
    pose: tuple[float, ...]
    task: str

    @property
    def sample_id(self) -> str:
        """``r0001/StorageFurniture/test/0/12/a2``: unique in a CPL run (a scene's attempt in one round)."""
        return (
            f"r{self.round:04d}/{self.category}/{self.split}/{self.seed}/{self.scene_index}/a{self.attempt}"
        )

    @property
    def scene_key(self) -> SceneKey:
        """The scene, which regenerates the front image."""
        return SceneKey(self.category, self.split, self.seed, self.scene_index)

    def to_dict(self) -> dict[str, Any]:
        """JSON form."""
        out = asdict(self)
        out["pose"] = list(self.pose)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> CorrectedSample:
        """Inverse of :meth:`to_dict`."""
        return cls(
            int(data["round"]),
            str(data["category"]),
            str(data["split"]),
            int(data["seed"]),
            int(data["scene_index"]),
            int(data["attempt"]),
            tuple(float(v) for v in data["pose"]),
            str(data.get("task", "")),
        )


def _key(category: str, scene_index: int, attempt: int) -> tuple[str, int, int]:
    return (category, scene_index, attempt)


def select_corrected(
    records: Iterable[Record], round_index: int, require_policy: bool = True
) -> list[CorrectedSample]:
    """The successfully corrected attempts of a rollout, in log order, without duplicates.

    Args:
        records: the env's and the policy's records (:func:`lerobot_scvla.rollout_log.read_records`).
        round_index: the CPL round, stored in each sample.
        require_policy: keep an attempt only when the policy's record says it was a slow-system correction
            (``system == "slow"``); without it, any successful attempt after the first counts (for a log
            without the policy's half).

    A scene evaluated twice in one log keeps its first corrected attempt only (one sample per scene and
    attempt).
    """
    env: list[EnvAttemptRecord] = []
    policy: dict[tuple[str, int, int], PolicyAttemptRecord] = {}
    for rec in records:
        if isinstance(rec, EnvAttemptRecord):
            env.append(rec)
        elif isinstance(rec, PolicyAttemptRecord):
            policy.setdefault(_key(rec.category, rec.scene_index, rec.attempt), rec)
    out: list[CorrectedSample] = []
    seen: set[str] = set()
    for rec in env:
        if not rec.success or rec.stopped or rec.attempt < 1:
            continue
        pol = policy.get(_key(rec.category, rec.scene_index, rec.attempt))
        if require_policy and (pol is None or pol.system != CORRECTION_SYSTEM):
            continue
        sample = CorrectedSample(
            round_index,
            rec.category,
            rec.split,
            int(rec.seed),
            int(rec.scene_index),
            int(rec.attempt),
            tuple(float(v) for v in rec.pose),
            rec.task,
        )
        if sample.sample_id not in seen:
            seen.add(sample.sample_id)
            out.append(sample)
    return out


def corrected_from_logs(
    env_log: str | Path, policy_log: str | Path | None, round_index: int
) -> list[CorrectedSample]:
    """:func:`select_corrected` of a rollout's env log and (when given and present) its policy log."""
    records: list[Record] = list(read_records(env_log)) if Path(env_log).is_file() else []
    have_policy = policy_log is not None and Path(policy_log).is_file()
    if have_policy:
        records += list(read_records(policy_log))  # type: ignore[arg-type]
    return select_corrected(records, round_index, require_policy=have_policy)


def first_attempt_success(records: Iterable[Record]) -> tuple[int, int]:
    """``(episodes whose first attempt succeeded, episodes)`` of a rollout log's env records.

    The first attempt of a fast + slow episode is the fast system's pose, so this is the fast system's
    success on the same scenes, without a second rollout.
    """
    firsts = [r for r in records if isinstance(r, EnvAttemptRecord) and r.attempt == 0]
    return sum(1 for r in firsts if r.success and not r.stopped), len(firsts)
