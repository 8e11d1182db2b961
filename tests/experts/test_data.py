"""The position expert learns from a real builder dataset: labels line up, the train command runs."""

import json
import subprocess

import numpy as np
import pytest

from tests.conftest import venv_command

pytestmark = [pytest.mark.slow, pytest.mark.render]


def test_builder_dataset_gives_aligned_labels(tiny_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.experts.position_data import load_position_samples

    samples = load_position_samples(tiny_dataset.repo_id, tiny_dataset.root)
    ds = LeRobotDataset(tiny_dataset.repo_id, root=tiny_dataset.root)
    scenes = {(int(ds[i]["scene.category"]), int(ds[i]["scene.index"])) for i in range(len(ds))}
    assert len(samples) == len(scenes)
    with_mask = [s for s in samples if s.mask is not None]
    assert len(with_mask) >= len(samples) - 2
    inside = {1.0: [], 0.0: []}
    for s in with_mask:
        assert s.mask.shape == s.view.depth.shape and s.view.valid[s.mask].mean() > 0.9
        for (u, v), label in zip(s.contacts, s.labels, strict=True):
            inside[float(label)].append(bool(s.mask[v, u]))
    assert inside[1.0] and np.mean(inside[1.0]) > 0.8  # successful contacts lie on the region
    assert not any(inside[0.0])  # position failures never do


def test_train_command_on_a_builder_dataset(tiny_dataset, tmp_path):
    from lerobot_scvla.experts.position import PositionExpert

    out = tmp_path / "position"
    cmd = [
        venv_command("scvla-train-position-expert"),
        f"--dataset.repo_id={tiny_dataset.repo_id}",
        f"--dataset.root={tiny_dataset.root}",
        f"--output_dir={out}",
        "--steps=4",
        "--batch_size=4",
        "--model.input_size=32",
        "--model.widths=[8,8,8,8]",
        "--eval_every=4",
        "--log_every=1",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    assert "Position expert saved to" in proc.stdout
    expert = PositionExpert.from_pretrained(out)
    assert expert.config.input_size == 32 and "open" in expert.config.task_vocab
    info = json.loads((out / "train_info.json").read_text())
    assert info["steps"] == 4 and info["scenes"]["train"] > 0
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert again.returncode == 2 and "--overwrite=true" in again.stderr


def test_relabel_with_the_learned_experts(tiny_dataset, position_checkpoint, tmp_path):
    """``scvla-relabel-dataset --experts=learned``: failure frames get the learned experts' candidates."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla import keys
    from lerobot_scvla.schema import CandidateSource

    root = tmp_path / "relabelled"
    cmd = [
        venv_command("scvla-relabel-dataset"),
        f"--src_repo_id={tiny_dataset.repo_id}",
        f"--src_root={tiny_dataset.root}",
        "--repo_id=local/scvla_tiny_learned",
        f"--root={root}",
        "--experts=learned",
        f"--expert_path={position_checkpoint}",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-3000:]
    info = json.loads((root / "meta" / "scvla_build.json").read_text())
    assert info["experts"] == "learned" and info["relabel_stats"]["failures"] >= 1
    ds = LeRobotDataset("local/scvla_tiny_learned", root=root, depth_output_unit="m")
    failures = [ds[i] for i in range(len(ds)) if int(ds[i][keys.FAILURE_ID]) >= 0]
    assert failures
    for item in failures:
        assert int(item[keys.CANDIDATE_SOURCE]) == CandidateSource.LEARNED
        cands = item[keys.CANDIDATES].numpy().reshape(-1, 9)[item[keys.CANDIDATE_MASK].numpy() == 1]
        assert len(cands) >= 1
        np.testing.assert_allclose(np.linalg.norm(cands[:, 3:6], axis=1), 1.0, atol=1e-5)
