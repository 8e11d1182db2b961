"""Splits with few objects, split files, category maps and targets from semantics (no simulation)."""

from __future__ import annotations

import json

import pytest

from lerobot_scvla.sim.partnet.errors import PartNetError
from lerobot_scvla.sim.partnet.splits import read_split_file, split_members
from lerobot_scvla.sim.partnet.targets import Target, classify
from lerobot_scvla.sim.partnet.urdf import benchmark_category, parse_category_map


@pytest.mark.parametrize("n", [1, 2, 3, 5, 10, 40])
def test_every_seen_category_has_test_objects_and_train_objects(n):
    ids = [str(1000 + k) for k in range(n)]
    keys = [1000 + k for k in range(n)]
    train = split_members("Microwave", ids, keys, "train")
    test = split_members("Microwave", ids, keys, "test")
    assert test and train and split_members("Microwave", ids, keys, "test_b") == test
    if n == 1:
        assert train == test == [0]  # a single object is in both splits
    else:
        assert not set(train) & set(test) and sorted(train + test) == list(range(n))


def test_unseen_categories_are_all_test():
    ids, keys = ["1", "2", "3"], [1, 2, 3]
    assert split_members("Table", ids, keys, "test") == [0, 1, 2]
    assert split_members("Table", ids, keys, "train") == []


def test_split_files_text_and_json(tmp_path):
    txt = tmp_path / "test.txt"
    txt.write_text("# Where2Act stats\n7128 Microwave\n45146,StorageFurniture\n\n")
    assert read_split_file(txt, "test") == {"7128", "45146"}
    js = tmp_path / "split.json"
    js.write_text(json.dumps({"train": [45146], "test": ["7128"]}))
    assert read_split_file(js, "train") == {"45146"} and read_split_file(js, "test_b") == {"7128"}
    assert split_members("Microwave", ["7128", "7310"], [7128, 7310], "test", str(js)) == [0]
    js.write_text(json.dumps({"train": []}))
    with pytest.raises(PartNetError, match="'test' list"):
        read_split_file(js, "test")


def test_category_map_and_targets():
    assert parse_category_map("Oven=Microwave, CoffeeMachine=Microwave") == {
        "Oven": "Microwave",
        "CoffeeMachine": "Microwave",
    }
    with pytest.raises(PartNetError, match="not a benchmark category"):
        parse_category_map("Oven=Stove")
    assert (
        benchmark_category("Oven", {}) is None
        and benchmark_category("Oven", {"Oven": "Microwave"}) == "Microwave"
    )
    assert benchmark_category("storage_furniture", {}) == "StorageFurniture"
    assert classify("StorageFurniture", "rotation_door", "revolute", False) == Target("door", "open")
    assert classify("KitchenPot", "lid", "prismatic", True) == Target("lid", "lift")
    assert "push button" in classify("Remote", "button", "prismatic", False)
    assert "turns about its own axis" in classify("Microwave", "knob", "revolute", False)
    assert "continuous joint" in classify("Microwave", "rotation_tray", "continuous", False)
    assert "not a part the Microwave task opens" in classify("Microwave", "rotation_tray", "revolute", False)
    assert classify("StorageFurniture", "", "prismatic", False) == Target("drawer", "open")
