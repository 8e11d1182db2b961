"""The stage interface and registry of the main job.

A stage is a function ``run(cfg, ctx) -> dict`` registered with :func:`stage` under a name and an order
number (the main job runs stages by increasing order: 10 doctor, 20 render, 30 oracle, 40 build,
45 experts, 47 relabel, 50 train, 60 evaluate, 65 cpl, 70 visualize). Later work adds a stage module (and its
config field on :class:`~lerobot_scvla.pipeline.main.DemoConfig`) instead of editing a long script. Stages
pass results on through :class:`RunContext` (paths of what they made, figures they measured). A stage may
register a ``headline`` (its key figures in a few words) for the line that says it is done; the default
lists the short scalar results.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

StageFn = Callable[[Any, "RunContext"], dict[str, Any]]
HeadlineFn = Callable[[dict[str, Any], "RunContext"], str]
HEADLINE_MAX = 110
"""The longest stage-done line's figures (longer ones are cut)."""


@dataclass
class RunContext:
    """What the stages of one run share.

    Attributes:
        output_dir: the run's folder; each stage writes under ``output_dir / <stage name>``.
        assets: where every stage's scenes come from: ``procedural`` or a folder of PartNet-Mobility objects.
        results: each finished stage's returned figures and paths, by stage name.
    """

    output_dir: Path
    assets: str = "procedural"
    results: dict[str, dict[str, Any]] = field(default_factory=dict)

    def stage_dir(self, name: str) -> Path:
        """The folder of stage ``name`` (created)."""
        path = self.output_dir / name
        path.mkdir(parents=True, exist_ok=True)
        return path

    def load_earlier_results(self, skip: list[str]) -> list[str]:
        """Reads the results of an earlier run's stages from ``summary.json``, except the stages in ``skip``.

        A run of some stages (``--stages='[evaluate]'``) then uses the earlier run's build, train and experts
        (their datasets and checkpoints) instead of failing for want of them. Returns the stages read.
        """
        path = self.output_dir / "summary.json"
        if not path.is_file():
            return []
        try:
            earlier = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(
                f"{path} is not readable JSON ({exc}); delete it or pick another --output_dir."
            ) from None
        loaded = [name for name in earlier if name not in skip and isinstance(earlier[name], dict)]
        for name in loaded:
            self.results[name] = earlier[name]
        return loaded

    def save_summary(self) -> Path:
        """Writes ``summary.json`` with every stage's results."""
        path = self.output_dir / "summary.json"
        path.write_text(json.dumps(self.results, indent=2, default=str))
        return path


@dataclass(frozen=True)
class Stage:
    """A registered stage: its name, the name of its config field, its function and its headline."""

    name: str
    order: int
    config_field: str
    fn: StageFn
    doc: str
    headline: HeadlineFn | None = None


_REGISTRY: dict[str, Stage] = {}


def stage(
    name: str, order: int, config_field: str | None = None, headline: HeadlineFn | None = None
) -> Callable[[StageFn], StageFn]:
    """Registers a stage function under ``name``; stages run by increasing ``order``.

    Args:
        name: the stage's name (``--stages``, its folder, its key in ``summary.json``).
        order: its place in the run.
        config_field: its config's field of the main job's config (default: ``name``).
        headline: ``(result, ctx) -> str``, its key figures for the stage-done line (default:
            :func:`default_headline`).
    """

    def deco(fn: StageFn) -> StageFn:
        if name in _REGISTRY:
            raise ValueError(f"Stage {name!r} is registered twice.")
        doc = (fn.__doc__ or "").strip().splitlines()[0]
        _REGISTRY[name] = Stage(name, order, config_field or name, fn, doc, headline)
        return fn

    return deco


def unregister(name: str) -> None:
    """Removes stage ``name`` from the registry (tests register and remove their own stages)."""
    _REGISTRY.pop(name, None)


def _cut(text: str, limit: int = HEADLINE_MAX) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def default_headline(result: dict[str, Any], ctx: RunContext | None = None) -> str:
    """The short scalar results (numbers, flags, short strings) as ``key=value``, cut to one line."""
    parts = []
    for key, value in result.items():
        if key == "seconds":
            continue
        if isinstance(value, float):
            parts.append(f"{key}={value:.4g}")
        elif isinstance(value, bool | int) or (isinstance(value, str) and len(value) <= 40):
            parts.append(f"{key}={value}")
    return _cut(", ".join(parts))


def relative(path: str | Path, ctx: RunContext) -> str:
    """``path`` relative to the run's folder when it is inside it (shorter console lines)."""
    try:
        return str(Path(path).resolve().relative_to(ctx.output_dir.resolve()))
    except ValueError:
        return str(path)


def registered_stages() -> list[Stage]:
    """The stages registered so far, in run order.

    The registry imports no stage: importing :mod:`lerobot_scvla.pipeline.stages` (as the main job does)
    registers the main job's stages, so that stages depend on this module and never the reverse.
    """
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
        try:
            result = st.fn(getattr(cfg, st.config_field), ctx)
        except BaseException:
            log(f"== stage {st.name} failed after {time.time() - start:.1f} s")
            raise
        result["seconds"] = round(time.time() - start, 2)
        ctx.results[st.name] = result
        try:
            headline = _cut((st.headline or default_headline)(result, ctx))
        except Exception:  # a headline is a courtesy: never lose a finished stage over one
            headline = default_headline(result, ctx)
        log(f"== stage {st.name} done in {result['seconds']:.1f} s" + (f": {headline}" if headline else ""))
    ctx.save_summary()
    return ctx
