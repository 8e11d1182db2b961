"""CPL's per-round report: a plain-text table and the results file (``rounds.json``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lerobot_scvla.dataset_io import write_json_atomic


def _pct(value: Any) -> str:
    return "-" if value is None else f"{float(value):.0%}"


def _get(row: dict[str, Any], *path: str) -> Any:
    value: Any = row
    for key in path:
        if not isinstance(value, dict) or key not in value:
            return None
        value = value[key]
    return value


def _pair(row: dict[str, Any], *path: str) -> str:
    return f"{_pct(_get(row, *path, 'seen'))}/{_pct(_get(row, *path, 'unseen'))}"


COLUMNS = (
    ("round", 5),
    ("update", 7),
    ("gained", 7),
    ("buffer", 7),
    ("carried", 8),
    ("rollout fast s/u", 17),
    ("fast+slow s/u", 14),
    ("expert/ep", 10),
    ("Test fast s/u", 14),
    ("TestB fast s/u", 15),
    ("train fast", 11),
)


def format_rounds(rows: list[dict[str, Any]]) -> str:
    """One line per round.

    ``rollout fast`` / ``fast+slow`` / ``expert/ep`` are the rollouts *of* round r (run by the checkpoint
    that entered it); ``Test`` / ``TestB`` / ``train`` fast are the evaluation of the checkpoint that left it
    (after its fine-tune, if any); ``s/u`` = seen / unseen categories.
    """
    head = "".join(f"{name:>{width}}" for name, width in COLUMNS)
    lines = [head]
    for row in rows:
        cells = [
            str(row["round"]),
            "yes" if row.get("updated") else ("base" if row["round"] == 0 else "no"),
            str(row.get("samples_gained", 0)),
            str(row.get("buffer_samples", 0)),
            str(row.get("carried_over", 0)),
            _pair(row, "rollout", "fast"),
            _pair(row, "rollout", "fast_slow"),
            "-" if _get(row, "rollout", "expert_calls_per_episode") is None
            else f"{_get(row, 'rollout', 'expert_calls_per_episode'):.2f}",
            _pair(row, "eval", "test"),
            _pair(row, "eval", "test_b"),
            _pct(_get(row, "eval", "train", "success")),
        ]  # fmt: skip
        lines.append("".join(f"{c:>{w}}" for c, (_, w) in zip(cells, COLUMNS, strict=True)))
    return "\n".join(lines)


def write_results(path: Path, results: dict[str, Any]) -> None:
    """Writes the results JSON atomically."""
    write_json_atomic(Path(path), results)
