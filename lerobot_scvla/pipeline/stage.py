"""The stage interface and registry of the main job.

A stage is a function ``run(cfg, ctx) -> dict`` registered with :func:`stage` under a name and an order
number (the main job runs stages by increasing order: 10 doctor, 20 render, 30 oracle, 40 build, 50 train,
60 evaluate, 70 visualize). Later work adds a stage module (and its config field on
:class:`~lerobot_scvla.pipeline.main.DemoConfig`) instead of editing a long script. Stages pass results on
through :class:`RunContext` (paths of what they made, figures they measured).
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

StageFn = Callable[[Any, "RunContext"], dict[str, Any]]


@dataclass
class RunContext:
    """What the stages of one run share.

    Attributes:
        output_dir: the run's folder; each stage writes under ``output_dir / <stage name>``.
        results: each finished stage's returned figures and paths, by stage name.
    """

    output_dir: Path
    results: dict[str, dict[str, Any]] = field(default_factory=dict)

    def stage_dir(self, name: str) -> Path:
        """The folder of stage ``name`` (created)."""
        path = self.output_dir / name
        path.mkdir(parents=True, exist_ok=True)
        return path

    def save_summary(self) -> Path:
        """Writes ``summary.json`` with every stage's results."""
        path = self.output_dir / "summary.json"
        path.write_text(json.dumps(self.results, indent=2, default=str))
        return path


@dataclass(frozen=True)
class Stage:
    """A registered stage: its name, the name of its config field, and its function."""

    name: str
    order: int
    config_field: str
    fn: StageFn
    doc: str


_REGISTRY: dict[str, Stage] = {}


def stage(name: str, order: int, config_field: str | None = None) -> Callable[[StageFn], StageFn]:
    """Registers a stage function under ``name``; stages run by increasing ``order``."""

    def deco(fn: StageFn) -> StageFn:
        if name in _REGISTRY:
            raise ValueError(f"Stage {name!r} is registered twice.")
        doc = (fn.__doc__ or "").strip().splitlines()[0]
        _REGISTRY[name] = Stage(name, order, config_field or name, fn, doc)
        return fn

    return deco


def registered_stages() -> list[Stage]:
    """All stages, in run order."""
    from lerobot_scvla.pipeline import stages  # noqa: F401  (imports register the stages)

    return sorted(_REGISTRY.values(), key=lambda s: s.order)


def run_stages(cfg: Any, names: list[str], ctx: RunContext, log: Callable[[str], None] = print) -> RunContext:
    """Runs the named stages in registry order, each with its config field of ``cfg``.

    Raises:
        ValueError: for a stage name that is not registered.
    """
    known = {s.name: s for s in registered_stages()}
    unknown = [n for n in names if n not in known]
    if unknown:
        raise ValueError(f"Unknown stage(s) {unknown}; the stages are {list(known)}.")
    for st in registered_stages():
        if st.name not in names:
            continue
        log(f"== stage {st.name}: {st.doc}")
        start = time.time()
        result = st.fn(getattr(cfg, st.config_field), ctx)
        result["seconds"] = round(time.time() - start, 2)
        ctx.results[st.name] = result
        log(
            f"== stage {st.name} done in {result['seconds']:.1f} s: "
            + ", ".join(f"{k}={v}" for k, v in result.items() if k != "seconds")
        )
    ctx.save_summary()
    return ctx
