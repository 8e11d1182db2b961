"""The PartNet-Mobility loader on object folders the tests write (URDF, OBJ boxes, semantics, JSON).

The cabinet is authored the way PartNet-Mobility files are: meshes in PartNet's raw frame (x right, y up, z
backward) under a fixed root joint with ``rpy="1.5708 0 -1.5708"``, a door whose range is ``[-1.8, 0]`` (the
closed state at the upper limit), a drawer, and the links' visual origins the negatives of their joints'.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np
import pytest

from lerobot_scvla.scenes import SceneKey, shape_in_split
from lerobot_scvla.sim import labels
from lerobot_scvla.sim.oracle import oracle_pose
from lerobot_scvla.sim.partnet import (
    PartNetError,
    PartNetWarning,
    load_partnet_object,
    model_key,
    partnet_index,
    partnet_shape_ids,
)
from lerobot_scvla.sim.spec import make_scene_spec

# SAPIEN frame (x front, y left, z up) -> PartNet's raw mesh frame: x_p = -y, y_p = z, z_p = -x.
_TO_RAW = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])

W, D, H, T = 0.8, 0.5, 0.9, 0.02  # cabinet width (y), depth (x), height (z), panel thickness


def _box_obj(lo, hi) -> str:
    """An OBJ of the box ``lo..hi`` given in the SAPIEN frame, written in raw coordinates."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    raw = corners @ _TO_RAW.T
    faces = [
        (0, 1, 3),
        (0, 3, 2),
        (4, 6, 7),
        (4, 7, 5),
        (0, 4, 5),
        (0, 5, 1),
        (2, 3, 7),
        (2, 7, 6),
        (0, 2, 6),
        (0, 6, 4),
        (1, 5, 7),
        (1, 7, 3),
    ]
    lines = [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in raw] + [
        f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces
    ]
    return "\n".join(lines) + "\n"


def _raw(p) -> str:
    return " ".join(f"{v:.6f}" for v in np.asarray(p, float) @ _TO_RAW.T)


def write_cabinet(
    folder: Path,
    *,
    category: str = "StorageFurniture",
    drawer: bool = True,
    door: bool = True,
    door_joint: str = "revolute",
    broken_meshes: bool = False,
    drifting_drawer: bool = False,
    broken_base: bool = False,
) -> Path:
    """Writes a PartNet-Mobility-style cabinet: a body, a door (bottom) and a drawer (top)."""
    tex = folder / "textured_objs"
    tex.mkdir(parents=True, exist_ok=True)
    x0, x1, y0, y1 = -D / 2, D / 2, -W / 2, W / 2
    zs = 0.5  # the shelf between the door's cell and the drawer's
    body = {
        "back": ((x0, y0, 0), (x0 + T, y1, H)),
        "left": ((x0, y0, 0), (x1, y0 + T, H)),
        "right": ((x0, y1 - T, 0), (x1, y1, H)),
        "bottom": ((x0, y0 + T, 0), (x1, y1 - T, T)),
        "top": ((x0, y0 + T, H - T), (x1, y1 - T, H)),
        "shelf": ((x0, y0 + T, zs), (x1, y1 - T, zs + T)),
    }
    if drifting_drawer:  # a block at the back of the drawer's cell that the drawer's tray sinks into
        body["block"] = ((x0 + T, y0 + T, zs + T), (x0 + 0.12, y1 - T, H - T))
    for name, (lo, hi) in body.items():
        (tex / f"body-{name}.obj").write_text(_box_obj(lo, hi))
    if broken_base:
        for name in body:
            (tex / f"body-{name}.obj").write_text("this is not a mesh\n")
    # The door covers the lower cell, hinged on its left front edge; the drawer fills the upper cell.
    hinge = np.array([x1, y0, 0.0])
    (tex / "door-panel.obj").write_text(_box_obj((x1, y0, 0.0), (x1 + 0.025, y1, zs)))
    (tex / "door-handle.obj").write_text(_box_obj((x1 + 0.025, y1 - 0.1, 0.2), (x1 + 0.05, y1 - 0.07, 0.4)))
    tray_back = x0 + 0.09 if drifting_drawer else x0 + T + 0.01
    drawer_parts = {
        "front": ((x1, y0, zs + T), (x1 + 0.025, y1, H)),
        "bottom": ((tray_back, y0 + T + 0.01, zs + T + 0.01), (x1, y1 - T - 0.01, zs + T + 0.02)),
        "back": ((tray_back, y0 + T + 0.01, zs + T + 0.01), (tray_back + 0.01, y1 - T - 0.01, zs + 0.25)),
    }
    for name, (lo, hi) in drawer_parts.items():
        (tex / f"drawer-{name}.obj").write_text(_box_obj(lo, hi))
    door_meshes = ["door-panel.obj", "door-handle.obj"]
    body_meshes = [f"body-{n}.obj" for n in body]
    if broken_meshes:
        door_meshes.append("door-missing.obj")  # never written
        (tex / "body-garbage.obj").write_bytes(b"\x00\xff\xfe garbage \x89PNG")
        body_meshes.append("body-garbage.obj")

    def link(name: str, meshes: list[str], origin=(0.0, 0.0, 0.0)) -> str:
        o = " ".join(f"{-v:.6f}" for v in origin)
        elems = "".join(
            f'<{tag}><origin xyz="{o}"/><geometry><mesh filename="textured_objs/{m}"/></geometry></{tag}>'
            for m in meshes
            for tag in ("visual", "collision")
        )
        return f'<link name="{name}">{elems}</link>'

    hinge_raw = np.asarray(hinge) @ _TO_RAW.T
    joints = [
        '<joint name="joint_2" type="fixed">'
        '<origin rpy="1.570796326794897 0 -1.570796326794897" xyz="0 0 0"/>'
        '<child link="link_2"/><parent link="base"/></joint>'
    ]
    links = ['<link name="base"/>', link("link_2", body_meshes)]
    semantics = ["link_2 static cabinet_frame"]
    mobility = [{"id": 2, "parent": -1, "joint": "static", "name": "cabinet_frame", "jointData": {}}]
    if door:
        # Opening swings the free edge (+y) out to +x: a negative turn about +z (raw +y).
        joints.append(
            f'<joint name="joint_0" type="{door_joint}"><origin xyz="{_raw(hinge)}"/><axis xyz="0 1 0"/>'
            '<child link="link_0"/><parent link="link_2"/><limit lower="-1.8" upper="0"/></joint>'
        )
        links.append(link("link_0", door_meshes, tuple(hinge_raw)))
        semantics.append("link_0 hinge door")
        mobility.append(
            {
                "id": 0,
                "parent": 2,
                "joint": "hinge",
                "name": "door",
                "jointData": {
                    "axis": {"origin": [float(v) for v in hinge_raw], "direction": [0.0, 1.0, 0.0]},
                    "limit": {"a": -103.1, "b": 0.0, "noLimit": False},
                },
            }
        )
    if drawer:
        joints.append(
            '<joint name="joint_1" type="prismatic"><origin xyz="0 0 0"/><axis xyz="0 0 -1"/>'
            '<child link="link_1"/><parent link="link_2"/><limit lower="0" upper="0.35"/></joint>'
        )
        links.append(link("link_1", [f"drawer-{n}.obj" for n in drawer_parts]))
        semantics.append("link_1 slider drawer")
        mobility.append({"id": 1, "parent": 2, "joint": "slider", "name": "drawer", "jointData": {}})
    urdf = f'<?xml version="1.0"?><robot name="cabinet">{"".join(links)}{"".join(joints)}</robot>'
    (folder / "mobility.urdf").write_text(urdf)
    (folder / "semantics.txt").write_text("\n".join(semantics) + "\n")
    (folder / "mobility_v2.json").write_text(json.dumps(mobility))
    (folder / "meta.json").write_text(json.dumps({"model_cat": category, "anno_id": folder.name}))
    return folder


def _id_in(category: str, split: str, start: int = 1000) -> str:
    """A numeric model id whose hash puts it in ``split``."""
    i = start
    while not shape_in_split(category, i, split):
        i += 1
    return str(i)


def test_cabinet_loads_with_door_and_drawer(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error", PartNetWarning)  # a clean object raises no warning
        obj = load_partnet_object(write_cabinet(tmp_path / "7001"))
    desc = obj.description
    assert obj.category == "StorageFurniture" and obj.model_id == "7001"
    parts = {p.name: p for p in desc.parts}
    assert set(parts) == {"link_0", "link_1"}
    door, drawer = parts["link_0"], parts["link_1"]
    assert door.joint.kind == "revolute" and door.task == "open the door"
    assert drawer.joint.kind == "prismatic" and drawer.task == "open the drawer"
    # Converted to the protocol's frame: front +x, z up, normalized, both opening outwards along +x.
    lo, hi = desc.bounds()
    np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-9)
    assert np.linalg.norm(hi - lo) / 2 == pytest.approx(1.0)
    np.testing.assert_allclose(door.normal, [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(drawer.normal, [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(np.abs(door.joint.axis), [0, 0, 1], atol=1e-6)  # vertical hinge
    np.testing.assert_allclose(drawer.joint.axis, [1, 0, 0], atol=1e-6)
    assert door.joint.limit == pytest.approx(1.8)
    s = 1.0 / (np.linalg.norm([D + 0.05, W, H]) / 2)
    assert drawer.joint.limit == pytest.approx(0.35 * s, rel=1e-6)
    # Opening the door (q > 0) moves its region outwards; its region leaves out the hinge strip.
    rot, t = door.transform(0.05)
    for r in door.region:
        c = np.asarray(r.center)
        assert (rot @ c + t - c) @ np.asarray(door.normal) > 0
    y_hinge = door.joint.origin[1]
    assert min(
        r.center[1] - r.half_u if abs(r.axis_u[1]) > 0.5 else r.center[1] - r.half_v for r in door.region
    ) > (y_hinge + 0.9 * door.min_lever)
    # The drawer's region is its front (its farthest face along +x), not the tray; the handle is the door's.
    xs = {round(r.center[0], 6) for r in drawer.region}
    assert len(xs) == 1 and xs.pop() == pytest.approx(hi[0] - 0.025 * s, abs=1e-5)


def test_index_split_and_scene_spec(tmp_path):
    train_id, test_id = _id_in("StorageFurniture", "train"), _id_in("StorageFurniture", "test")
    write_cabinet(tmp_path / train_id)
    write_cabinet(tmp_path / test_id)
    write_cabinet(tmp_path / "9001", category="Microwave", drawer=False)
    index = partnet_index(tmp_path)
    assert set(index) == {"StorageFurniture", "Microwave"}
    assert [model_key(f) for f in index["StorageFurniture"]] == sorted([int(train_id), int(test_id)])
    train = partnet_shape_ids(tmp_path, "StorageFurniture", "train")
    test = partnet_shape_ids(tmp_path, "StorageFurniture", "test")
    assert len(train) == len(test) == 1 and not set(train) & set(test)
    spec = make_scene_spec(SceneKey("StorageFurniture", "test", 0, 3), assets=str(tmp_path))
    assert spec.obj.attributes["model_id"] == test_id
    assert spec.task in ("open the door", "open the drawer")
    spec_b = make_scene_spec(SceneKey("StorageFurniture", "test_b", 0, 3), assets=str(tmp_path))
    assert (
        spec_b.obj.attributes["model_id"] == test_id
        and spec_b.target == spec.target
        and spec_b.yaw != spec.yaw
    )
    with pytest.raises(PartNetError, match="no PartNet-Mobility object of category 'Toilet'"):
        partnet_shape_ids(tmp_path, "Toilet", "test")


def test_split_file_is_handed_down_not_set_in_the_environment(tmp_path):
    """A split file swaps a split's objects through the scene functions; checking the flags sets nothing."""
    import os

    from lerobot_scvla.scenes import SceneFlags
    from lerobot_scvla.sim.sources import categories_with_assets, object_source

    train_id, test_id = _id_in("StorageFurniture", "train"), _id_in("StorageFurniture", "test")
    write_cabinet(tmp_path / "objects" / train_id)
    write_cabinet(tmp_path / "objects" / test_id)
    swapped = tmp_path / "swapped.json"
    swapped.write_text(f'{{"train": ["{test_id}"], "test": ["{train_id}"]}}')
    before = dict(os.environ)
    flags = SceneFlags(task="StorageFurniture", assets=str(tmp_path / "objects"), split_file=str(swapped))
    assert dict(os.environ) == before and flags.split_file == str(swapped.resolve())
    key = SceneKey("StorageFurniture", "test", 0, 3)
    assert make_scene_spec(key, assets=flags.assets).obj.attributes["model_id"] == test_id
    spec = make_scene_spec(key, assets=flags.assets, split_file=flags.split_file)
    assert spec.obj.attributes["model_id"] == train_id
    assert object_source(flags.assets, flags.split_file).shape_ids("StorageFurniture", "train") == [
        object_source(flags.assets).shape_ids("StorageFurniture", "test")[0]
    ]
    no_test = tmp_path / "no_test.json"
    no_test.write_text(f'{{"train": ["{train_id}"], "test": []}}')
    with pytest.raises(PartNetError, match="no category has a usable object in the 'test' split"):
        categories_with_assets(flags.assets, "test", str(no_test))
    assert categories_with_assets(flags.assets, "test") == ["StorageFurniture"]


def test_oracle_opens_every_part(tmp_path, physics_world):
    folder = tmp_path / _id_in("StorageFurniture", "test")
    write_cabinet(folder)
    wins = {"link_0": 0, "link_1": 0}
    seen = {"link_0": 0, "link_1": 0}
    for i in range(12):
        spec = physics_world.load(SceneKey("StorageFurniture", "test", 0, i), assets=str(tmp_path))
        pose = oracle_pose(spec)
        label = labels.label_pose(spec, pose)
        assert not label.position_error and not label.rotation_error and label.sealed
        result = physics_world.execute(pose)
        name = spec.target_part.name
        seen[name] += 1
        wins[name] += result.success
        assert result.touched == spec.target
    assert seen["link_0"] and seen["link_1"]
    assert wins["link_0"] >= 0.9 * seen["link_0"] and wins["link_1"] >= 0.9 * seen["link_1"]


def test_labels_agree_with_physx_rays(tmp_path, physics_world):
    """The labels ray-cast the same convex hulls (and floor) PhysX collides with."""
    from lerobot_scvla.sim.geometry import NO_LINK
    from lerobot_scvla.sim.labels import scene_raycast

    folder = tmp_path / _id_in("StorageFurniture", "train")
    write_cabinet(folder)
    spec = physics_world.load(SceneKey("StorageFurniture", "train", 0, 1), assets=str(tmp_path))
    rng = np.random.default_rng(0)
    origins = rng.normal(size=(200, 3))
    origins = 3.0 * origins / np.linalg.norm(origins, axis=1, keepdims=True)
    dirs = rng.uniform(-0.7, 0.7, size=(200, 3)) - origins
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    hits = scene_raycast(spec, origins, dirs, 6.0)
    names = [lk.name for lk in physics_world.links]
    agree = 0
    for k in range(200):
        ph = physics_world.scene.physx_system.raycast(
            origins[k].astype(np.float32), dirs[k].astype(np.float32), 6.0
        )
        if ph is None:
            agree += hits.link[k] == NO_LINK
            continue
        name = ph.component.entity.name
        link = NO_LINK if name == "floor" else names.index(name) - 1
        agree += hits.link[k] == link and abs(hits.distance[k] - ph.distance) < 2e-3
    assert agree >= 0.98 * 200


def test_broken_meshes_warn_and_are_skipped(tmp_path, physics_world):
    folder = write_cabinet(tmp_path / "7002", broken_meshes=True)
    with pytest.warns(PartNetWarning) as record:
        obj = load_partnet_object(folder)
    text = " ".join(str(w.message) for w in record)
    assert "skipped mesh textured_objs/door-missing.obj (missing file)" in text
    assert "skipped mesh textured_objs/body-garbage.obj" in text
    assert {p.name for p in obj.description.parts} == {"link_0", "link_1"}
    # The object still works: the oracle opens it.
    split = "test" if shape_in_split("StorageFurniture", 7002, "test") else "train"
    wins = 0
    for i in range(6):
        spec = physics_world.load(SceneKey("StorageFurniture", split, 0, i), assets=str(tmp_path))
        wins += physics_world.execute(oracle_pose(spec)).success
    assert wins >= 5


def test_no_usable_base_mesh_is_an_error(tmp_path):
    folder = write_cabinet(tmp_path / "7003", broken_base=True)
    with pytest.warns(PartNetWarning), pytest.raises(PartNetError, match="the base has no usable mesh"):
        load_partnet_object(folder)


def test_a_part_inside_the_base_is_kept_as_sapien_simulates_it(tmp_path, physics_world):
    """Collisions between a link and its parent are off (SAPIEN's URDF loader): a drawer sunk into the
    base is not pushed out, so it stays a target, and the oracle opens it."""
    folder = write_cabinet(tmp_path / "7004", drifting_drawer=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PartNetWarning)
        obj = load_partnet_object(folder)
    assert {p.name for p in obj.description.parts} == {"link_0", "link_1"}
    split = "test" if shape_in_split("StorageFurniture", 7004, "test") else "train"
    wins = {"link_0": [], "link_1": []}
    for i in range(8):
        spec = physics_world.load(SceneKey("StorageFurniture", split, 0, i), assets=str(tmp_path))
        wins[spec.target_part.name].append(physics_world.execute(oracle_pose(spec)).success)
    assert all(wins["link_0"]) and all(wins["link_1"]) and wins["link_0"] and wins["link_1"]


def test_drift_checks_parts_against_each_other_and_the_base_only_when_asked():
    from lerobot_scvla.sim.objects.mesh import Mesh
    from lerobot_scvla.sim.partnet.drift import DRIFT_TOLERANCE, RestingPart, drift

    def box(lo, hi):
        return Mesh.from_points(
            np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        )

    base = [box((-0.5, -0.5, -0.5), (0.5, 0.5, 0.5))]
    inside = RestingPart(
        [box((0.3, -0.2, -0.2), (0.6, 0.2, 0.2))], "prismatic", np.array([1.0, 0, 0]), np.zeros(3), 0.5
    )
    far = RestingPart(
        [box((0.0, 2.0, 0.0), (0.2, 2.2, 0.2))], "prismatic", np.array([1.0, 0, 0]), np.zeros(3), 0.5
    )
    assert max(drift(base, [inside, far])) <= DRIFT_TOLERANCE  # the base is the parts' parent
    assert drift(base, [inside, far], parent_collisions=True)[0] > DRIFT_TOLERANCE
    twin = RestingPart(
        [box((0.35, -0.1, -0.1), (0.55, 0.1, 0.1))], "prismatic", np.array([0, 0, 1.0]), np.zeros(3), 0.5
    )
    moved = drift(base, [inside, twin, far])
    assert moved[0] > DRIFT_TOLERANCE and moved[1] > DRIFT_TOLERANCE and moved[2] <= DRIFT_TOLERANCE


def test_no_target_left_is_an_error(tmp_path):
    folder = write_cabinet(tmp_path / "7005", door=False)
    (folder / "semantics.txt").write_text("link_2 static cabinet_frame\nlink_1 slider button\n")
    with pytest.raises(PartNetError, match=r"no pull-actuatable part is left \(link_1: a push button"):
        load_partnet_object(folder)


def test_fixed_joint_the_semantics_call_a_hinge_is_rebuilt(tmp_path, physics_world):
    folder = write_cabinet(tmp_path / "7006", door_joint="fixed", drawer=False)
    with pytest.warns(PartNetWarning, match="fixed in mobility.urdf but semantics.txt calls it a hinge"):
        obj = load_partnet_object(folder)
    (door,) = obj.description.parts
    assert door.joint.kind == "revolute" and door.joint.limit == pytest.approx(np.radians(103.1))
    np.testing.assert_allclose(np.abs(door.joint.axis), [0, 0, 1], atol=1e-6)
    split = "test" if shape_in_split("StorageFurniture", 7006, "test") else "train"
    spec = physics_world.load(SceneKey("StorageFurniture", split, 0, 0), assets=str(tmp_path))
    assert physics_world.execute(oracle_pose(spec)).success


def test_missing_meta_and_unknown_category(tmp_path):
    folder = write_cabinet(tmp_path / "7007")
    (folder / "meta.json").write_text(json.dumps({"model_cat": "Airplane"}))
    with pytest.raises(PartNetError, match="not one of the benchmark's categories"):
        load_partnet_object(folder)
    (folder / "meta.json").unlink()
    with pytest.raises(PartNetError, match="meta.json: missing"):
        load_partnet_object(folder)


def write_drawer_tower(folder: Path, drawers: int) -> Path:
    """A tall chest of ``drawers`` drawers (z-up frame, no root rotation), each with a continuous knob."""
    tex = folder / "textured_objs"
    tex.mkdir(parents=True, exist_ok=True)
    h = 0.12 * drawers
    (tex / "body.obj").write_text(_z_obj((-0.25, -0.3, 0.0), (0.2, 0.3, h)))
    body = '<collision><geometry><mesh filename="textured_objs/body.obj"/></geometry></collision>'
    links, joints, sem = [f'<link name="base">{body}</link>'], [], []
    for k in range(drawers):
        z0 = 0.12 * k + 0.005
        (tex / f"d{k}.obj").write_text(_z_obj((0.2, -0.28, z0), (0.23, 0.28, z0 + 0.11)))
        (tex / f"k{k}.obj").write_text(_z_obj((0.23, -0.02, z0 + 0.04), (0.25, 0.02, z0 + 0.07)))
        links.append(
            f'<link name="link_{k}"><collision><geometry><mesh filename="textured_objs/d{k}.obj"/></geometry>'
            "</collision></link>"
        )
        links.append(
            f'<link name="knob_{k}"><collision><geometry><mesh filename="textured_objs/k{k}.obj"/></geometry>'
            "</collision></link>"
        )
        joints.append(
            f'<joint name="j{k}" type="prismatic"><axis xyz="1 0 0"/><parent link="base"/>'
            f'<child link="link_{k}"/><limit lower="0" upper="1.0"/></joint>'
        )
        joints.append(
            f'<joint name="jk{k}" type="continuous"><origin xyz="0.24 0 {z0 + 0.055}"/><axis xyz="1 0 0"/>'
            f'<parent link="link_{k}"/><child link="knob_{k}"/></joint>'
        )
        sem.append(f"link_{k} slider drawer")
    (folder / "mobility.urdf").write_text(f'<robot name="tower">{"".join(links)}{"".join(joints)}</robot>')
    (folder / "semantics.txt").write_text("\n".join(sem) + "\n")
    (folder / "meta.json").write_text(json.dumps({"model_cat": "StorageFurniture"}))
    return folder


def _z_obj(lo, hi) -> str:
    """An OBJ of the box ``lo..hi`` in the object's own (z-up) frame."""
    corners = [(x, y, z) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
    return "\n".join(f"v {x} {y} {z}" for x, y, z in corners) + "\nf 1 2 3\n"


def test_very_many_links_keep_the_largest_targets(tmp_path):
    folder = write_drawer_tower(tmp_path / "tower", 20)
    with pytest.warns(PartNetWarning, match="more than 16 targets"):
        obj = load_partnet_object(folder)
    parts = obj.description.parts
    assert len(parts) == 16 and all(p.task == "open the drawer" for p in parts)
    assert sum("more than 16 targets" in r for r in obj.excluded.values()) == 4
    # The knobs turn about their own axis: frozen into their drawers, noted but not warned about.
    assert all("continuous joint" in obj.excluded[f"knob_{k}"] for k in range(20))


def test_coacd_collisions_are_opt_in_and_cached(tmp_path):
    pytest.importorskip("coacd")
    from lerobot_scvla.sim.partnet.cache import partnet_cache_dir

    folder = write_cabinet(tmp_path / "7008")
    hull = load_partnet_object(folder)
    assert hull.description.attributes["collision"] == "hull"
    before = set(partnet_cache_dir("coacd").iterdir())
    obj = load_partnet_object(folder, collision="coacd", use_disk_cache=False)
    made = set(partnet_cache_dir("coacd").iterdir()) - before
    assert made and obj.description.attributes["collision"] == "coacd"
    assert {p.name for p in obj.description.parts} == {"link_0", "link_1"}
    with pytest.raises(PartNetError, match="collision='fancy'"):
        load_partnet_object(folder, collision="fancy")
