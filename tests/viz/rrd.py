"""Reads a saved ``.rrd`` back with Rerun's own API (rerun-sdk 0.33: ``rerun.recording.load_recording``)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class Column:
    """One entity/component column: its archetype and type, and its rows as ``(time or None, value)``."""

    entity: str
    component: str
    archetype: str
    component_type: str | None
    static: bool
    rows: list[tuple[dict[str, Any], Any]] = field(default_factory=list)

    def at(self, timeline: str | None = None, time: int | None = None) -> Any:
        """The value logged at ``timeline == time`` (the only / static one when ``timeline`` is None)."""
        if timeline is None:
            assert len(self.rows) == 1, f"{self.entity}:{self.component} has {len(self.rows)} rows"
            return self.rows[0][1]
        hits = [v for t, v in self.rows if t.get(timeline) == time]
        assert hits, f"{self.entity}:{self.component} has nothing at {timeline}={time}"
        return hits[-1]

    def array(self, timeline: str | None = None, time: int | None = None) -> np.ndarray:
        """The value as a float array."""
        return np.asarray(self.at(timeline, time), dtype=np.float64)


class Rrd:
    """The columns of a recording, keyed by ``(entity path, component)`` (e.g. ``"Arrows3D:origins"``)."""

    def __init__(self, path: str | Path) -> None:
        import rerun as rr

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", DeprecationWarning)
            rec = rr.recording.load_recording(str(path))
        self.application_id = rec.application_id()
        self.columns: dict[tuple[str, str], Column] = {}
        for c in rec.schema().component_columns():
            self.columns[(c.entity_path, c.component)] = Column(
                c.entity_path, c.component, c.archetype, c.component_type, bool(c.is_static)
            )
        timelines = [c.name for c in rec.schema().index_columns()]
        for chunk in rec.chunks():
            batch = chunk.to_record_batch().to_pydict()
            entity = chunk.entity_path
            n = chunk.num_rows
            for name, values in batch.items():
                col = self.columns.get((entity, name))
                if col is None:
                    continue
                for i in range(n):
                    if values[i] is None:
                        continue
                    times = {t: batch[t][i] for t in timelines if t in batch}
                    col.rows.append((times, values[i]))
        for col in self.columns.values():
            col.rows.sort(key=lambda r: tuple(sorted((k, str(v)) for k, v in r[0].items())))

    @property
    def entities(self) -> set[str]:
        """Every entity path."""
        return {e for e, _ in self.columns}

    def archetypes(self, entity: str) -> set[str]:
        """The archetypes logged at ``entity`` (short names: ``Arrows3D``, ``Pinhole``, ...)."""
        return {c.archetype.rsplit(".", 1)[-1] for (e, _), c in self.columns.items() if e == entity}

    def __getitem__(self, key: tuple[str, str]) -> Column:
        entity, component = key
        entity = entity if entity.startswith("/") else "/" + entity
        assert (entity, component) in self.columns, (
            f"no {component} at {entity}; entities: {sorted(self.entities)}"
        )
        return self.columns[(entity, component)]

    def has(self, entity: str, component: str) -> bool:
        """Whether ``entity`` has a ``component`` column."""
        entity = entity if entity.startswith("/") else "/" + entity
        return (entity, component) in self.columns


def blueprint_stores(path: str | Path) -> int:
    """How many blueprint stores the file holds (the default blueprint is saved beside the recording)."""
    from rerun.experimental import RrdReader

    return len(RrdReader(str(path)).blueprints())


def unpack_rgb(packed: int) -> tuple[int, int, int]:
    """Rerun's ``Color`` (0xRRGGBBAA) as ``(r, g, b)``."""
    return ((packed >> 24) & 255, (packed >> 16) & 255, (packed >> 8) & 255)
