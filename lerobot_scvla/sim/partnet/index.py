"""The objects of a folder, by category, and their train/test split.

:func:`partnet_index` groups the objects of a folder (or the single object a folder is) by category; shape
``i`` of a category is its ``i``-th object by model id, and the seeded hash of
:func:`lerobot_scvla.scenes.shape_in_split` on the model id (:func:`model_key`) splits them into train and
test.
"""

from __future__ import annotations

import warnings
from pathlib import Path

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.scenes import shape_in_split
from lerobot_scvla.sim.objects.base import stable_int
from lerobot_scvla.sim.partnet.errors import PartNetError, PartNetWarning
from lerobot_scvla.sim.partnet.urdf import read_category

_INDEX: dict[tuple[str, int], dict[str, list[Path]]] = {}


def is_partnet_object(folder: Path) -> bool:
    """Whether ``folder`` looks like one PartNet-Mobility object (it has a ``mobility.urdf``)."""
    return (folder / "mobility.urdf").is_file()


def partnet_index(root: str | Path) -> dict[str, list[Path]]:
    """``category -> object folders`` (sorted by model id) of a folder of objects, or of one object's folder.

    Objects whose ``meta.json`` is missing or names an unknown category are skipped with a warning.

    Raises:
        PartNetError: if the folder holds no usable object.
    """
    path = Path(root).expanduser().resolve()
    if not path.is_dir():
        raise PartNetError(f"{path}: not a folder of PartNet-Mobility objects.")
    key = (str(path), path.stat().st_mtime_ns)
    if key in _INDEX:
        return _INDEX[key]
    folders = [path] if is_partnet_object(path) else sorted(p for p in path.iterdir() if is_partnet_object(p))
    index: dict[str, list[Path]] = {}
    for f in folders:
        try:
            cat, _ = read_category(f)
        except PartNetError as exc:
            warnings.warn(f"skipped {f.name}: {exc}", PartNetWarning, stacklevel=2)
            continue
        index.setdefault(cat, []).append(f)
    if not index:
        raise PartNetError(f"{path}: no PartNet-Mobility object (a folder with mobility.urdf and meta.json).")
    for cat in index:
        index[cat].sort(key=lambda p: (0, int(p.name), "") if p.name.isdigit() else (1, 0, p.name))
    _INDEX[key] = index
    return index


def model_key(folder: Path) -> int:
    """The integer the train/test hash splits on: the model id, or a stable hash of a non-numeric name."""
    return int(folder.name) if folder.name.isdigit() else stable_int("partnet", folder.name) % 10**9


def partnet_shape_ids(root: str | Path, category: str, split: str) -> list[int]:
    """Shape ids (indices into :func:`partnet_index`'s list) of ``category`` in ``split``.

    Raises:
        PartNetError: if the folder has no object of ``category``, or none in ``split``.
    """
    index = partnet_index(root)
    if category not in index:
        raise PartNetError(
            f"{root}: no PartNet-Mobility object of category {category!r} "
            f"(it has: {', '.join(sorted(index))})."
        )
    ids = [i for i, f in enumerate(index[category]) if shape_in_split(category, model_key(f), split)]
    if not ids:
        names = ", ".join(f.name for f in index[category])
        raise PartNetError(
            f"{root}: none of the {len(index[category])} {category} objects ({names}) is in the "
            f"{split!r} split "
            "(a seeded hash of the model id puts 30% in test, 70% in train)."
        )
    return ids


def partnet_categories(root: str | Path) -> list[str]:
    """The benchmark categories the folder has objects of, in the benchmark's order."""
    index = partnet_index(root)
    return [c for c in ALL_CATEGORIES if c in index]


__all__ = ["is_partnet_object", "model_key", "partnet_categories", "partnet_index", "partnet_shape_ids"]
