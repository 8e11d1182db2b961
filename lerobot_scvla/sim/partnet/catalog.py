"""The index of a folder of PartNet-Mobility objects, cached in the user cache folder.

Per object: its category, joints, kept targets and the reason for each movable link dropped (or for the
object itself).

:func:`build_catalog` loads every object once (a progress bar shows it; each load is cached on disk, so a
second run reads the cache) and :func:`format_catalog` prints it per category: usable / total and reasons.
Objects of categories outside the benchmark are listed as such (map them with a category map).
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from lerobot_scvla.sim.partnet.cache import digest, partnet_cache_dir, read_cached, write_cached
from lerobot_scvla.sim.partnet.errors import PartNetError
from lerobot_scvla.sim.partnet.index import object_folders
from lerobot_scvla.sim.partnet.loader import LOADER_VERSION, load_partnet_object
from lerobot_scvla.sim.partnet.urdf import benchmark_category, default_category_map, parse_urdf, read_meta


@dataclass(frozen=True)
class CatalogEntry:
    """One object of the index.

    Attributes:
        model_id: its folder's name.
        partnet_category: ``meta.json``'s ``model_cat``.
        category: its benchmark category (``None``: outside the benchmark, not mapped).
        joints: joint kind -> count, from ``mobility.urdf``.
        targets: the kept targets' tasks, by link.
        dropped: movable link -> why it is not a target.
        movable: how many links move (revolute, prismatic, continuous).
        status: ``usable``, ``rejected`` or ``not a benchmark category``.
        reason: why the object is rejected (empty when usable).
        seconds: its load time (the first load, before any cache).
    """

    model_id: str
    partnet_category: str
    category: str | None
    joints: dict[str, int] = field(default_factory=dict)
    targets: dict[str, str] = field(default_factory=dict)
    dropped: dict[str, str] = field(default_factory=dict)
    movable: int = 0
    status: str = "usable"
    reason: str = ""
    seconds: float = 0.0


def _entry(folder: Path, category_map: dict[str, str]) -> CatalogEntry:
    try:
        raw, _ = read_meta(folder)
    except PartNetError as exc:
        return CatalogEntry(folder.name, "?", None, status="rejected", reason=str(exc))
    joints: dict[str, int] = {}
    try:
        _, js = parse_urdf(folder / "mobility.urdf")
        joints = dict(Counter(j.kind for j in js))
    except PartNetError:
        pass
    cat = benchmark_category(raw, category_map)
    if cat is None:
        return CatalogEntry(folder.name, raw, None, joints, status="not a benchmark category")
    t0 = time.perf_counter()
    try:
        obj = load_partnet_object(folder, category_map=category_map)
    except PartNetError as exc:
        reason = str(exc).removeprefix(f"{folder}: ")
        return CatalogEntry(
            folder.name, raw, cat, joints, status="rejected", reason=reason, seconds=time.perf_counter() - t0
        )
    return CatalogEntry(
        folder.name,
        raw,
        cat,
        joints,
        {p.name: p.task for p in obj.description.parts},
        dict(obj.excluded),
        obj.movable,
        seconds=obj.seconds,
    )


def build_catalog(
    root: str | Path, category_map: dict[str, str] | None = None, progress: bool = True
) -> list[CatalogEntry]:
    """The index of ``root`` (see the module), from the cache when nothing changed."""
    from tqdm.auto import tqdm

    cmap = default_category_map() if category_map is None else category_map
    folders = object_folders(root)
    stamp = [
        (
            f.name,
            (f / "mobility.urdf").stat().st_mtime_ns,
            (f / "meta.json").stat().st_mtime_ns if (f / "meta.json").exists() else 0,
        )
        for f in folders
    ]
    path = (
        partnet_cache_dir("index")
        / f"{digest(LOADER_VERSION, Path(root).expanduser().resolve(), stamp, sorted(cmap.items()))}.pkl"
    )
    cached = read_cached(path)
    if isinstance(cached, list):
        return cached
    entries = [
        _entry(f, cmap)
        for f in tqdm(folders, desc="scvla-partnet-index", unit="object", disable=not progress)
    ]
    write_cached(path, entries)
    return entries


def format_catalog(entries: list[CatalogEntry], verbose: bool = False) -> str:
    """The index as text: per category, usable / total and the reasons (per object with ``verbose``)."""
    lines = []
    by_cat: dict[str, list[CatalogEntry]] = {}
    for e in entries:
        by_cat.setdefault(e.category or f"{e.partnet_category} (not a benchmark category)", []).append(e)
    for cat in sorted(by_cat):
        group = by_cat[cat]
        ok = [e for e in group if e.status == "usable"]
        lines.append(f"{cat}: {len(ok)} / {len(group)} usable")
        for e in group:
            if e.status == "usable":
                kept = ", ".join(f"{k} ({v})" for k, v in e.targets.items())
                lines.append(
                    f"  {e.model_id}: usable, {len(e.targets)} / {e.movable} movable links kept: {kept} "
                    f"[{e.seconds:.1f} s]"
                )
                if verbose:
                    lines += [f"    dropped {k}: {v}" for k, v in e.dropped.items()]
            elif e.status == "rejected":
                lines.append(f"  {e.model_id}: rejected: {e.reason}")
            else:
                joints = ", ".join(f"{k} {v}" for k, v in sorted(e.joints.items()))
                lines.append(
                    f"  {e.model_id}: {e.partnet_category} is not a benchmark category ({joints}); "
                    f"map it with --category_map {e.partnet_category}=<Category>"
                )
    return "\n".join(lines)


__all__ = ["CatalogEntry", "build_catalog", "format_catalog"]
