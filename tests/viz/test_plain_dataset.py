"""Any LeRobot dataset: images, curves per vector feature and the task, as lerobot-dataset-viz shows them."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.viz import paths

from .rrd import Rrd

T = paths.FRAME_TIMELINE


def test_plain_dataset_shows_images_curves_and_task(plain_dataset, tmp_path):
    from lerobot_scvla.viz import save_dataset_recording

    path = save_dataset_recording(plain_dataset.repo_id, plain_dataset.root, 0, tmp_path / "plain.rrd")
    rrd = Rrd(path)
    assert rrd.archetypes("/observation.images.cam") == {"Image"}
    for i in range(3):
        img = np.asarray(rrd["observation.images.cam", "Image:buffer"].at(T, i)[0], dtype=np.uint8)
        np.testing.assert_array_equal(img.reshape(16, 16, 3), plain_dataset.images[i])
        np.testing.assert_allclose(
            rrd["observation.state", "Scalars:scalars"].array(T, i), plain_dataset.states[i], rtol=1e-6
        )
        np.testing.assert_allclose(rrd["action", "Scalars:scalars"].array(T, i), [i, -i])
    assert rrd["observation.state", "SeriesLines:names"].at() == ["x", "y", "theta"]
    assert rrd["action", "SeriesLines:names"].at() == ["action_0", "action_1"]
    assert rrd[paths.TASK, "TextDocument:text"].at(T, 0) == [plain_dataset.task]
    assert not any(e.startswith("/world") for e in rrd.entities)  # no SC-VLA 3-D scene for a plain dataset
    for bookkeeping in ("index", "frame_index", "timestamp", "episode_index", "task_index"):
        assert f"/{bookkeeping}" not in rrd.entities


def test_plain_dataset_keys_are_sorted_like_lerobot_dataset_viz(plain_dataset):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    from lerobot_scvla.viz.blueprint import dataset_blueprint
    from lerobot_scvla.viz.log_sample import generic_keys, is_scvla_features

    ds = LeRobotDataset(plain_dataset.repo_id, root=plain_dataset.root)
    images, depths, vectors = generic_keys(ds.features)
    assert images == ["observation.images.cam"] and depths == []
    assert vectors == ["observation.state", "action"]
    assert not is_scvla_features(ds.features)
    assert dataset_blueprint(ds.features) is not None
