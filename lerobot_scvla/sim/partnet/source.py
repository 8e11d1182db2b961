"""A folder of PartNet-Mobility objects as an :class:`~lerobot_scvla.sim.objects.source.ObjectSource`."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from lerobot_scvla.sim.objects.base import ObjectDescription
from lerobot_scvla.sim.objects.source import ObjectSource
from lerobot_scvla.sim.partnet.errors import PartNetError
from lerobot_scvla.sim.partnet.index import (
    partnet_categories,
    partnet_index,
    partnet_shape_ids,
    skipped_objects,
)
from lerobot_scvla.sim.partnet.loader import load_partnet_object


def make_partnet_object(root: str | Path, category: str, shape_id: int) -> ObjectDescription:
    """Shape ``shape_id`` of ``category`` in the folder ``root``, normalized, its shape id set."""
    folders = partnet_index(root).get(category, [])
    if not 0 <= shape_id < len(folders):
        raise PartNetError(f"{root}: {category} has shape ids 0..{len(folders) - 1}, got {shape_id}.")
    desc = load_partnet_object(folders[shape_id]).description
    return replace(desc, shape_id=shape_id)


class PartNetSource(ObjectSource):
    """The objects of a folder of PartNet-Mobility objects (or of one object's folder).

    Shape ``i`` of a category is its ``i``-th object by model id (:func:`partnet_index`); the split follows
    :mod:`~lerobot_scvla.sim.partnet.splits`; objects that cannot be used are skipped with one warning line
    (:meth:`skipped`). Errors are :class:`~lerobot_scvla.sim.partnet.errors.PartNetError` s.

    Args:
        root: the folder (as given: messages name it so).
        split_file: a file listing each split's objects (``--split_file``); empty: the default split.
    """

    def __init__(self, root: str | Path, split_file: str = "") -> None:
        self.root = root
        self.split_file = split_file

    def categories(self, split: str | None = None) -> list[str]:
        """The benchmark categories the folder has objects of (with usable ones in ``split``, when given)."""
        return partnet_categories(self.root, split, self.split_file)

    def shape_ids(self, category: str, split: str) -> list[int]:
        """Shape ids of ``category``'s usable objects in ``split`` (an error if there is none)."""
        return partnet_shape_ids(self.root, category, split, self.split_file)

    def skipped(self) -> dict[str, str]:
        """``model id -> reason`` of the objects skipped so far in this process."""
        return skipped_objects(self.root)

    def make(self, category: str, shape_id: int) -> ObjectDescription:
        """Shape ``shape_id`` of ``category``, loaded (cached), normalized, its shape id set."""
        return make_partnet_object(self.root, category, shape_id)

    def __repr__(self) -> str:
        extra = f", split_file={self.split_file!r}" if self.split_file else ""
        return f"PartNetSource({str(self.root)!r}{extra})"


__all__ = ["PartNetSource", "make_partnet_object"]
