"""The rollout log: a JSON line per attempt from the env and from the policy, joined on (scene, attempt).

The env writes :class:`EnvAttemptRecord` (what happened), the policy writes :class:`PolicyAttemptRecord` (what
it thought: system, prompts, answers, expert calls, timing). Images are not logged: the scene key regenerates
them. The benchmark, continuous policy learning and the Rerun viewer read both files with :func:`read_records`
and :func:`join_records`.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Literal

SCHEMA_VERSION = 1
System = Literal["fast", "slow", "fast_resample", "fast_then_experts", "stop", "other"]


DETECTED_SUCCESS = "detected success"
"""A policy record's decision when its detector judged the task done (and it sent the stop action)."""

CORRECTION = "correction"
"""A slow-system correction's decision is ``f"{CORRECTION} {k}"`` (its k-th correction of the episode)."""


@dataclass
class EnvAttemptRecord:
    """The env's half of one attempt.

    Attributes:
        scene_index: the scene's index (the env's reset seed).
        attempt: 0-based attempt index within the episode.
        category: PartNet category of the object.
        split: ``train`` | ``test`` | ``test_b``.
        seed: the scene flags' salt.
        pose: the executed 9-float pose (camera frame, after orthonormalization), or the stop pose.
        success: whether the target joint moved more than 0.1 in the opening direction.
        cause: ``none`` | ``position`` | ``rotation`` | ``both`` | ``other`` (``none`` on success or stop).
        displacement: signed joint displacement in the opening direction (m or rad).
        stopped: the policy sent the stop action (the episode ended as it stood).
        task: the plain task string.
    """

    scene_index: int
    attempt: int
    category: str
    split: str
    seed: int
    pose: list[float]
    success: bool
    cause: str
    displacement: float
    stopped: bool = False
    task: str = ""
    kind: str = "env"
    version: int = SCHEMA_VERSION


@dataclass
class ExpertCall:
    """One expert query made by the slow system."""

    expert: str
    candidates: list[list[float]] = field(default_factory=list)
    scores: list[float] = field(default_factory=list)
    answered_by: str = ""
    seconds: float = 0.0


@dataclass
class PolicyAttemptRecord:
    """The policy's half of one attempt.

    Attributes:
        scene_index: joins with :class:`EnvAttemptRecord`.
        attempt: joins with :class:`EnvAttemptRecord`.
        system: ``fast`` (first attempt), ``slow`` (a correction), ``fast_resample`` (the "Fast x(n+1)"
            baseline's resampled fast pose), ``fast_then_experts`` (that baseline's expert candidate),
            ``stop`` (judged done) or ``other``.
        prompts: each prompt the model read, in order, keyed by family (``fast``, ``detect``, ``cause``, ...).
        answers: the model's answer to each prompt, same keys.
        expert_calls: expert queries made for this attempt.
        scores: the model's probabilities behind yes / no answers (``detect.p_yes``).
        decision: why this pose: ``fast pose``, ``resample k``, ``correction k``, ``candidate k``,
            ``detected success``, ``out of corrections``, ``out of candidates`` or ``out of resamples``; on
            keyframe tasks ``correction k (cause)`` (with the grasp expert: ``correction k (cause); the
            expert's pre-grasp``, then ``the expert's grasp``, ``on track; the expert's pull``) or
            ``on track; fast keyframe``.
        seconds: wall time of the whole decision.
        pose: the pose the policy sent (camera frame, unnormalized; a 7-DoF action's pose part).
        category: the scene's category when the env tells it (``observation.scene.category``), the task on
            keyframe tasks (``observation.keyframe.task``), else ``""``. On keyframe tasks ``scene_index`` is
            the task seed and ``attempt`` the keyframe index.
    """

    scene_index: int
    attempt: int
    system: System
    prompts: dict[str, str] = field(default_factory=dict)
    answers: dict[str, str] = field(default_factory=dict)
    expert_calls: list[ExpertCall] = field(default_factory=list)
    scores: dict[str, float] = field(default_factory=dict)
    decision: str = ""
    seconds: float = 0.0
    pose: list[float] = field(default_factory=list)
    category: str = ""
    kind: str = "policy"
    version: int = SCHEMA_VERSION


Record = EnvAttemptRecord | PolicyAttemptRecord


def append_record(path: str | Path, record: Record) -> None:
    """Appends one record as a JSON line (one ``write`` call, so concurrent appenders do not interleave)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    line = json.dumps(asdict(record), separators=(",", ":")) + "\n"
    with open(path, "a", encoding="utf-8") as f:
        f.write(line)
        f.flush()
        os.fsync(f.fileno())


def _from_dict(data: dict[str, Any]) -> Record:
    kind = data.get("kind")
    if kind == "env":
        cls: type = EnvAttemptRecord
    elif kind == "policy":
        cls = PolicyAttemptRecord
    else:
        raise ValueError(f"Rollout-log line has unknown kind {kind!r}: {data}")
    names = {f.name for f in fields(cls)}
    kwargs = {k: v for k, v in data.items() if k in names}
    if cls is PolicyAttemptRecord:
        kwargs["expert_calls"] = [ExpertCall(**c) for c in kwargs.get("expert_calls", [])]
    return cls(**kwargs)


def read_records(path: str | Path) -> Iterator[Record]:
    """Reads a rollout log, skipping a torn last line (an interrupted writer) but no other bad line.

    Raises:
        ValueError: for a malformed line that is not the last one.
    """
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            data = json.loads(line)
        except json.JSONDecodeError as exc:
            if i == len(lines) - 1:
                return
            raise ValueError(f"{path}:{i + 1}: not a JSON line: {exc}") from exc
        yield _from_dict(data)


@dataclass
class JoinedAttempt:
    """An attempt seen from both sides (either may be missing if only one side logged)."""

    scene_index: int
    attempt: int
    env: EnvAttemptRecord | None
    policy: PolicyAttemptRecord | None


def join_records(records: Iterable[Record]) -> list[JoinedAttempt]:
    """Joins env and policy records on (scene_index, attempt), sorted by that key.

    If a scene was evaluated more than once, the last record of each side wins.
    """
    env: dict[tuple[int, int], EnvAttemptRecord] = {}
    pol: dict[tuple[int, int], PolicyAttemptRecord] = {}
    for rec in records:
        key = (rec.scene_index, rec.attempt)
        if isinstance(rec, EnvAttemptRecord):
            env[key] = rec
        else:
            pol[key] = rec
    keys = sorted(set(env) | set(pol))
    return [JoinedAttempt(k[0], k[1], env.get(k), pol.get(k)) for k in keys]


def _episodes(records: Iterable[Record], kind: type) -> list[list[Any]]:
    """The records of type ``kind`` grouped into episodes, in log order (see :func:`env_episodes`)."""
    episodes: list[list[Any]] = []
    for rec in records:
        if not isinstance(rec, kind):
            continue
        if rec.attempt == 0 or not episodes:
            episodes.append([])
        episodes[-1].append(rec)
    return episodes


def env_episodes(records: Iterable[Record]) -> list[list[EnvAttemptRecord]]:
    """The env records of a log grouped into episodes, in log order.

    Attempt 0 starts an episode; a first record of a later attempt (a log that begins mid-episode) starts
    one too. Policy records are ignored.
    """
    return _episodes(records, EnvAttemptRecord)


def policy_episodes(records: Iterable[Record]) -> list[list[PolicyAttemptRecord]]:
    """The policy records of a log grouped into episodes, as :func:`env_episodes` groups the env's."""
    return _episodes(records, PolicyAttemptRecord)
