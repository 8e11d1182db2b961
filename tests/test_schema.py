import numpy as np
import pytest
import torch

from lerobot_scvla import keys, schema
from lerobot_scvla.pose import POSE_DIM
from lerobot_scvla.schema import CandidateSource, FailureCause


def test_feature_shapes():
    f = schema.dataset_features(64)
    assert f[keys.FRONT]["shape"] == (64, 64, 3)
    assert f[keys.DEPTH]["shape"] == (64, 64, 1)
    assert f[keys.DEPTH]["info"]["is_depth_map"] is True
    assert f[keys.ACTION]["shape"] == (POSE_DIM,)
    assert f[keys.CANDIDATES]["shape"] == (schema.MAX_CANDIDATES * POSE_DIM,)
    assert f[keys.INTRINSICS]["shape"] == (9,) and f[keys.EXTRINSICS]["shape"] == (12,)
    assert all(len(ft["shape"]) == 1 for k, ft in f.items() if ft["dtype"] != "image"), (
        "flat for dataset tools"
    )
    assert all(k.startswith("observation.") for k in schema.EXCLUDED_FROM_NORMALIZATION)
    assert all(f[k]["dtype"] != "string" for k in f), "facts stay numeric"


def test_failure_causes():
    assert FailureCause.from_errors(True, True) is FailureCause.BOTH
    assert FailureCause.from_errors(True, False) is FailureCause.POSITION
    assert FailureCause.from_errors(False, True) is FailureCause.ROTATION
    assert FailureCause.from_errors(False, False) is FailureCause.OTHER
    assert FailureCause.from_word(" Rotation ") is FailureCause.ROTATION
    with pytest.raises(ValueError, match="position"):
        FailureCause.from_word("gravity")
    assert [c.word for c in schema.ANSWERED_CAUSES] == ["position", "rotation", "both"]


def test_missing_feature_error_names_the_fix():
    with pytest.raises(KeyError, match="front_key"):
        schema.check_features({"action": {}})


def _frame(size: int, rng: np.random.Generator) -> dict:
    k = schema.MAX_CANDIDATES
    return {
        keys.FRONT: rng.integers(0, 255, (size, size, 3), dtype=np.uint8),
        keys.END_STATE: rng.integers(0, 255, (size, size, 3), dtype=np.uint8),
        keys.DEPTH: rng.uniform(0.5, 6.0, (size, size, 1)).astype(np.float32),
        keys.INTRINSICS: np.eye(3, dtype=np.float32).reshape(-1),
        keys.EXTRINSICS: np.eye(3, 4, dtype=np.float32).reshape(-1),
        keys.ATTEMPT_POSE: rng.normal(size=9).astype(np.float32),
        keys.ATTEMPT_SUCCESS: np.array([0], dtype=np.int64),
        keys.ATTEMPT_CAUSE: np.array([int(FailureCause.ROTATION)], dtype=np.int64),
        keys.CANDIDATES: rng.normal(size=k * 9).astype(np.float32),
        keys.CANDIDATE_SCORES: rng.uniform(size=k).astype(np.float32),
        keys.CANDIDATE_MASK: np.array([1, 1] + [0] * (k - 2), dtype=np.int64),
        keys.CANDIDATE_SOURCE: np.array([int(CandidateSource.PRIVILEGED_NOISE)], dtype=np.int64),
        keys.ACTION: rng.normal(size=9).astype(np.float32),
        keys.FAILURE_ID: np.array([3], dtype=np.int64),
        keys.CANDIDATE_INDEX: np.array([1], dtype=np.int64),
        keys.SCENE_INDEX: np.array([7], dtype=np.int64),
        keys.SCENE_CATEGORY: np.array([0], dtype=np.int64),
        keys.SCENE_SPLIT: np.array([0], dtype=np.int64),
        keys.SCENE_SEED: np.array([0], dtype=np.int64),
        keys.DISPLACEMENT: np.array([0.02], dtype=np.float32),
        "task": "open the drawer",
    }


def test_schema_makes_a_lerobot_dataset_that_loads_back(tmp_path):
    """The schema is a valid LeRobotDataset v3 schema: images lossless, depth in metres when asked."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    size = 32
    rng = np.random.default_rng(0)
    root = tmp_path / "ds"
    ds = LeRobotDataset.create(
        repo_id="local/scvla_schema",
        fps=1,
        root=root,
        features=schema.dataset_features(size),
        use_videos=False,
    )
    frames = [_frame(size, rng) for _ in range(2)]
    for fr in frames:
        ds.add_frame(dict(fr))
        ds.save_episode()
    ds.finalize()

    loaded = LeRobotDataset("local/scvla_schema", root=root, depth_output_unit="m")
    assert loaded.num_episodes == 2 and len(loaded) == 2
    assert keys.DEPTH in loaded.meta.depth_keys
    item = loaded[1]
    want = frames[1]
    rgb = (item[keys.FRONT] * 255).round().to(torch.uint8).permute(1, 2, 0).numpy()
    np.testing.assert_array_equal(rgb, want[keys.FRONT])  # lossless
    depth = item[keys.DEPTH].permute(1, 2, 0).numpy()
    np.testing.assert_allclose(depth, want[keys.DEPTH], rtol=1e-6)  # metres, lossless
    np.testing.assert_allclose(item[keys.INTRINSICS].numpy().reshape(3, 3), np.eye(3))
    np.testing.assert_allclose(item[keys.CANDIDATES].numpy(), want[keys.CANDIDATES], rtol=1e-6)
    assert int(item[keys.ATTEMPT_CAUSE]) == int(FailureCause.ROTATION)
    assert item["task"] == "open the drawer"
