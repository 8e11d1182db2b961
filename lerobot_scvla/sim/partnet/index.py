"""The objects of a folder, by category, their split, and which of them are usable.

:func:`partnet_index` groups the objects of a folder (or the single object a folder is) by benchmark
category from their ``meta.json`` alone (fast); shape ``i`` of a category is its ``i``-th object by model id.
Objects of other PartNet categories (Oven, CoffeeMachine, Fan, ...) are left out unless a category map puts
them onto a benchmark category (:data:`~lerobot_scvla.sim.partnet.urdf.CATEGORY_MAP_ENV`).

:func:`partnet_shape_ids` gives a split's shape ids (:mod:`.splits`) among the objects that load: each
candidate is loaded once (cached on disk), and one that cannot be used is skipped with one warning line and
recorded (:func:`skipped_objects`: the builds' reports count them).
"""

from __future__ import annotations

import warnings
from pathlib import Path

from lerobot_scvla.categories import ALL_CATEGORIES
from lerobot_scvla.sim.objects.base import stable_int
from lerobot_scvla.sim.partnet.errors import PartNetError, PartNetWarning
from lerobot_scvla.sim.partnet.loader import load_partnet_object
from lerobot_scvla.sim.partnet.splits import split_members
from lerobot_scvla.sim.partnet.urdf import benchmark_category, default_category_map, read_meta

_INDEX: dict[tuple, tuple[dict[str, list[Path]], dict[str, list[Path]]]] = {}
_SKIPPED: dict[str, dict[str, str]] = {}
_WARNED: set[str] = set()


def is_partnet_object(folder: Path) -> bool:
    """Whether ``folder`` looks like one PartNet-Mobility object (it has a ``mobility.urdf``)."""
    return (folder / "mobility.urdf").is_file()


def object_folders(root: str | Path) -> list[Path]:
    """The object folders of ``root`` (or ``[root]`` when it is one object), sorted by name.

    Raises:
        PartNetError: if ``root`` is not a folder.
    """
    path = Path(root).expanduser().resolve()
    if not path.is_dir():
        raise PartNetError(f"{path}: not a folder of PartNet-Mobility objects.")
    if is_partnet_object(path):
        return [path]
    return sorted(p for p in path.iterdir() if p.is_dir() and is_partnet_object(p))


def _sort_key(p: Path) -> tuple[int, int, str]:
    return (0, int(p.name), "") if p.name.isdigit() else (1, 0, p.name)


def _scan(root: str | Path, category_map: dict[str, str] | None) -> tuple[dict, dict]:
    cmap = default_category_map() if category_map is None else category_map
    path = Path(root).expanduser().resolve()
    key = (str(path), path.stat().st_mtime_ns if path.exists() else 0, tuple(sorted(cmap.items())))
    if key not in _INDEX:
        index: dict[str, list[Path]] = {}
        others: dict[str, list[Path]] = {}
        for f in object_folders(path):
            try:
                raw, _ = read_meta(f)
            except PartNetError as exc:
                _warn_once(f"skipped {f.name}: {exc}")
                others.setdefault("(unreadable meta.json)", []).append(f)
                continue
            cat = benchmark_category(raw, cmap)
            (index.setdefault(cat, []) if cat else others.setdefault(raw, [])).append(f)
        for group in (*index.values(), *others.values()):
            group.sort(key=_sort_key)
        _INDEX[key] = (index, others)
    return _INDEX[key]


def _warn_once(msg: str) -> None:
    if msg not in _WARNED:
        _WARNED.add(msg)
        warnings.warn(msg, PartNetWarning, stacklevel=3)


def partnet_index(root: str | Path, category_map: dict[str, str] | None = None) -> dict[str, list[Path]]:
    """``benchmark category -> object folders`` (sorted by model id), from ``meta.json`` alone.

    Raises:
        PartNetError: if the folder holds no object of a benchmark category (the message names the others).
    """
    index, others = _scan(root, category_map)
    if not index:
        found = f" (it has {', '.join(f'{len(v)} {k}' for k, v in sorted(others.items()))})" if others else ""
        raise PartNetError(
            f"{Path(root).expanduser().resolve()}: no PartNet-Mobility object of a benchmark category "
            f"(a folder with mobility.urdf and meta.json){found}; map a category onto one with "
            "LEROBOT_SCVLA_PARTNET_CATEGORY_MAP=<PartNetCategory>=<Category>."
        )
    return index


def other_categories(root: str | Path, category_map: dict[str, str] | None = None) -> dict[str, list[Path]]:
    """``PartNet category -> object folders`` of the categories outside the benchmark (not mapped)."""
    return _scan(root, category_map)[1]


def model_key(folder: Path) -> int:
    """The integer the train/test hash splits on: the model id, or a stable hash of a non-numeric name."""
    return int(folder.name) if folder.name.isdigit() else stable_int("partnet", folder.name) % 10**9


def usable(folder: Path) -> str | None:
    """``None`` if the object loads, else the reason (recorded in :func:`skipped_objects`, warned once)."""
    try:
        load_partnet_object(folder)
        return None
    except PartNetError as exc:
        reason = str(exc).removeprefix(f"{folder}: ")
        root = str(folder.parent)  # object_folders' children of the resolved root (links not followed)
        if folder.name not in _SKIPPED.setdefault(root, {}):
            _SKIPPED[root][folder.name] = reason
            warnings.warn(
                f"skipped PartNet-Mobility object {folder.name}: {reason}", PartNetWarning, stacklevel=2
            )
        return reason


def skipped_objects(root: str | Path | None = None) -> dict[str, str]:
    """``model id -> reason`` of the objects this process skipped so far (of folder ``root`` when given)."""
    if root is None:
        groups = list(_SKIPPED.values())
    else:
        path = Path(root).expanduser().resolve()
        groups = [
            _SKIPPED.get(str(path), {}),
            {k: v for k, v in _SKIPPED.get(str(path.parent), {}).items() if k == path.name},
        ]
    out = {name: reason for group in groups for name, reason in group.items()}
    return dict(sorted(out.items()))


def partnet_shape_ids(root: str | Path, category: str, split: str, split_file: str = "") -> list[int]:
    """Shape ids (indices into :func:`partnet_index`'s list) of ``category``'s usable objects in ``split``.

    ``split_file`` lists each split's objects (:mod:`~lerobot_scvla.sim.partnet.splits`; empty: the default
    split).

    Raises:
        PartNetError: if the folder has no object of ``category``, or no usable one in ``split`` (the
            message says why and which flag to use).
    """
    index = partnet_index(root)
    if category not in index:
        raise PartNetError(
            f"{root}: no PartNet-Mobility object of category {category!r} "
            f"(it has: {', '.join(sorted(index))})."
        )
    folders = index[category]
    members = split_members(
        category, [f.name for f in folders], [model_key(f) for f in folders], split, split_file
    )
    ids = [i for i in members if usable(folders[i]) is None]
    if not ids:
        names = ", ".join(f.name for f in folders)
        if split_file:
            why = f"split_file={split_file} lists none of them for {split!r}"
        elif members:
            why = "none of them loads (see the warnings)"
        else:
            why = "an unseen category's objects are all in 'test'"
        raise PartNetError(
            f"{root}: no usable {category} object ({names}) in the {split!r} split ({why}); "
            "use --split / --env.split, or list the objects with --split_file."
        )
    return ids


def partnet_categories(root: str | Path, split: str | None = None, split_file: str = "") -> list[str]:
    """The benchmark categories the folder has objects of (usable ones in ``split``, when given), in order.

    With a split, each category left out is reported with one warning line.

    Raises:
        PartNetError: with a split, when no category has a usable object in it (naming the flags to use).
    """
    index = partnet_index(root)
    cats = [c for c in ALL_CATEGORIES if c in index]
    if split is None:
        return cats
    out = []
    for c in cats:
        try:
            partnet_shape_ids(root, c, split, split_file)
            out.append(c)
        except PartNetError as exc:
            _warn_once(f"skipped category {c}: {exc}")
    if not out:
        raise PartNetError(
            f"{root}: no category has a usable object in the {split!r} split; use --split / --env.split, "
            "list the objects with --split_file, or check the objects with scvla-partnet-index."
        )
    return out


__all__ = [
    "is_partnet_object",
    "model_key",
    "object_folders",
    "other_categories",
    "partnet_categories",
    "partnet_index",
    "partnet_shape_ids",
    "skipped_objects",
    "usable",
]
