"""examples/cause_probe.py on the session's tiny dataset: failures load once each, a variant trains."""

from __future__ import annotations

import json

import pytest

from tests.conftest import load_example


def _probe():
    return load_example("cause_probe")


def test_channels_of_each_variant():
    probe = _probe()
    assert probe.channels(False, False) == list(range(6))
    assert probe.channels(True, True) == [*range(7), *range(7, 14)]
    assert probe.channels(False, True) == [*range(6), *range(7, 13)]


@pytest.mark.render
def test_probe_runs_on_a_built_dataset(tiny_dataset, tmp_path):
    probe = _probe()
    images, poses, labels = probe.load_failures(tiny_dataset.repo_id, str(tiny_dataset.root), 12.0)
    assert images.shape[1:] == (14, probe.SIZE, probe.SIZE) and poses.shape == (len(labels), 9)
    assert len(labels) == tiny_dataset.flags["num_failure"]  # each failure once, not once per correction
    out = tmp_path / "probe.json"
    args = [f"--train_root={tiny_dataset.root}", f"--train_repo_id={tiny_dataset.repo_id}",
            f"--test_root={tiny_dataset.root}", f"--test_repo_id={tiny_dataset.repo_id}", "--epochs=1",
            f"--results_file={out}"]  # fmt: skip
    assert probe.main(args) == 0
    record = json.loads(out.read_text())
    assert set(record["variants"]) == set(probe.VARIANTS)
    confusion = record["variants"]["rgb, global"]["confusion"]
    assert sum(sum(row.values()) for row in confusion.values()) == len(labels)
