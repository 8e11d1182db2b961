"""Results files and the tables generated from them."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_scvla.results_file import EpisodeOutcome, ResultsFile, RunResult, paired_difference
from lerobot_scvla.results_tables import main, render_table, update_document

REPO = Path(__file__).resolve().parents[1]


def _run(name: str, outcomes: list[bool], attempts: int = 1) -> RunResult:
    episodes = [EpisodeOutcome("Box", i, ok, attempts) for i, ok in enumerate(outcomes)]
    return RunResult(
        name=name,
        settings={"policy": "scvla", "attempts": attempts},
        success=sum(outcomes) / len(outcomes),
        n_episodes=len(outcomes),
        attempts_per_episode=float(attempts),
        per_category={"Box": sum(outcomes) / len(outcomes)},
        episodes=episodes,
    )


def _file(runs: list[RunResult], reference: str = "") -> ResultsFile:
    return ResultsFile(
        title="t", command=["scvla-demo"], commit="abc", lock_sha256="0", environment={},
        created="2026-12-18",
        scenes={"episodes": 4, "description": "4 Box scenes"}, runs=runs, reference=reference,
    )  # fmt: skip


def test_round_trip_and_lookup(tmp_path):
    results = _file([_run("a", [True, False, True, True]), _run("b", [False] * 4)], reference="b")
    loaded = ResultsFile.load(results.save(tmp_path / "r.json"))
    assert loaded == results and loaded.run("a").episodes[2].success
    with pytest.raises(KeyError, match="runs: a, b"):
        loaded.run("c")
    data = json.loads((tmp_path / "r.json").read_text())
    data["version"] = 99
    (tmp_path / "r.json").write_text(json.dumps(data))
    with pytest.raises(ValueError, match="version 99"):
        ResultsFile.load(tmp_path / "r.json")


def test_paired_difference_pairs_by_scene():
    a, b = _run("a", [True, True, False, True]), _run("b", [False, True, False, False])
    diff, lo, hi, pairs = paired_difference(a, b, n_boot=2000)
    assert diff == pytest.approx(0.5) and pairs == 4 and lo <= diff <= hi
    same, lo0, hi0, _ = paired_difference(a, a)
    assert same == lo0 == hi0 == 0.0
    other = _run("c", [True])
    other.episodes = [EpisodeOutcome("Laptop", 0, True, 1)]
    with pytest.raises(ValueError, match="share no episode"):
        paired_difference(a, other)


def test_table_rows_settings_and_reference():
    experts, fast = _run("Experts x4", [True, False, True, False], 4), _run("fast", [True, True, True, False])
    results = _file([experts, fast], reference="Experts x4")
    table = render_table(results)
    assert "| Experts x4 | scvla, attempts=4 | 50.0% | 4.00 | — | — |" in table
    assert "| fast | scvla, attempts=1 | 75.0% | 1.00 | — | +25.0% [" in table
    assert "vs Experts x4 (paired, 95 % CI)" in table and "4 episodes per row: 4 Box scenes" in table


def test_per_category_columns_when_the_scenes_ask_for_them():
    a, b = _run("a", [True, True, False, True]), _run("b", [False, True, False, False])
    a.per_category, b.per_category = {"close_box": 1.0, "take_usb_out": 0.5}, {"close_box": 0.0}
    results = _file([a, b], reference="b")
    results.scenes["columns"] = "per_category"
    table = render_table(results)
    assert "| row | settings | success | close_box | take_usb_out | vs b (paired, 95 % CI) |" in table
    assert "| a | scvla, attempts=1 | 75.0% | 100% | 50% | +50.0% [" in table
    assert "| b | scvla, attempts=1 | 25.0% | 0% | — | — |" in table


def test_documents_regenerate_and_check(tmp_path, capsys):
    (tmp_path / "docs" / "results").mkdir(parents=True)
    _file([_run("a", [True, False])]).save(tmp_path / "docs" / "results" / "x.json")
    marked = "intro\n<!-- results-table: docs/results/x.json -->\nstale\n<!-- /results-table -->\nend\n"
    (tmp_path / "README.md").write_text(marked)
    assert main(["--root", str(tmp_path), "--check"]) == 1
    assert "docs/results/x.json" in capsys.readouterr().out
    assert main(["--root", str(tmp_path)]) == 0
    text = (tmp_path / "README.md").read_text()
    assert text.startswith("intro\n<!-- results-table") and text.endswith("<!-- /results-table -->\nend\n")
    assert "| a | scvla, attempts=1 | 50.0% |" in text
    assert main(["--root", str(tmp_path), "--check"]) == 0
    assert update_document(tmp_path / "README.md", tmp_path)[1] == []


def test_a_marker_with_several_files_compares_their_runs(tmp_path):
    (tmp_path / "docs" / "results").mkdir(parents=True)
    one = _file([_run("a", [True, False, True, False]), _run("b", [True, True, False, False])])
    one.environment = {"torch_threads": "2"}
    two = _file([_run("a", [True, False, True, False]), _run("b", [False, True, False, False], attempts=2)])
    two.environment, two.commit = {"torch_threads": "1"}, "def"
    one.save(tmp_path / "docs" / "results" / "one.json")
    two.save(tmp_path / "docs" / "results" / "two.json")
    marked = "<!-- results-table: docs/results/one.json docs/results/two.json -->\n<!-- /results-table -->\n"
    (tmp_path / "README.md").write_text(marked)
    assert main(["--root", str(tmp_path)]) == 0
    text = (tmp_path / "README.md").read_text()
    assert (
        "| row | `abc`, 2 threads, 2026-12-18 | `def`, 1 thread, 2026-12-18 | differs, `def`, 1 thread"
        in text
    )
    assert "| a | 50.0% | 50.0% | identical |" in text
    assert "| b | 50.0% | 25.0% | 1 of 4 episodes |" in text
    other = _file([_run("a", [True, False])])
    other.scenes = {"episodes": 2, "description": "2 Box scenes"}
    other.save(tmp_path / "docs" / "results" / "two.json")
    with pytest.raises(ValueError, match="evaluate different scenes"):
        main(["--root", str(tmp_path)])


def test_the_repository_tables_match_their_results_files():
    """The README's and the docs' generated tables are what their committed results files say."""
    assert main(["--root", str(REPO), "--check"]) == 0
