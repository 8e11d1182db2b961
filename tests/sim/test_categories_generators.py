"""The 24 generators added to the first six: joints, axes, limits, tasks, variety and the shape split."""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.prompts import TASK_VERB_STATES
from lerobot_scvla.scenes import shape_in_split
from lerobot_scvla.sim.objects import MIN_JOINT_RANGE, PROCEDURAL_CATEGORIES, get_generator, make_object

FIRST_SIX = ("StorageFurniture", "Refrigerator", "Microwave", "Laptop", "Box", "TrashCan")
NEW = [c for c in ALL_CATEGORIES if c not in FIRST_SIX]

# task -> {(joint kind, axis: the axis index its direction lies along)}, from the real objects' mechanics.
X, Y, Z = 0, 1, 2
EXPECTED: dict[str, dict[str, set[tuple[str, int]]]] = {
    "Safe": {"open the door": {("revolute", Z)}},
    "Door": {"open the door": {("revolute", Z)}},
    "Display": {"rotate the screen": {("revolute", Y)}},
    "Lighter": {"open the lid": {("revolute", X)}},
    "Mouse": {"open the cover": {("revolute", Y)}},  # stand-in for its push buttons
    "KitchenPot": {"lift the lid": {("prismatic", Z)}},
    "Suitcase": {"pull the handle": {("prismatic", Z)}, "open the lid": {("revolute", Z), ("revolute", Y)}},
    "Pliers": {"open the pliers": {("revolute", Z)}},
    "Remote": {"open the cover": {("revolute", Y)}},  # stand-in for its push buttons
    "Bottle": {"open the cap": {("revolute", Y)}},  # a flip-top, not a screw cap
    "FoldingChair": {"raise the seat": {("revolute", Y)}},
    "Toaster": {"pull the tray": {("prismatic", X)}},  # stand-in for its pushed lever
    "Lamp": {"rotate the lamp head": {("revolute", Y)}},
    "Dispenser": {"open the cover": {("revolute", Y)}, "open the lid": {("revolute", Y)}},
    "Toilet": {"open the lid": {("revolute", Y)}, "lift the seat": {("revolute", Y)}},
    "Scissors": {"open the scissors": {("revolute", Z)}},
    "Table": {"open the drawer": {("prismatic", X)}, "open the door": {("revolute", Z)}},
    "Stapler": {"open the stapler": {("revolute", Y)}},
    "Kettle": {"open the lid": {("revolute", Y)}, "lift the lid": {("prismatic", Z)}},
    "USB": {"rotate the cover": {("revolute", Z)}, "pull the cap": {("prismatic", X)}},
    "Switch": {"turn the switch": {("revolute", Y)}},
    "WashingMachine": {
        "open the door": {("revolute", Z)},
        "open the drawer": {("prismatic", X)},
        "open the lid": {("revolute", Y)},
    },
    "Faucet": {"lift the lever": {("revolute", Y)}},
    "Phone": {"open the phone": {("revolute", Y)}, "lift the handset": {("prismatic", Z)}},
}
N_SHAPES = 80

# The first six categories' shapes are pinned: tests and other people's data depend on them.
PINNED = {
    "StorageFurniture": "c954a020555a9fa99ddef4c74bc109f4",
    "Refrigerator": "a0f1fbd86c4fd3d75c40424c87515835",
    "Microwave": "cccd579b4e72370ae02fa0c4ae39c69b",
    "Laptop": "366ba23465817b36a2e30c4d91f3a77e",
    "Box": "d402c93d5667d7527a10da9ada8fc0d1",
    "TrashCan": "c1229f069ee05f7540d7d1d806bd4c0e",
}


def test_all_thirty_categories_have_a_generator():
    assert set(PROCEDURAL_CATEGORIES) == set(ALL_CATEGORIES)
    assert PROCEDURAL_CATEGORIES[:6] == FIRST_SIX
    assert set(EXPECTED) == set(NEW)


@pytest.mark.parametrize("category", FIRST_SIX)
def test_first_six_shapes_are_unchanged(category):
    h = hashlib.sha256()
    for i in range(0, 1000, 10):
        o = make_object(category, i)
        h.update(
            repr(
                (
                    o.base,
                    [(p.name, p.noun, p.joint, p.shapes, p.region, p.normal, p.min_lever) for p in o.parts],
                )
            ).encode()
        )
        assert all(p.verb == "open" for p in o.parts)
    assert h.hexdigest()[:32] == PINNED[category]


@pytest.mark.parametrize("category", NEW)
def test_joints_axes_limits_and_tasks(category):
    seen: dict[str, set[tuple[str, int]]] = {}
    for shape_id in range(N_SHAPES):
        for part in make_object(category, shape_id).parts:
            a = np.asarray(part.joint.axis)
            k = int(np.argmax(np.abs(a)))
            assert abs(abs(a[k]) - 1.0) < 1e-9, "joint axes are axis-aligned in the object frame"
            assert part.joint.limit >= MIN_JOINT_RANGE
            assert part.verb in TASK_VERB_STATES
            seen.setdefault(part.task, set()).add((part.joint.kind, k))
            if part.joint.kind == "prismatic":  # a slide pulls straight along its face normal
                np.testing.assert_allclose(part.joint.axis, part.normal)
            else:  # a hinge lies in the pull face's plane, perpendicular to its normal
                assert abs(a @ np.asarray(part.normal)) < 1e-9
    assert set(seen) == set(EXPECTED[category]), f"{category} tasks: {sorted(seen)}"
    for task, kinds in seen.items():
        assert kinds <= EXPECTED[category][task], f"{category} {task}: {kinds}"


@pytest.mark.parametrize("category", NEW)
def test_shapes_are_distinct_and_split(category):
    gen = get_generator(category)
    digests = {repr((o.base, [(p.shapes, p.joint) for p in o.parts])) for o in map(gen.make, range(N_SHAPES))}
    assert len(digests) == N_SHAPES, "every shape id is a different object"
    layouts = {tuple(sorted(gen.make(i).attributes.items())) for i in range(N_SHAPES)}
    assert len(layouts) >= 4, "discrete variants (layouts, handles, hinge sides...) vary too"
    train, test = set(gen.shape_ids("train")), set(gen.shape_ids("test"))
    assert not train & test and len(train | test) == gen.num_shapes == 1000
    assert 0.25 < len(test) / gen.num_shapes < 0.35
    assert all(shape_in_split(category, i, "test") for i in sorted(test)[:10])
