"""The NumPy ray caster the labels use agrees with analytic cases and with PhysX on real scenes."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.scenes import SceneKey
from lerobot_scvla.sim.geometry import BASE_LINK, NO_LINK, PosedGeometry, posed_geometry, raycast
from lerobot_scvla.sim.labels import scene_raycast
from lerobot_scvla.sim.spec import make_scene_spec

from .conftest import CATEGORIES


def _geom(boxes=(), cyls=()) -> PosedGeometry:
    return PosedGeometry(
        link_rot=np.eye(3)[None],
        link_trans=np.zeros((1, 3)),
        link_ids=np.array([BASE_LINK]),
        box_row=np.zeros(len(boxes), dtype=np.int64),
        box_center=np.array([b[0] for b in boxes], dtype=float).reshape(-1, 3),
        box_half=np.array([b[1] for b in boxes], dtype=float).reshape(-1, 3),
        cyl_row=np.zeros(len(cyls), dtype=np.int64),
        cyl_center=np.array([c[0] for c in cyls], dtype=float).reshape(-1, 3),
        cyl_radius=np.array([c[1] for c in cyls], dtype=float),
        cyl_half=np.array([c[2] for c in cyls], dtype=float),
        cyl_axis=np.array([c[3] for c in cyls], dtype=np.int64),
    )


def test_box_hits_miss_and_inside():
    g = _geom(boxes=[((0, 0, 0), (1, 1, 1))])
    h = raycast(g, [[5, 0.5, 0.2], [5, 3, 0], [0, 0, 0]], [[-1, 0, 0], [-1, 0, 0], [0, 0, 1]])
    assert h.distance[0] == pytest.approx(4.0) and np.allclose(h.normal[0], [1, 0, 0])
    assert h.link[1] == NO_LINK and not np.isfinite(h.distance[1])
    assert h.distance[2] == 0.0 and np.allclose(h.normal[2], [0, 0, -1])  # inside: -direction, like PhysX
    assert raycast(g, [5, 0, 0], [-1, 0, 0], 3.0).link[0] == NO_LINK  # beyond max distance


def test_cylinder_side_and_cap():
    g = _geom(cyls=[((0, 0, 0), 0.5, 1.0, 2)])  # along z
    h = raycast(g, [[3, 0, 0], [0.1, 0, 5]], [[-1, 0, 0], [0, 0, -1]])
    assert h.distance[0] == pytest.approx(2.5) and np.allclose(h.normal[0], [1, 0, 0])
    assert h.distance[1] == pytest.approx(4.0) and np.allclose(h.normal[1], [0, 0, 1])


@pytest.mark.parametrize("category", CATEGORIES)
def test_agrees_with_physx(physics_world, category):
    """Random rays towards the object: same first link (or the floor) and distance as PhysX's scene query."""
    rng = np.random.default_rng(0)
    for i in range(2):
        spec = physics_world.load(SceneKey(category, "train", 0, i))
        origins = rng.normal(size=(150, 3))
        origins = 3.0 * origins / np.linalg.norm(origins, axis=1, keepdims=True)
        targets = rng.uniform(-0.7, 0.7, size=(150, 3))
        dirs = targets - origins
        dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
        hits = scene_raycast(spec, origins, dirs, 6.0)
        agree = 0
        for k in range(len(origins)):
            ph = physics_world.scene.physx_system.raycast(
                origins[k].astype(np.float32), dirs[k].astype(np.float32), 6.0
            )
            if ph is None:
                agree += hits.link[k] == NO_LINK
                continue
            name = ph.component.entity.name
            link = NO_LINK if name == "floor" else [lk.name for lk in physics_world.links].index(name) - 1
            agree += hits.link[k] == link and abs(hits.distance[k] - ph.distance) < 2e-3
        assert agree >= 0.98 * len(origins)


def test_posed_geometry_follows_joints():
    spec = make_scene_spec(SceneKey("StorageFurniture", "test", 0, 1))
    closed = np.zeros(len(spec.obj.parts))
    opened = np.array([p.joint.limit for p in spec.obj.parts])
    assert not np.allclose(
        posed_geometry(spec, closed).link_trans, posed_geometry(spec, opened).link_trans
    ) or not (np.allclose(posed_geometry(spec, closed).link_rot, posed_geometry(spec, opened).link_rot))
