"""The object source a scene's ``assets`` flag names: ``procedural`` or a folder of PartNet-Mobility objects.

The scene spec, the env and the builders go through :func:`object_source` (an
:class:`~lerobot_scvla.sim.objects.source.ObjectSource`), never through a source's internals.
"""

from __future__ import annotations

from lerobot_scvla.scenes import PROCEDURAL
from lerobot_scvla.sim.objects import PROCEDURAL_SOURCE
from lerobot_scvla.sim.objects.source import ObjectSource


def object_source(assets: str, split_file: str = "") -> ObjectSource:
    """The source of ``assets``: the procedural generators, or the PartNet-Mobility folder ``assets``.

    ``split_file`` (a folder's ``--split_file``) lists each split's objects. The PartNet-Mobility loader is
    imported on first use.
    """
    if assets == PROCEDURAL:
        return PROCEDURAL_SOURCE
    from lerobot_scvla.sim.partnet.source import PartNetSource

    return PartNetSource(assets, split_file)


def categories_with_assets(assets: str, split: str | None = None, split_file: str = "") -> list[str]:
    """The categories scenes can be built for: all procedural ones, or those a PartNet-Mobility folder has.

    ``assets`` is a scene flag's value (``procedural`` or a folder); the env and the builders both use this.
    With a ``split``, a folder's categories without a usable object in it are left out (one warning line
    each).
    """
    source = object_source(assets, split_file)
    if split is None or assets == PROCEDURAL:
        return source.categories()
    return source.categories(split)  # type: ignore[call-arg]


def skipped_objects(assets: str) -> dict[str, str]:
    """``model id -> reason`` of the PartNet-Mobility objects skipped so far (empty for procedural assets)."""
    if assets == PROCEDURAL:
        return {}
    from lerobot_scvla.sim.partnet.index import skipped_objects as skipped

    return skipped(assets)


__all__ = ["ObjectSource", "categories_with_assets", "object_source", "skipped_objects"]
