"""The train / test split of a category's PartNet-Mobility objects (the paper's protocol), or a split file.

Without a split file:

* an **unseen** category's objects are all ``test`` (none is ``train``);
* a **seen** category's objects are split by object with the seeded hash of
  :func:`lerobot_scvla.scenes.shape_in_split` on the model id (30 % test), with two guarantees for small
  categories: with two or more objects at least one is ``test`` and one ``train`` (the object hashed nearest
  the other side moves), and a category's single object is in both splits (there is no held-out shape).

A split file (``--split_file`` / ``--env.split_file``, handed down explicitly to every function that picks a
split's objects) lists the objects instead:
a text file with one model id per line (anything after the first blank or comma on a line is ignored, so
Where2Act's ``stats/*.txt`` lists work; ``#`` starts a comment) lists the asked split's objects, or a JSON
file ``{"train": [ids], "test": [ids]}`` lists each split. ``test_b`` uses ``test``'s objects.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from lerobot_scvla.categories import SEEN_CATEGORIES
from lerobot_scvla.sim.partnet.errors import PartNetError

TEST_FRACTION = 0.3


def _u(category: str, key: int) -> float:
    """The hash :func:`lerobot_scvla.scenes.shape_in_split` compares with the test fraction."""
    digest = hashlib.sha256(f"shape-split|{category}|{key}".encode()).digest()
    return int.from_bytes(digest[:8], "little") / 2.0**64


def read_split_file(path: str | Path, split: str) -> set[str]:
    """The model ids a split file lists for ``split`` (see the module).

    Raises:
        PartNetError: if the file is missing or unreadable, or a JSON file has no list for ``split``.
    """
    p = Path(path).expanduser()
    shape_split = "test" if split == "test_b" else split
    try:
        text = p.read_text()
    except OSError as exc:
        raise PartNetError(f"split_file={str(path)!r}: cannot be read ({exc}).") from None
    if p.suffix.lower() == ".json":
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PartNetError(f"split_file={str(path)!r}: not readable JSON ({exc}).") from None
        if not isinstance(data, dict) or not isinstance(data.get(shape_split), list):
            raise PartNetError(
                f'split_file={str(path)!r}: expected {{"train": [ids], "test": [ids]}} with a '
                f"{shape_split!r} list."
            )
        return {str(x).strip() for x in data[shape_split]}
    ids = set()
    for line in text.splitlines():
        word = line.split("#", 1)[0].replace(",", " ").split()
        if word:
            ids.add(word[0])
    return ids


def split_members(
    category: str, model_ids: list[str], keys: list[int], split: str, split_file: str = ""
) -> list[int]:
    """Indices (into ``model_ids``) of the objects of ``category`` in ``split`` (see the module).

    Args:
        category: the benchmark category.
        model_ids: its objects' model ids.
        keys: the integers the hash splits on (:func:`~lerobot_scvla.sim.partnet.index.model_key`).
        split: ``train``, ``test`` or ``test_b``.
        split_file: a split file listing the objects (empty: the seeded hash split).
    """
    if split_file:
        listed = read_split_file(split_file, split)
        return [i for i, m in enumerate(model_ids) if m in listed]
    test = split in ("test", "test_b")
    n = len(model_ids)
    if category not in SEEN_CATEGORIES:
        return list(range(n)) if test else []
    if n == 1:
        return [0]
    u = [_u(category, k) for k in keys]
    is_test = [x < TEST_FRACTION for x in u]
    if not any(is_test):
        is_test[min(range(n), key=lambda i: u[i])] = True
    elif all(is_test):
        is_test[max(range(n), key=lambda i: u[i])] = False
    return [i for i in range(n) if is_test[i] == test]


__all__ = ["TEST_FRACTION", "read_split_file", "split_members"]
