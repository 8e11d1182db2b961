"""What the slow system's corrections were, read from the rollout logs (issue #17's questions).

For every correction attempt (a policy record whose decision is ``correction k``) of a run:

* where its contact point lies against the episode's first failed pose (the pose the correction prompt names
  as failed) and against every expert candidate the episode's slow system had asked for by then;
* whether the env scored it a success.

:func:`correction_figures` summarizes one run: how many corrections were tried and succeeded, how often the
corrected point is (within :data:`SAME_POINT`) the failed point or one of the candidates, how often it is
nearer the failed point than every candidate, and the median distances. :func:`paired_first_corrections`
pairs two runs on the same scenes (model correction against candidate correction): their first corrections
follow the same fast pose, detection, cause and candidates, so the candidate run's first correction is what
the candidate the model was given would have done.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from lerobot_scvla.rollout_log import CORRECTION, EnvAttemptRecord, policy_episodes, read_records

SAME_POINT = 0.05
"""Contact points this close (scene units, camera frame) count as the same point: about one answer bin."""


def _env_outcomes(env_log: Path) -> dict[tuple[str, int, int], bool]:
    """``(category, scene index, attempt) -> success`` of the env's records."""
    return {
        (r.category, r.scene_index, r.attempt): bool(r.success)
        for r in read_records(env_log)
        if isinstance(r, EnvAttemptRecord)
    }


def correction_records(policy_log: str | Path, env_log: str | Path) -> list[dict[str, Any]]:
    """A row per correction attempt: scene, attempt, distances to the failed point and candidates, success."""
    outcomes = _env_outcomes(Path(env_log))
    rows = []
    for episode in policy_episodes(read_records(policy_log)):
        if not episode or len(episode[0].pose) < 3:
            continue
        failed = np.asarray(episode[0].pose[:3], dtype=np.float64)
        candidates: list[np.ndarray] = []
        for r in episode:
            for call in r.expert_calls:
                candidates += [np.asarray(c[:3], dtype=np.float64) for c in call.candidates if len(c) >= 3]
            if not r.decision.startswith(CORRECTION) or len(r.pose) < 3:
                continue
            point = np.asarray(r.pose[:3], dtype=np.float64)
            to_candidate = min((float(np.linalg.norm(point - c)) for c in candidates), default=float("inf"))
            rows.append({
                "category": r.category,
                "scene_index": r.scene_index,
                "attempt": r.attempt,
                "to_failed": float(np.linalg.norm(point - failed)),
                "to_candidate": to_candidate,
                "success": outcomes.get((r.category, r.scene_index, r.attempt)),
            })  # fmt: skip
    return rows


def correction_figures(policy_log: str | Path, env_log: str | Path) -> dict[str, Any]:
    """A run's corrections: tried, succeeded, and where their contact points came from (see the module)."""
    rows = correction_records(policy_log, env_log)
    if not rows:
        return {"tried": 0}
    to_failed = np.array([r["to_failed"] for r in rows])
    to_candidate = np.array([r["to_candidate"] for r in rows])
    n = len(rows)
    return {
        "tried": n,
        "succeeded": sum(bool(r["success"]) for r in rows),
        "point_is_the_failed_point": round(float(np.mean(to_failed <= SAME_POINT)), 4),
        "point_is_a_candidate": round(float(np.mean(to_candidate <= SAME_POINT)), 4),
        "point_differs_from_every_candidate": round(float(np.mean(to_candidate > SAME_POINT)), 4),
        "point_nearer_the_failed_than_every_candidate": round(float(np.mean(to_failed < to_candidate)), 4),
        "median_to_failed": round(float(np.median(to_failed)), 4),
        "median_to_nearest_candidate": round(float(np.median(to_candidate)), 4),
    }


def paired_first_corrections(model_env_log: str | Path, candidate_env_log: str | Path) -> dict[str, int]:
    """Scenes where both runs made a first correction, by outcome pair (model, candidate as it is)."""
    model = {k[:2]: v for k, v in _env_outcomes(Path(model_env_log)).items() if k[2] == 1}
    candidate = {k[:2]: v for k, v in _env_outcomes(Path(candidate_env_log)).items() if k[2] == 1}
    pairs: Counter[str] = Counter()
    for scene in model.keys() & candidate.keys():
        m, c = model[scene], candidate[scene]
        pairs[
            "both succeeded" if m and c else "model only" if m else "candidate only" if c else "both failed"
        ] += 1
    return {k: pairs[k] for k in ("both succeeded", "model only", "candidate only", "both failed")}


__all__ = ["SAME_POINT", "correction_figures", "correction_records", "paired_first_corrections"]
