"""The support plane (floor or table) the experts remove from a depth map before looking for the object."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.experts.support import support_mask


def _k(size: int) -> np.ndarray:
    return np.array([[size, 0.0, size / 2], [0.0, size, size / 2], [0.0, 0.0, 1.0]])


def _tilted_floor_with_box(size: int = 96) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A camera 40° above a floor, a box in the middle: depth, the box mask, the extrinsics (z up)."""
    el = np.radians(40.0)
    # camera frame: x right, y down, z forward; the world's z (up) in camera coordinates
    up = np.array([0.0, -np.cos(el), -np.sin(el)])
    up = -up if up[1] > 0 else up
    n = -np.array([0.0, np.cos(el), np.sin(el)])  # floor normal facing the camera
    n = n / np.linalg.norm(n)
    c = 4.0  # the camera is 4 units from the floor plane: n . x + c = 0
    v, u = np.mgrid[0:size, 0:size] + 0.5
    rays = np.stack([(u - size / 2) / size, (v - size / 2) / size, np.ones_like(u)], -1)
    depth = -c / (rays @ n)
    depth = np.where(depth > 0, depth, 0.0)
    box = (np.abs(u - size / 2) < size / 6) & (np.abs(v - size / 2) < size / 6)
    depth = np.where(box, depth * 0.85, depth)  # the box's faces stand well above the floor
    ext = np.zeros((3, 4))
    ext[:, :3] = np.stack([[1.0, 0.0, 0.0], np.cross(up, [1.0, 0.0, 0.0]), up], axis=1)
    return depth, box, ext


def test_finds_the_floor_and_keeps_the_object():
    depth, box, ext = _tilted_floor_with_box()
    for extrinsics in (None, ext):
        support = support_mask(depth, _k(depth.shape[0]), extrinsics)
        assert not (support & box).any()
        assert (support == ~box).mean() > 0.99


@pytest.mark.parametrize("case", ["empty", "one_plane", "vertical_plane_with_extrinsics"])
def test_no_support_where_there_is_none(case):
    size = 64
    depth, box, ext = _tilted_floor_with_box(size)
    if case == "empty":  # an object on an empty background (no floor): nothing changes
        depth = np.where(box, 3.0, 0.0)
        extrinsics = None
    elif case == "one_plane":  # the camera looks at one surface: that surface is the object
        depth = np.full((size, size), 2.0)
        extrinsics = None
    else:  # a cabinet front (vertical) seen head-on, the world's z is the camera's -y
        depth = np.where(box, 1.5, 2.0)
        extrinsics = np.concatenate([np.array([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]]), np.zeros((3, 1))], 1)
    assert not support_mask(depth, _k(size), extrinsics).any()


@pytest.mark.render
def test_object_mask_matches_the_segmentation_on_rendered_scenes(render_device):
    """Valid minus support against the simulator's own segmentation, three categories."""
    from lerobot_scvla.experts.views import RGBDView
    from lerobot_scvla.scenes import SceneKey
    from lerobot_scvla.sim.geometry import BASE_LINK
    from lerobot_scvla.sim.world import get_world

    world = get_world(render=True)
    for category in ("StorageFurniture", "Faucet", "Scissors"):
        world.load(SceneKey(category, "test", 0, 0))
        obs = world.render()
        view = RGBDView.create(obs.rgb, obs.depth, obs.intrinsics, obs.extrinsics)
        obj = obs.segmentation >= BASE_LINK
        iou = (view.valid & obj).sum() / (view.valid | obj).sum()
        assert iou > 0.95, (category, iou)
