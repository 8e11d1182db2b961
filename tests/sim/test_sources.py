"""The object-source interface: the procedural generators and a PartNet-Mobility folder both implement it."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.scenes import PROCEDURAL
from lerobot_scvla.sim.objects import PROCEDURAL_CATEGORIES, PROCEDURAL_SOURCE, ObjectSource, get_generator
from lerobot_scvla.sim.partnet import PartNetError, PartNetSource
from lerobot_scvla.sim.rotations import axis_angle_matrix, frame_with_x, quat_from_matrix, rpy_matrix
from lerobot_scvla.sim.sources import categories_with_assets, object_source

from .test_partnet import _id_in, write_cabinet


def test_procedural_source_is_the_generators():
    src = object_source(PROCEDURAL)
    assert src is PROCEDURAL_SOURCE and isinstance(src, ObjectSource)
    assert src.categories() == list(PROCEDURAL_CATEGORIES) == categories_with_assets(PROCEDURAL)
    gen = get_generator("Microwave")
    assert src.shape_ids("Microwave", "test") == gen.shape_ids("test")
    assert src.make("Microwave", 3) == gen.make(3)
    with pytest.raises(ValueError, match="No procedural generator for 'Fan'"):
        src.shape_ids("Fan", "train")


def test_partnet_folder_is_a_source(tmp_path):
    write_cabinet(tmp_path / _id_in("StorageFurniture", "test"))
    src = object_source(str(tmp_path))
    assert isinstance(src, PartNetSource) and isinstance(src, ObjectSource)
    assert src.categories() == ["StorageFurniture"] == categories_with_assets(str(tmp_path))
    (shape_id,) = src.shape_ids("StorageFurniture", "test")
    obj = src.make("StorageFurniture", shape_id)
    assert obj.shape_id == shape_id and obj.attributes["source"] == "partnet"
    # A seen category's single object is in both splits (there is no held-out shape to test on).
    assert src.shape_ids("StorageFurniture", "train") == [shape_id]
    # An unseen category's objects are all test: its train split is empty, and the error names the flags.
    write_cabinet(tmp_path / "5001", category="Table")
    with pytest.raises(PartNetError, match=r"no usable Table object .* in the 'train' split .*--split_file"):
        src.shape_ids("Table", "train")
    assert categories_with_assets(str(tmp_path), "train") == ["StorageFurniture"]


def test_rotation_helpers():
    rng = np.random.default_rng(0)
    for _ in range(20):
        axis = rng.normal(size=3)
        rot = axis_angle_matrix(axis, float(rng.uniform(-np.pi, np.pi)))
        np.testing.assert_allclose(rot @ rot.T, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(rot @ axis, axis, atol=1e-12)
        frame = frame_with_x(axis)
        np.testing.assert_allclose(frame[:, 0], axis / np.linalg.norm(axis), atol=1e-12)
        assert np.linalg.det(frame) == pytest.approx(1.0)
        w, x, y, z = quat_from_matrix(rot)
        q_rot = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
            ]
        )
        np.testing.assert_allclose(q_rot, rot, atol=1e-9)
    r, p, y = 0.3, -0.7, 1.9
    expected = axis_angle_matrix(np.eye(3)[2], y) @ axis_angle_matrix(np.eye(3)[1], p)
    np.testing.assert_allclose(rpy_matrix(np.array([r, p, y])), expected @ axis_angle_matrix(np.eye(3)[0], r))
