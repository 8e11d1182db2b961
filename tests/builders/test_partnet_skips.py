"""One unusable PartNet-Mobility object never stops a build: it is skipped with one line and reported."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from lerobot_scvla.build_info import read_build_info
from lerobot_scvla.sim.partnet.cache import PARTNET_CACHE_ENV
from lerobot_scvla.sim.partnet.errors import PartNetWarning
from tests.builders.conftest import build_tiny_dataset
from tests.sim.test_partnet import write_cabinet

DEV = Path(__file__).resolve().parents[3] / "shared" / "partnet_dev"


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv(PARTNET_CACHE_ENV, str(tmp_path / "cache"))


def write_broken_objects(root: Path, category: str) -> dict[str, str]:
    """Two unusable objects of ``category``: malformed XML, and a URDF whose only mesh is missing."""
    bad_xml = root / "7990"
    bad_xml.mkdir(parents=True)
    (bad_xml / "mobility.urdf").write_text('<robot name="x"><link name="base"></robot')
    (bad_xml / "meta.json").write_text(json.dumps({"model_cat": category}))
    no_mesh = root / "7991"
    (no_mesh / "textured_objs").mkdir(parents=True)
    (no_mesh / "mobility.urdf").write_text(
        '<robot name="y"><link name="base"><visual><geometry><mesh filename="textured_objs/gone.obj"/>'
        "</geometry></visual></link></robot>"
    )
    (no_mesh / "meta.json").write_text(json.dumps({"model_cat": category}))
    return {"7990": "not a readable URDF", "7991": "the base has no usable mesh"}


def test_init_worker_never_breaks_the_pool(monkeypatch):
    from dataset_builders import build

    def fail(cfg):
        raise ValueError("no object loads")

    monkeypatch.setattr(build, "make_world", fail)
    build._init_worker(object(), None)
    with pytest.raises(RuntimeError, match="could not start: ValueError: no object loads"):
        build._worker_build(object(), 0, "/nonexistent")
    build._WORKER.clear()


@pytest.mark.render
def test_build_over_a_folder_with_broken_objects_reports_the_skips(render_device, tmp_path, monkeypatch):
    assets = tmp_path / "partnet"
    if (DEV / "10797").is_dir():  # a real fridge, through a symlink (never a copy)
        assets.mkdir()
        (assets / "10797").symlink_to(DEV / "10797")
        category, good = "Refrigerator", "10797"
    else:
        write_cabinet(assets / "7101")
        category, good = "StorageFurniture", "7101"
    broken = write_broken_objects(assets, category)
    split_file = tmp_path / "split.json"
    split_file.write_text(json.dumps({"train": [good, *broken], "test": [good]}))
    with pytest.warns(PartNetWarning, match="skipped PartNet-Mobility object 799"):
        built = build_tiny_dataset(
            tmp_path / "ds",
            repo_id="local/scvla_partnet_skips",
            task=category,
            split="train",
            assets=str(assets),
            split_file=str(split_file),
            num_success=2,
            num_failure=0,
            shard_size=2,
        )
    info = read_build_info(built.root)
    assert set(info["skipped_objects"]) == set(broken)
    for model_id, why in broken.items():
        assert why in info["skipped_objects"][model_id]
    assert info["params"]["split_file"] == str(split_file)
