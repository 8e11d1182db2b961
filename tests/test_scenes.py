import pytest

from lerobot_scvla.categories import ALL_CATEGORIES, SEEN_CATEGORIES, UNSEEN_CATEGORIES, resolve_task
from lerobot_scvla.scenes import SceneFlags, SceneKey, shape_in_split


def test_thirty_categories_twenty_seen():
    assert len(SEEN_CATEGORIES) == 20 and len(UNSEEN_CATEGORIES) == 10 and len(ALL_CATEGORIES) == 30
    assert resolve_task("seen") == list(SEEN_CATEGORIES)
    assert resolve_task("Laptop,Box") == ["Laptop", "Box"]


def test_bad_category_suggests_camel_case():
    with pytest.raises(ValueError, match="StorageFurniture"):
        resolve_task("storage_furniture")
    with pytest.raises(ValueError, match="Unknown category"):
        resolve_task("Spaceship")


def test_scene_flags_validate():
    assert SceneFlags().split == "test"
    with pytest.raises(ValueError, match="split"):
        SceneFlags(split="val")
    with pytest.raises(ValueError, match="assets"):
        SceneFlags(assets="/no/such/folder")


def test_scene_draws_depend_only_on_the_key():
    a = SceneKey("Box", "test", 0, 5)
    assert a.object_rng().random() == SceneKey("Box", "test", 0, 5).object_rng().random()
    assert a.object_rng().random() != SceneKey("Box", "test", 0, 6).object_rng().random()
    assert a.object_rng().random() != SceneKey("Box", "test", 1, 5).object_rng().random()
    assert a.object_rng().random() != SceneKey("Laptop", "test", 0, 5).object_rng().random()


def test_test_b_shares_the_object_but_not_the_view():
    t, b = SceneKey("Box", "test", 0, 5), SceneKey("Box", "test_b", 0, 5)
    assert t.object_rng().random() == b.object_rng().random()
    assert t.view_rng().random() != b.view_rng().random()
    assert SceneKey("Box", "train", 0, 5).object_rng().random() != t.object_rng().random()


def test_shape_split_is_disjoint_and_roughly_70_30():
    train = {i for i in range(1000) if shape_in_split("Box", i, "train")}
    test = {i for i in range(1000) if shape_in_split("Box", i, "test")}
    assert not train & test and len(train | test) == 1000
    assert 220 < len(test) < 380
    assert test == {i for i in range(1000) if shape_in_split("Box", i, "test_b")}
