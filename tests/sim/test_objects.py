"""The procedural generators: valid, varied, normalized descriptions with a seeded train/test split."""

from __future__ import annotations

import numpy as np
import pytest

from lerobot_scvla.policy.text.prompts import TASK_VERB_STATES
from lerobot_scvla.scenes import shape_in_split
from lerobot_scvla.sim.objects import (
    MIN_JOINT_RANGE,
    OBJECT_RADIUS,
    Box,
    Cylinder,
    get_generator,
    make_object,
    shape_ids,
)
from lerobot_scvla.sim.objects.base import Joint, Rect, cut_hinge_strip

from .conftest import CATEGORIES

N_SHAPES = 60


def _on_some_face(rect: Rect, shapes) -> bool:
    """The rectangle's centre lies on a face of one of the part's primitives, with a matching normal."""
    c, n = np.asarray(rect.center), np.asarray(rect.normal)
    for s in shapes:
        if isinstance(s, Box):
            lo, hi = s.aabb()
            k = int(np.argmax(np.abs(n)))
            face = hi[k] if n[k] > 0 else lo[k]
            others = [i for i in range(3) if i != k]
            if abs(c[k] - face) < 1e-9 and all(lo[i] - 1e-9 <= c[i] <= hi[i] + 1e-9 for i in others):
                return True
        elif isinstance(s, Cylinder) and abs(n[s.axis]) > 0.5:
            cap = s.center[s.axis] + np.sign(n[s.axis]) * s.half_length
            if abs(c[s.axis] - cap) < 1e-9:
                return True
    return False


@pytest.mark.parametrize("category", CATEGORIES)
def test_descriptions_are_valid_and_normalized(category):
    for shape_id in range(N_SHAPES):
        obj = make_object(category, shape_id)
        lo, hi = obj.bounds()
        np.testing.assert_allclose((lo + hi) / 2, 0.0, atol=1e-9)
        assert np.linalg.norm(hi - lo) / 2 == pytest.approx(OBJECT_RADIUS)
        assert obj.parts, "every object has a movable part"
        names = [p.name for p in obj.parts]
        assert len(set(names)) == len(names)
        for part in obj.parts:
            assert part.joint.limit >= MIN_JOINT_RANGE
            assert part.joint.kind in ("prismatic", "revolute")
            assert part.task == f"{part.verb} the {part.noun}"
            assert part.verb in TASK_VERB_STATES, "the detection question knows the verb's state word"
            assert part.region, f"{category} {shape_id} {part.name}: empty region"
            for rect in part.region:
                assert np.allclose(rect.normal, part.normal), "region faces share the movable plane's normal"
                assert rect.half_u > 0 and rect.half_v > 0
                assert _on_some_face(rect, part.shapes), (
                    f"{category} {shape_id} {part.name}: rect off the part"
                )
            if part.joint.kind == "revolute":
                assert part.min_lever > 0
                a, o = np.asarray(part.joint.axis), np.asarray(part.joint.origin)
                for rect in part.region:  # every corner is at least min_lever from the hinge
                    for su in (-1, 1):
                        for sv in (-1, 1):
                            p = np.asarray(rect.center) + su * rect.half_u * np.asarray(rect.axis_u)
                            p = p + sv * rect.half_v * rect.axis_v
                            rel = p - o
                            assert np.linalg.norm(rel - (rel @ a) * a) >= part.min_lever - 1e-9


@pytest.mark.parametrize("category", CATEGORIES)
def test_revolute_parts_open_outwards(category):
    """A small positive rotation moves the movable face's points along its outward normal."""
    for shape_id in range(20):
        for part in make_object(category, shape_id).parts:
            rot, t = part.transform(0.05)
            for rect in part.region:
                c = np.asarray(rect.center)
                assert (rot @ c + t - c) @ np.asarray(part.normal) > 0


def test_shape_split_is_disjoint_and_seeded():
    for category in CATEGORIES:
        train, test = set(shape_ids(category, "train")), set(shape_ids(category, "test"))
        assert train and test and not train & test
        assert set(shape_ids(category, "test_b")) == test
        assert len(train | test) == get_generator(category).num_shapes
        assert all(shape_in_split(category, i, "test") for i in list(test)[:20])


@pytest.mark.parametrize("category", CATEGORIES)
def test_shapes_are_deterministic_and_varied(category):
    a, b = make_object(category, 7), make_object(category, 7)
    assert a.base == b.base and a.parts == b.parts
    sizes, layouts = set(), set()
    for shape_id in range(40):
        obj = make_object(category, shape_id)
        lo, hi = obj.bounds()
        sizes.add(tuple(np.round((hi - lo) / np.max(hi - lo), 2)))
        layouts.add((len(obj.parts), tuple(sorted(obj.attributes.items()))))
    assert len(sizes) >= 10, "proportions vary"
    assert len(layouts) >= 4, "parts / handles / hinge sides vary"


def test_category_coverage_of_joint_types():
    """Prismatic joints and revolute joints about vertical and horizontal axes all occur."""
    kinds = set()
    for category in CATEGORIES:
        for shape_id in range(30):
            for part in make_object(category, shape_id).parts:
                if part.joint.kind == "prismatic":
                    kinds.add("prismatic")
                else:
                    kinds.add("vertical" if abs(part.joint.axis[2]) > 0.9 else "horizontal")
    assert kinds == {"prismatic", "vertical", "horizontal"}


def test_cut_hinge_strip():
    rect = Rect((0.0, 0.5, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0), 0.3, 0.5)  # spans y in [0, 1]
    joint = Joint("revolute", (0.0, 0.0, -1.0), (0.0, 0.0, 0.0), 1.5)
    cut = cut_hinge_strip(rect, joint, 0.2)
    v = np.asarray(cut.center) + cut.half_v * cut.axis_v
    w = np.asarray(cut.center) - cut.half_v * cut.axis_v
    assert sorted([v[1], w[1]]) == pytest.approx([0.2, 1.0])
    assert cut_hinge_strip(rect, joint, 1.5) is None


def test_unknown_category_and_bad_shape_id():
    with pytest.raises(ValueError, match="No procedural generator"):
        make_object("Airplane", 0)
    with pytest.raises(ValueError, match="shape ids"):
        make_object("Box", 10_000)
