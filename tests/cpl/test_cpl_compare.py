"""``scvla-cpl-compare``: runs side by side, the last round against the base paired by scene, and refusals."""

from __future__ import annotations

import json

import pytest

from lerobot_scvla.cpl.compare import (
    compare_runs,
    main,
    plot_comparison,
    render_comparison_table,
    success_with_split,
)
from lerobot_scvla.results_tables import render_file

SCENES = [("Box", i) for i in range(10)]


def _eval(successes: list[int]) -> dict:
    return {
        "success": sum(successes) / len(successes),
        "seen": sum(successes) / len(successes),
        "unseen": None,
        "episodes": [[c, i, s] for (c, i), s in zip(SCENES, successes, strict=True)],
    }


def _write_run(folder, method: str, last: list[int], scenes_task: str = "Box") -> None:
    base = [1, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    config = {
        "method": method, "ema_decay": 0.999, "ema_granularity": "step", "policy": {"path": "ckpt"},
        "scenes": {"task": scenes_task, "per_category": 10, "train_per_category": 0}, "samples_per_update": 4,
        "steps_per_update": 10, "batch_size": 8, "lr": 1e-4, "max_corrections": 3, "expert": "learned",
        "expert_path": "x", "correct_with": "candidate", "output_dir": str(folder),
    }  # fmt: skip
    rounds = [
        {"round": 0, "updated": False, "samples_gained": 0, "buffer_samples": 0, "seconds": 60,
         "eval": {"test": _eval(base), "test_b": _eval(base)}},
        {"round": 1, "updated": True, "samples_gained": 5, "buffer_samples": 5, "seconds": 120,
         "rollout": {"fast": {"success": 0.1}, "fast_slow": {"success": 0.6},
                     "expert_calls_per_episode": 1.5},
         "eval": {"test": _eval(last), "test_b": _eval(base)}},
    ]  # fmt: skip
    folder.mkdir(parents=True)
    (folder / "rounds.json").write_text(json.dumps({"config": config, "rounds": rounds}))


def test_compare_pairs_the_last_round_with_the_base(tmp_path):
    _write_run(tmp_path / "ema", "ema", last=[1, 1, 1, 1, 1, 0, 0, 0, 0, 0])
    _write_run(tmp_path / "ft", "finetune", last=[0, 0, 0, 0, 0, 0, 0, 0, 0, 0])
    data = compare_runs([str(tmp_path / "ema"), str(tmp_path / "ft")])
    ema, ft = data["runs"]
    assert ema["label"] == "ema (α=0.999, per step)" and ft["label"] == "finetune"
    d, lo, hi, n = ema["last_vs_base"]["test"]
    assert (d, n) == (0.4, 10) and lo <= d <= hi and lo > 0
    assert ema["last_vs_base"]["test_b"][0] == 0.0 and ema["last_vs_base"]["train"] is None
    assert ft["last_vs_base"]["test"][0] == -0.1
    assert ema["rounds"][1]["rollout_fast_slow"] == 0.6
    table = render_comparison_table(data)
    assert "| ema (α=0.999, per step) | 0 | base |" in table and "+40.0% [" in table and "(n=10)" in table
    assert data["round"] == 1 and "round 1 − base" in table
    seen_split = {**ema["rounds"][1], "test_seen_unseen": [0.5, None], "test": 0.4}
    assert success_with_split(seen_split, "test") == "40.0% (50% / —)"
    assert success_with_split({"test": 0.4, "test_seen_unseen": [None, None]}, "test") == "40.0%"
    png = plot_comparison(data, tmp_path / "plot.png")
    assert png.stat().st_size > 1000

    results = tmp_path / "cmp.json"
    assert main([f"--runs=[{tmp_path / 'ema'},{tmp_path / 'ft'}]", f"--results_file={results}"]) == 0
    assert render_file(results) == render_comparison_table(json.loads(results.read_text()))


def test_runs_on_other_scenes_or_unfinished_are_refused(tmp_path, capsys):
    _write_run(tmp_path / "a", "ema", last=[1] * 10)
    _write_run(tmp_path / "b", "finetune", last=[1] * 10, scenes_task="Laptop")
    with pytest.raises(ValueError, match="differs .* in 'scenes'.*same scenes"):
        compare_runs([str(tmp_path / "a"), str(tmp_path / "b")])
    with pytest.raises(ValueError, match="--round=2: every run has rounds 1 to 1"):
        compare_runs([str(tmp_path / "a")], at_round=2)
    assert main([f"--runs=[{tmp_path / 'a'},{tmp_path / 'missing'}]"]) == 2
    assert "rounds.json does not exist" in capsys.readouterr().out
