"""The 24 generators added to the first six: joints, axes, limits, tasks, variety and the shape split."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.policy.text.prompts import TASK_VERB_STATES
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

# The first six categories' shapes are pinned: tests and other people's data depend on them. The values
# are compared with a tolerance, not as digests of float reprs: the last bits of a generated float may differ
# between numpy / BLAS builds and CPUs. Regenerate (only on purpose) with
# `python tests/sim/test_categories_generators.py`.
GOLDEN = Path(__file__).parent / "golden" / "first_six_shapes.json"
PINNED_SHAPE_IDS = range(0, 1000, 100)


def shape_facts(category: str) -> list:
    """The pinned facts of a category's shapes: the base boxes and each part's geometry, as plain values."""

    def plain(value):
        if dataclasses.is_dataclass(value):
            return {f.name: plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, (tuple, list, np.ndarray)):
            return [plain(v) for v in value]
        if isinstance(value, (float, np.floating)):
            return float(f"{float(value):.12g}")  # 12 digits: well inside the comparison's tolerance
        if isinstance(value, (np.integer, np.bool_)):
            return value.item()
        return value

    facts = []
    for i in PINNED_SHAPE_IDS:
        o = make_object(category, i)
        parts = [(p.name, p.noun, p.joint, p.shapes, p.region, p.normal, p.min_lever) for p in o.parts]
        facts.append(plain((o.base, parts)))
    return facts


def assert_close(actual, expected, where: str = "") -> None:
    """Strings, ints and structure exactly; floats within 1e-9 (relative) or 1e-12 (absolute)."""
    if isinstance(expected, dict):
        assert isinstance(actual, dict) and actual.keys() == expected.keys(), f"{where}: keys differ"
        for k in expected:
            assert_close(actual[k], expected[k], f"{where}.{k}")
    elif isinstance(expected, list):
        assert isinstance(actual, list) and len(actual) == len(expected), f"{where}: length differs"
        for i, (a, e) in enumerate(zip(actual, expected, strict=True)):
            assert_close(a, e, f"{where}[{i}]")
    elif isinstance(expected, float):
        assert isinstance(actual, float) and math.isclose(actual, expected, rel_tol=1e-9, abs_tol=1e-12), (
            f"{where}: {actual!r} != {expected!r}"
        )
    else:
        assert actual == expected, f"{where}: {actual!r} != {expected!r}"


def test_all_thirty_categories_have_a_generator():
    assert set(PROCEDURAL_CATEGORIES) == set(ALL_CATEGORIES)
    assert PROCEDURAL_CATEGORIES[:6] == FIRST_SIX
    assert set(EXPECTED) == set(NEW)


@pytest.mark.parametrize("category", FIRST_SIX)
def test_first_six_shapes_are_unchanged(category):
    golden = json.loads(GOLDEN.read_text())
    assert_close(shape_facts(category), golden[category], category)
    for i in PINNED_SHAPE_IDS:
        assert all(p.verb == "open" for p in make_object(category, i).parts)


def test_the_shape_comparison_can_fail():
    golden = json.loads(GOLDEN.read_text())["Box"]
    moved = json.loads(json.dumps(golden).replace("0.0", "0.001", 1))
    with pytest.raises(AssertionError):
        assert_close(moved, golden)
    assert_close(json.loads(json.dumps(golden)), golden)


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


if __name__ == "__main__":  # regenerates the golden file
    GOLDEN.parent.mkdir(exist_ok=True)
    GOLDEN.write_text(json.dumps({c: shape_facts(c) for c in FIRST_SIX}, indent=None) + "\n")
    print(f"wrote {GOLDEN} ({GOLDEN.stat().st_size / 1e3:.0f} kB)")
