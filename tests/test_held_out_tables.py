"""The held-out cause tables: the confusion matrix of one file, a row per file, the training summary."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_scvla.held_out_tables import (
    is_held_out,
    render_cause_comparison,
    render_cause_confusion,
    render_cause_places,
    training_summary,
)
from lerobot_scvla.results_tables import update_document


def _held(
    cause: dict[str, float], confusion: dict[str, dict[str, int]], training: dict | None = None
) -> dict:
    n = {t: sum(row.values()) for t, row in confusion.items()}
    out = {
        "command": ["figure_slow_system.py", "--detection_only"],
        "commit": "0123456789abcdef",
        "created": "2026-12-25T00:00:00Z",
        "checkpoint": "ckpt",
        "held_out": {"cause": cause, "cause_n": n, "cause_confusion": confusion, "auc_done_vs_failed": 0.9},
    }
    if training is not None:
        out["training"] = training
    return out


CONFUSION = {
    "position": {"position": 8, "rotation": 1, "both": 1},
    "rotation": {"position": 0, "rotation": 9, "both": 1},
    "both": {"position": 2, "rotation": 3, "both": 5},
}


def test_confusion_table_has_a_row_per_true_cause_with_its_accuracy() -> None:
    data = _held({"position": 0.8, "rotation": 0.9, "both": 0.5}, CONFUSION)
    assert is_held_out(data) and not is_held_out({"runs": []})
    table = render_cause_confusion(data)
    assert "| position (10) | 8 | 1 | 1 | 0.80 |" in table
    assert "| both (10) | 2 | 3 | 5 | 0.50 |" in table
    assert "`0123456789ab`" in table


def test_answers_render_by_where_the_contact_lay() -> None:
    """Each true cause and place is a row: its answers, the share right, split at the region's edge."""
    off = "on the target part, off the region"
    answers = [
        {"cause": "both", "answer": "both", "place": "on the object's body", "edge_px": 12.0},
        {"cause": "both", "answer": "position", "place": "on the object's body", "edge_px": 2.0},
        {"cause": "both", "answer": "rotation", "place": "on the object's body", "edge_px": 9.5},
        {"cause": "both", "answer": "rotation", "place": off, "edge_px": 1.0},
        {"cause": "rotation", "answer": "rotation", "place": "on the region", "edge_px": None},
        {"cause": "position", "answer": "position"},  # its scene did not regenerate: no place
    ]
    data = _held({"position": 0.8, "rotation": 0.9, "both": 0.5}, CONFUSION)
    data["held_out"]["cause_answers"] = answers
    table = render_cause_confusion(data)
    assert "| both | on the object's body | 3 | 1 | 1 | 1 | 0.33 | 0/1 | 1/2 |" in table
    assert "| both | on the target part, off the region | 1 | 0 | 1 | 0 | 0.00 | 0/1 | — |" in table
    assert "| rotation | on the region | 1 | 0 | 1 | 0 | 1.00 | — | — |" in table
    assert "\n| position | on" not in table  # no place: counted in the confusion matrix only
    assert "By the executed up's tilt" not in table  # the answers carry no tilt
    for a, tilt in zip(answers, (55.0, 45.0, 35.0, 62.0, 70.0, 10.0), strict=True):
        a["rotation_error_deg"] = tilt
    table = render_cause_confusion(data)
    assert "| 0–30° | 1 | 1.00 | 1.00 |" in table  # a position failure answered position: no rotation seen
    assert "| 30–40° | 1 | 1.00 | 0.00 |" in table  # both answered rotation: the rotation seen, not the place
    assert "| 40–50° | 1 | 0.00 | 0.00 |" in table  # both answered position: the rotation missed
    assert "| ≥ 60° | 2 | 1.00 | 0.50 |" in table
    assert render_cause_places([{"cause": "both", "answer": "both"}], ["both"]) == []
    assert "By where" not in render_cause_confusion(
        _held({"position": 0.8, "rotation": 0.9, "both": 0.5}, CONFUSION)
    )


def test_comparison_has_a_row_per_checkpoint_and_its_lowest_cause() -> None:
    cause_only = {"dataset": "local/fail", "steps": 100, "batch_size": 8, "families": {"cause": 1.0}}
    everything = {**cause_only, "families": dict.fromkeys(("fast", "detect", "cause", "correct"), 1.0)}
    a = _held({"position": 0.8, "rotation": 0.9, "both": 0.5}, CONFUSION, cause_only)
    b = _held({"position": 0.7, "rotation": 0.6, "both": 0.65}, CONFUSION, everything)
    table = render_cause_comparison([a, b])
    assert "| `local/fail`, 100 steps × 8, cause 1 | 0.80 | 0.90 | 0.50 | 0.50 | — |" in table
    assert "| `local/fail`, 100 steps × 8, all prompts | 0.70 | 0.60 | 0.65 | 0.60 | 0.900 |" in table


def test_comparison_refuses_files_of_different_test_sets() -> None:
    other = {**CONFUSION, "both": {"position": 1, "rotation": 0, "both": 0}}
    with pytest.raises(ValueError, match="different failures"):
        render_cause_comparison([_held({}, CONFUSION), _held({}, other)])


def test_training_summary_reads_the_checkpoint_train_config(tmp_path: Path) -> None:
    assert training_summary(tmp_path) == {}
    cfg = {
        "dataset": {"repo_id": "local/x"},
        "steps": 40,
        "batch_size": 4,
        "seed": 2,
        "policy": {
            "optimizer_lr": 1e-3,
            "cofinetune": {
                "fast_weight": 0.0,
                "detect_weight": 0.0,
                "cause_weight": 2.0,
                "correct_weight": 0.0,
            },
            "augment": {"view_rotation_deg": 5.0},
            "ablations": {"cause_surface": True},
            "backbone": "tiny",
            "tiny": {"image_grid": 8, "vision_trainable_stages": 2},
        },
    }
    (tmp_path / "train_config.json").write_text(json.dumps(cfg))
    summary = training_summary(tmp_path)
    assert summary["families"] == {"cause": 2.0} and summary["steps"] == 40
    assert summary["view_rotation_deg"] == 5.0 and summary["image_grid"] == 8
    assert summary["vision_trainable_stages"] == 2 and summary["trained_steps"] is None
    assert summary["seed"] == 2
    table = render_cause_confusion(
        {**_held({"position": 1, "rotation": 1, "both": 1}, CONFUSION), "training": summary}
    )
    assert (
        "Trained on `local/x`, 40 steps × 4, cause 2, 8×8 image tokens, the encoder's last 2 stages trained, "
        "view rotation 5°, the surface at the contact quoted, peak lr 0.001, seed 2." in table
    )


ALL_RIGHT = {"position": 1.0, "rotation": 1.0, "both": 1.0}


def test_training_summary_says_when_a_checkpoint_is_mid_run(tmp_path: Path) -> None:
    """A checkpoint saved before the end of its run is labelled with its own step, not the run's length."""
    model = tmp_path / "checkpoints" / "004000" / "pretrained_model"
    model.mkdir(parents=True)
    cfg = {"dataset": {"repo_id": "local/x"}, "steps": 16000, "batch_size": 8, "policy": {}}
    (model / "train_config.json").write_text(json.dumps(cfg))
    state = model.parent / "training_state"
    state.mkdir()
    (state / "training_step.json").write_text(json.dumps({"step": 4000}))
    summary = training_summary(model)
    assert summary["trained_steps"] == 4000 and summary["steps"] == 16000
    table = render_cause_confusion({**_held(ALL_RIGHT, CONFUSION), "training": summary})
    assert "Trained on `local/x`, 4000 of 16000 steps × 8, " in table
    (state / "training_step.json").write_text(json.dumps({"step": 16000}))
    table = render_cause_confusion({**_held(ALL_RIGHT, CONFUSION), "training": training_summary(model)})
    assert "Trained on `local/x`, 16000 steps × 8, " in table


def test_documents_regenerate_held_out_tables(tmp_path: Path) -> None:
    (tmp_path / "a.json").write_text(
        json.dumps(_held({"position": 0.8, "rotation": 0.9, "both": 0.5}, CONFUSION))
    )
    (tmp_path / "b.json").write_text(
        json.dumps(_held({"position": 0.1, "rotation": 0.2, "both": 0.3}, CONFUSION))
    )
    doc = tmp_path / "doc.md"
    doc.write_text(
        "<!-- results-table: a.json -->\nstale\n<!-- /results-table -->\n"
        "<!-- results-table: a.json b.json -->\nstale\n<!-- /results-table -->\n"
    )
    text, changed = update_document(doc, tmp_path)
    assert changed == ["a.json", "a.json b.json"]
    assert "| both (10) | 2 | 3 | 5 | 0.50 |" in text and "| 0.10 | 0.20 | 0.30 | 0.10 |" in text
