"""A built SC-VLA dataset sample → an .rrd read back with Rerun's API, and a PNG summary."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla import keys
from lerobot_scvla.pose import camera_to_world, orthonormalize
from lerobot_scvla.viz import paths, style
from lerobot_scvla.viz.geometry import ARROW_LENGTH, depth_to_points

from .conftest import SIZE
from .rrd import Rrd, blueprint_stores, unpack_rgb

pytestmark = pytest.mark.render
T = paths.FRAME_TIMELINE


@pytest.fixture(scope="module")
def failure_rrd(scvla_dataset, tmp_path_factory):
    from lerobot_scvla.viz import save_dataset_recording

    out = tmp_path_factory.mktemp("sample")
    rrd = save_dataset_recording(
        scvla_dataset.repo_id, scvla_dataset.root, 0, out / "sample.rrd", png_path=out / "sample.png"
    )
    return Rrd(rrd), rrd, out / "sample.png"


def test_attempt_and_action_arrows_at_their_contact_points(failure_rrd, scvla_dataset):
    rrd, _, _ = failure_rrd
    frame = scvla_dataset.frames[0]
    ext = frame[keys.EXTRINSICS].reshape(3, 4)
    for name, key, colours in (
        ("attempt_0", keys.ATTEMPT_POSE, (style.FAILURE, style.FAST)),
        ("action", keys.ACTION, (style.SUCCESS, style.ACTION)),
    ):
        want = camera_to_world(orthonormalize(frame[key]), ext)
        root = paths.pose_3d(name)
        assert rrd.archetypes(f"/{root}/up") == {"Arrows3D"}
        np.testing.assert_allclose(rrd[root + "/up", "Arrows3D:origins"].array(T, 0), [want[0:3]], atol=1e-4)
        np.testing.assert_allclose(
            rrd[root + "/up", "Arrows3D:vectors"].array(T, 0), [ARROW_LENGTH * want[3:6]], atol=1e-4
        )
        assert unpack_rgb(rrd[root + "/up", "Arrows3D:colors"].at(T, 0)[0]) == colours[0]
        assert unpack_rgb(rrd[root + "/forward", "Arrows3D:colors"].at(T, 0)[0]) == colours[1]


def test_images_depth_cloud_candidates_and_affordance(failure_rrd, scvla_dataset):
    rrd, path, _ = failure_rrd
    frame = scvla_dataset.frames[0]
    front = np.asarray(rrd[paths.FRONT, "Image:buffer"].at(T, 0)[0], dtype=np.uint8).reshape(SIZE, SIZE, 3)
    np.testing.assert_array_equal(front, frame[keys.FRONT])  # lossless through the dataset
    end = np.asarray(rrd[paths.END_STATE, "Image:buffer"].at(T, 0)[0], dtype=np.uint8).reshape(SIZE, SIZE, 3)
    np.testing.assert_array_equal(end, frame[keys.END_STATE])
    k = rrd[paths.FRONT, "Pinhole:image_from_camera"].array(T, 0)[0]
    np.testing.assert_allclose(k, np.asarray(frame[keys.INTRINSICS]).reshape(3, 3).T.reshape(-1), atol=1e-5)
    assert rrd.archetypes(f"/{paths.DEPTH}") == {"Pinhole", "DepthImage"}
    pts, valid = depth_to_points(frame[keys.DEPTH], frame[keys.INTRINSICS])
    cloud = rrd[paths.CLOUD, "Points3D:positions"].array(T, 0)
    assert len(cloud) == int(valid.sum())
    ext = np.asarray(frame[keys.EXTRINSICS]).reshape(3, 4)
    cam_pts = cloud @ ext[:, :3].T + ext[:, 3]
    np.testing.assert_allclose(cam_pts, pts[valid], atol=1e-4)  # the cloud is the depth under the pinhole
    cand = f"{paths.CANDIDATES}/privileged_noise"
    cands = frame[keys.CANDIDATES].reshape(-1, 9)[:3]
    want = camera_to_world(orthonormalize(cands), frame[keys.EXTRINSICS].reshape(3, 4))[:, 0:3]
    np.testing.assert_allclose(rrd[cand, "Arrows3D:origins"].array(T, 0), want, atol=1e-4)
    assert rrd[cand, "Arrows3D:labels"].at(T, 0) == [
        "privileged_noise #0: 0.90",
        "privileged_noise #1: 0.70",
        "privileged_noise #2: 0.40",
    ]
    assert len(rrd[paths.AFFORDANCE_3D, "Points3D:positions"].array(T, 0)) > 0  # regenerated (seed 0)
    summary = rrd[paths.SUMMARY, "TextDocument:text"].at(T, 0)[0]
    assert "affordance regenerated" in summary and "failure id:** 0" in summary
    doc = rrd[paths.ATTEMPT_TEXT, "TextDocument:text"].at(T, 0)[0]
    assert "failure" in doc and "position" in doc
    assert rrd[paths.TASK, "TextDocument:text"].at(T, 0) == [frame["task"]]
    assert blueprint_stores(path) == 1


def test_success_sample_has_no_separate_action(scvla_dataset, tmp_path):
    from lerobot_scvla.viz import save_dataset_recording

    rrd = Rrd(save_dataset_recording(scvla_dataset.repo_id, scvla_dataset.root, 1, tmp_path / "s.rrd"))
    assert rrd.has(paths.pose_3d("attempt_0") + "/up", "Arrows3D:origins")
    assert not any(e.startswith("/" + paths.pose_3d("action")) for e in rrd.entities)
    assert not any(e.startswith("/" + paths.CANDIDATES) for e in rrd.entities)  # no real candidate rows
    assert unpack_rgb(rrd[paths.pose_3d("attempt_0") + "/up", "Arrows3D:colors"].at(T, 0)[0]) == style.SUCCESS


def test_wrong_seed_leaves_the_affordance_unknown(scvla_dataset):
    from lerobot_scvla.viz.log_sample import sample_view

    frame = dict(scvla_dataset.frames[0])
    wrong = {**frame, keys.SCENE_SEED: np.array([7])}  # the frame's own scene.seed wins over the argument
    view = sample_view(wrong, seed=0)
    assert view.affordance is None and any("does not regenerate" in n for n in view.notes)
    legacy = {k: v for k, v in frame.items() if k != keys.SCENE_SEED}  # datasets before scene.seed
    assert sample_view(legacy, seed=7).affordance is None
    assert sample_view(legacy, seed=0).affordance is not None
    heat = np.linspace(0, 1, SIZE * SIZE).reshape(SIZE, SIZE)
    assert sample_view(scvla_dataset.frames[0], seed=None, heatmap=heat).heatmap.shape == (SIZE, SIZE)


def test_sample_png_is_not_blank(failure_rrd):
    from PIL import Image

    _, _, png = failure_rrd
    img = np.asarray(Image.open(png).convert("RGB"), dtype=np.float64)
    assert img.std() > 20 and (img < 250).mean() > 0.1
