"""Offline keyframe evaluation: the scores, the results file and its table, and the whole simulated chain."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lerobot_scvla.results_tables import render_file
from lerobot_scvla.robot.keyframe_eval import (
    KeyframeScore,
    PolicyScores,
    format_table,
    format_task_table,
    render_results_table,
    results_json,
    score_keyframe,
)

REPO = Path(__file__).resolve().parents[2]


def _pose(point, up, forward, gripper=None):
    return np.array([*point, *up, *forward, *([] if gripper is None else [gripper])], dtype=float)


def test_scores_are_distances_in_cm_and_angles_in_degrees():
    recorded = _pose([0.1, 0.0, 0.5], [0, 0, 1], [1, 0, 0], 1.0)
    predicted = _pose([0.1, 0.03, 0.54], [0, 1, 1], [2, 0, 0], 0.2)
    score = score_keyframe(predicted, recorded, 3, 40)
    assert score.position_cm == pytest.approx(5.0)
    assert score.up_deg == pytest.approx(45.0) and score.forward_deg == pytest.approx(0.0, abs=1e-6)
    assert score.gripper_correct is False and not score.stopped
    nine = score_keyframe(predicted[:9], recorded, 3, 40)
    assert nine.gripper_correct is None
    stop = score_keyframe(np.zeros(10), recorded, 3, 40)
    assert stop.stopped and stop.up_deg == 180.0


def test_results_file_renders_the_docs_table(tmp_path):
    rows = [
        PolicyScores("A", "/a", "scvla", 10, [KeyframeScore(0, 5, 2.0, 10.0, 20.0, True, False)] * 2),
        PolicyScores("B", "/b", "act", 9, [KeyframeScore(0, 5, 4.0, 30.0, 40.0, None, False)] * 2),
    ]
    data = results_json(
        rows,
        command=["scvla-eval-keyframes"],
        dataset={"episodes": [7], "keyframes": 2, "description": "test"},
        commit="abc",
        created="2026-12-20",
    )
    path = tmp_path / "kf.json"
    path.write_text(json.dumps(data))
    table = render_file(path)
    assert table == render_results_table(data) and format_table(rows) in table
    assert "| A | scvla | 2 | 2.0 / 2.0 | 10.0 | 20.0 | 1.00 |" in table
    assert "| B | act | 2 | 4.0 / 4.0 | 30.0 | 40.0 | n/a |" in table


@pytest.mark.slow
@pytest.mark.render
def test_the_simulated_so101_chain_records_builds_fine_tunes_and_scores(tmp_path, render_device):
    from tests.cpl.scripted import make_base_checkpoint

    sim = make_base_checkpoint(tmp_path / "sim_checkpoint")
    results = tmp_path / "results.json"
    cmd = [
        sys.executable, str(REPO / "examples" / "so101_sim_keyframes.py"),
        f"--output_dir={tmp_path / 'chain'}", "--episodes=3", "--held_out=1", "--steps=4",
        "--batch_size=4", f"--sim_checkpoint={sim}", f"--results_file={results}",
    ]  # fmt: skip
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=900, cwd=REPO)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    data = json.loads(results.read_text())
    names = [r["name"] for r in data["rows"]]
    assert len(names) == 5 and names[-1].startswith("Mean training keyframe")
    by_name = {r["name"]: r for r in data["rows"]}
    fine_tuned = by_name["SC-VLA, simulation checkpoint fine-tuned (full, fast prompt)"]
    assert fine_tuned["action_dim"] == 10 and fine_tuned["gripper_accuracy"] is not None
    assert by_name["SC-VLA, simulation checkpoint without fine-tuning"]["gripper_accuracy"] is None
    assert by_name["LeRobot ACT (ResNet-18 from scratch)"]["action_dim"] == 10
    for row in data["rows"]:
        assert row["keyframes"] == len(row["per_keyframe"]) > 0
        assert all(k["episode_index"] == 2 for k in row["per_keyframe"])  # only the held-out episode
        assert np.isfinite(row["position_cm_mean"])
    summary = json.loads((tmp_path / "chain" / "keyframes" / "meta" / "keyframes_summary.json").read_text())
    assert summary["pose_frame"] == "camera" and summary["totals"]["keyframes"] >= 3 * 5


def test_keyframes_of_several_tasks_get_a_table_per_task_and_keyframe_index(tmp_path):
    def score(task, index, cm, right):
        return KeyframeScore(index, index, cm, 0.0, 0.0, right, False, task)

    usb = [score("take the usb out", i, cm, right) for i, cm, right in [(0, 1.0, True), (1, 3.0, False)]]
    keyframes = [*usb, score("close the box", 0, 5.0, True), score("take the usb out", 1, 5.0, True)]
    row = PolicyScores("A", "/a", "scvla", 10, keyframes)
    assert list(row.by_task_and_index()) == ["close the box", "take the usb out"]
    table = format_task_table([row])
    assert "| A | close the box | 1 | 5.0 | 1.00 |" in table
    assert "| A | take the usb out | 3 | 1.0 / 4.0 | 1.00 / 0.50 |" in table  # index 1: median of 3 and 5
    data = results_json([row], command=["x"], dataset={}, commit="abc", created="2026-12-24")
    path = tmp_path / "kf.json"
    path.write_text(json.dumps(data))
    assert table in render_file(path)
    one_task = PolicyScores("B", "/b", "act", 10, usb)
    assert format_task_table([one_task]) == "" and "by keyframe index" not in render_results_table(
        results_json([one_task], command=["x"], dataset={}, commit="abc", created="2026-12-24")
    )
    old = KeyframeScore(**{k: v for k, v in vars(usb[0]).items() if k != "task"})  # a file without tasks
    assert old.task == ""
