"""examples/fast_scaling.py: the per-point files combine into one results file per split, and plot."""

from __future__ import annotations

from pathlib import Path

import pytest

from lerobot_scvla.results_file import EpisodeOutcome, ResultsFile, RunResult
from lerobot_scvla.results_tables import render_table
from tests.conftest import load_example


def _module():
    return load_example("fast_scaling")


def _point(path: Path, outcomes: list[bool], scenes: dict, commit: str = "c0") -> None:
    episodes = [EpisodeOutcome("Box", i, ok, 1) for i, ok in enumerate(outcomes)]
    fast = RunResult("SC-VLA fast", {"policy": "scvla", "attempts": 1, "data": "build"},
                     sum(outcomes) / len(outcomes), len(outcomes), 1.0, {}, episodes=episodes)  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    ResultsFile("make demo", ["scvla-demo"], commit, "lock", {"torch_threads": "2"}, "2026-12-24T00:00:00Z",
                scenes, [fast], reference="").save(path)  # fmt: skip


def test_combine_names_points_and_faces_the_default(tmp_path):
    fs = _module()
    scenes = {"episodes": 4, "description": "4 Box scenes"}
    outcomes = {(600, 800): [True, False, False, False], (600, 2400): [True, True, False, False],
                (2400, 800): [True, True, True, False], (2400, 2400): [True] * 4}  # fmt: skip
    for (frames, steps), o in outcomes.items():
        _point(fs.point_file(tmp_path, frames, steps, "seen"), o, scenes)
    results = fs.combine(tmp_path, [600, 2400], [800, 2400], "seen", ["python", "examples/fast_scaling.py"])
    assert results.reference == "Fast, 600 frames, 800 steps"
    assert [r.settings["frames"] for r in results.runs] == [600, 600, 2400, 2400]
    assert results.run("Fast, 2400 frames, 2400 steps").success == 1.0
    assert results.commit == "c0" and results.scenes == scenes
    table = render_table(results)
    assert "frames=2400" in table and "+75.0%" in table  # 4/4 against 1/4 on the same scenes
    png = fs.plot({"seen": results, "unseen": results}, tmp_path / "scaling.png")
    assert png.stat().st_size > 1000


def test_combine_refuses_points_on_other_scenes(tmp_path):
    fs = _module()
    _point(fs.point_file(tmp_path, 600, 800, "seen"), [True, False], {"episodes": 2})
    _point(fs.point_file(tmp_path, 2400, 800, "seen"), [True, True], {"episodes": 3})
    with pytest.raises(ValueError, match="different scenes"):
        fs.combine(tmp_path, [600, 2400], [800], "seen", [])


def test_data_size_must_split_into_successes_and_failures(tmp_path):
    with pytest.raises(ValueError, match="multiple of 4"):
        _module().run_point(tmp_path, 601, 800, 800, {"seen": 1})
