"""Cross-fitting folds: by object shape, stable, balanced; the position expert's data leaves a fold out."""

from __future__ import annotations

from pathlib import Path

import pytest

from lerobot_scvla.experts.folds import check_fold, scene_fold, shape_fold
from lerobot_scvla.scenes import SceneKey

PARTNET_DEV = Path(__file__).resolve().parents[3] / "shared" / "partnet_dev"


def test_shape_fold_is_stable_in_range_and_balanced():
    folds = [shape_fold("Microwave", i, 2) for i in range(1000)]
    assert folds == [shape_fold("Microwave", i, 2) for i in range(1000)]  # no per-process hash seed
    assert set(folds) == {0, 1} and 430 <= sum(folds) <= 570
    assert {shape_fold("Box", i, 3) for i in range(200)} == {0, 1, 2}
    assert [shape_fold("Box", i, 2) for i in range(50)] != [shape_fold("Laptop", i, 2) for i in range(50)]
    with pytest.raises(ValueError, match="folds must be >= 1"):
        shape_fold("Box", 0, 0)


def test_scene_shape_id_is_the_scenes_shape():
    from lerobot_scvla.sim.spec import make_scene_spec, scene_shape_id

    for index in range(6):
        key = SceneKey("Microwave", "train", 0, index)
        assert scene_shape_id(key) == make_scene_spec(key).obj.shape_id
        assert scene_fold(key, 2) == shape_fold("Microwave", scene_shape_id(key), 2)


@pytest.mark.skipif(not PARTNET_DEV.is_dir(), reason=f"{PARTNET_DEV} (PartNet objects) is absent")
def test_every_scene_of_one_partnet_object_is_in_one_fold():
    from lerobot_scvla.sim.spec import scene_shape_id

    by_shape: dict[int, set[int]] = {}
    for index in range(12):
        key = SceneKey("StorageFurniture", "train", 0, index)
        by_shape.setdefault(scene_shape_id(key, str(PARTNET_DEV)), set()).add(
            scene_fold(key, 2, str(PARTNET_DEV))
        )
    assert all(len(folds) == 1 for folds in by_shape.values())


def test_check_fold_names_the_problem():
    check_fold(0, -1)
    check_fold(3, 2)
    with pytest.raises(ValueError, match="needs folds >= 2"):
        check_fold(0, 0)
    with pytest.raises(ValueError, match=r"must be in 0\.\.1"):
        check_fold(2, 2)
    with pytest.raises(ValueError, match=r"must be in 0\.\.1"):
        check_fold(2, -1)
    with pytest.raises(ValueError, match="must be >= 0"):
        check_fold(-2, -1)


def test_position_dataset_config_checks_its_fold():
    from lerobot_scvla.experts.train_position import PositionDatasetConfig

    assert PositionDatasetConfig(folds=2, holdout_fold=1).holdout_fold == 1
    with pytest.raises(ValueError, match="holdout_fold=2"):
        PositionDatasetConfig(folds=2, holdout_fold=2)


def test_the_folds_partition_the_position_experts_scenes(tiny_dataset):
    from lerobot_scvla.experts.position_data import load_position_samples

    seed = tiny_dataset.flags["seed"]
    every = load_position_samples(tiny_dataset.repo_id, tiny_dataset.root, dense_labels=False)
    without = [
        load_position_samples(
            tiny_dataset.repo_id, tiny_dataset.root, dense_labels=False, folds=2, holdout_fold=i
        )
        for i in (0, 1)
    ]
    scenes = {s.scene for s in every}
    tagged = load_position_samples(tiny_dataset.repo_id, tiny_dataset.root, dense_labels=False, folds=2)
    assert [s.scene for s in tagged] == [s.scene for s in every] and {s.fold for s in every} == {-1}
    left = [{s.scene for s in w} for w in without]
    assert left[0] | left[1] == scenes and not left[0] & left[1]  # each scene is left out once
    for i, kept in enumerate(left):
        for cat, split, index in kept:
            assert scene_fold(SceneKey(cat, split, seed, index), 2) != i
        assert kept == {s.scene for s in tagged if s.fold != i}  # what the experts stage trains fold i on
