"""One back-projection for every user, through pixel centres (the depth expert was half a pixel off)."""

from __future__ import annotations

import numpy as np

from lerobot_scvla.camera import back_project
from lerobot_scvla.experts.geometric import point_map
from lerobot_scvla.viz.geometry import depth_to_points


def test_pixels_back_project_from_their_centres():
    depth = np.full((4, 6), 2.0)
    k = np.array([[100.0, 0.0, 3.0], [0.0, 100.0, 2.0], [0.0, 0.0, 1.0]])
    pts = point_map(depth, k)
    v, u = 1, 4
    np.testing.assert_allclose(pts[v, u], [(u + 0.5 - 3.0) * 2.0 / 100.0, (v + 0.5 - 2.0) * 2.0 / 100.0, 2.0])
    # The image centre (cx, cy) = (3, 2) lies between pixels 2 and 3: their points are symmetric about it.
    np.testing.assert_allclose(pts[1, 2, 0], -pts[1, 3, 0])
    np.testing.assert_allclose(pts, back_project(depth, k))
    viz_points, valid = depth_to_points(depth, k)
    assert valid.all()
    np.testing.assert_allclose(viz_points, pts, rtol=1e-12, atol=1e-15)
