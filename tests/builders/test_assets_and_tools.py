"""Builds from a PartNet-Mobility folder, and LeRobot's own dataset tools on a built dataset."""

from __future__ import annotations

import shutil
import subprocess

import numpy as np
import pytest

from lerobot_scvla import keys, schema
from lerobot_scvla.policy.train import offline_env
from lerobot_scvla.scenes import shape_in_split
from tests.builders.conftest import build_tiny_dataset
from tests.conftest import venv_command
from tests.sim.test_partnet import write_cabinet

pytestmark = pytest.mark.render


def test_build_from_a_partnet_folder(render_device, tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    assets = tmp_path / "partnet"
    write_cabinet(assets / "7101")
    split = "train" if shape_in_split("StorageFurniture", 7101, "train") else "test"
    built = build_tiny_dataset(
        tmp_path / "ds",
        repo_id="local/scvla_partnet",
        task="StorageFurniture",
        split=split,
        assets=str(assets),
        num_success=2,
        num_failure=1,
        corrections_per_failure=1,
        shard_size=3,
    )
    ds = LeRobotDataset(built.repo_id, root=built.root, depth_output_unit="m")
    assert len(ds) == 3
    successes = [int(ds[i][keys.ATTEMPT_SUCCESS]) for i in range(len(ds))]
    assert sorted(successes) == [0, 1, 1]
    assert ds.meta.tasks.index[0] in ("open the door", "open the drawer")


def test_builder_refuses_a_category_the_folder_lacks(tmp_path):
    from dataset_builders.config import BuildDatasetConfig

    write_cabinet(tmp_path / "7101")
    with pytest.raises(ValueError, match="No object in .* for Laptop"):
        BuildDatasetConfig(task="Laptop", assets=str(tmp_path))


def test_lerobot_edit_dataset_deletes_and_splits(tiny_dataset, tmp_path):
    """Every feature is flat, so LeRobot's own tools (and their statistics) handle every column."""
    from lerobot.datasets.dataset_tools import split_dataset
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    src = tmp_path / "src"
    shutil.copytree(tiny_dataset.root, src)
    out = tmp_path / "deleted"
    cmd = [
        venv_command("lerobot-edit-dataset"), f"--repo_id={tiny_dataset.repo_id}", f"--root={src}",
        f"--new_repo_id={tiny_dataset.repo_id}_deleted", f"--new_root={out}",
        "--operation.type=delete_episodes", "--operation.episode_indices=[0, 2]",
    ]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=offline_env(), timeout=600)
    assert proc.returncode == 0, (proc.stdout + proc.stderr)[-3000:]
    original = LeRobotDataset(tiny_dataset.repo_id, root=src, depth_output_unit="m")
    deleted = LeRobotDataset(f"{tiny_dataset.repo_id}_deleted", root=out, depth_output_unit="m")
    assert len(deleted) == len(original) - 2
    np.testing.assert_array_equal(deleted[0][keys.CANDIDATES].numpy(), original[1][keys.CANDIDATES].numpy())
    assert deleted.meta.stats[keys.INTRINSICS]["mean"].shape == (9,)

    parts = split_dataset(original, splits={"a": 0.5, "b": 0.5}, output_dir=tmp_path / "split")
    assert sum(len(p) for p in parts.values()) == len(original)
    first = parts["a"][0]
    assert first[keys.EXTRINSICS].shape == (12,)
    assert first[keys.CANDIDATES].reshape(-1, 9).shape == (schema.MAX_CANDIDATES, 9)
