"""Markdown tables generated from results files, and the command that writes them into the docs.

A document marks a generated table with two comments; everything between them is rewritten::

    <!-- results-table: docs/results/demo.json -->
    | row | settings | success | ... |
    <!-- /results-table -->

A marker naming several files (``<!-- results-table: a.json b.json -->``) compares runs of the same rows on
the same scenes (another thread count, machine or commit): each row's success in each file, and how many
episodes came out differently from the first file's. Held-out cause files
(:mod:`lerobot_scvla.held_out_tables`) render as their confusion matrix, several of them as a row each.

``scvla-results-tables`` (or ``make tables``) rewrites every marked table of the README and ``docs/*.md`` from
its file; ``scvla-results-tables --check`` only reports the tables that differ (a test runs it), so a table
edited by hand or a results file changed without regenerating fails.
"""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence
from pathlib import Path

from lerobot_scvla.held_out_tables import is_held_out, render_cause_comparison, render_cause_confusion
from lerobot_scvla.results_file import ResultsFile, RunResult, paired_difference

MARKER = re.compile(
    r"(<!-- results-table: (?P<path>[^ >]+(?: [^ >]+)*) -->\n)(?P<body>.*?)(<!-- /results-table -->)", re.S
)
SETTING_ORDER = ("policy", "attempts", "data", "correction", "experts", "expert_selection", "note")


def _settings(run: RunResult) -> str:
    keys = [k for k in SETTING_ORDER if k in run.settings] + sorted(set(run.settings) - set(SETTING_ORDER))
    return ", ".join(
        f"{k}={run.settings[k]}" if k not in ("policy", "note") else str(run.settings[k]) for k in keys
    )


def _versus(run: RunResult, reference: RunResult | None) -> str:
    if reference is None or run is reference or not run.episodes or not reference.episodes:
        return "—"
    diff, lo, hi, _ = paired_difference(run, reference)
    return f"{diff:+.1%} [{lo:+.1%}, {hi:+.1%}]"


def _with_footer(lines: list[str], results: ResultsFile) -> str:
    """The table's lines, then the line saying which scenes, commit and command produced it."""
    scenes = results.scenes
    footer = (
        f"{scenes.get('episodes', '?')} episodes per row: {scenes.get('description', '')} "
        f"(commit `{results.commit[:12]}`, `{' '.join(results.command)}`, {results.created[:10]})."
    )
    return "\n".join([*lines, "", footer]) + "\n"


def render_table(results: ResultsFile) -> str:
    """A results file as a Markdown table: a row per run, with its paired difference to the reference."""
    reference = results.run(results.reference) if results.reference else None
    vs = f"vs {reference.name} (paired, 95 % CI)" if reference is not None else "vs reference"
    if results.scenes.get("columns") == "per_category":
        return _per_category_table(results, reference, vs)
    lines = [
        f"| row | settings | success | attempts / episode | expert calls / episode | {vs} |",
        "|---|---|---|---|---|---|",
    ]
    for run in results.runs:
        calls = "—" if run.expert_calls_per_episode is None else f"{run.expert_calls_per_episode:.2f}"
        cells = [run.name, _settings(run), f"{run.success:.1%}", f"{run.attempts_per_episode:.2f}", calls]
        lines.append("| " + " | ".join([*cells, _versus(run, reference)]) + " |")
    return _with_footer(lines, results)


def _per_category_table(results: ResultsFile, reference: RunResult | None, vs: str) -> str:
    """A row per run with its success per category (task) as columns (files whose scenes ask for it)."""
    categories = list(dict.fromkeys(c for run in results.runs for c in run.per_category))
    lines = [
        f"| row | settings | success | {' | '.join(categories)} | {vs} |",
        "|---|---|---|" + "---|" * len(categories) + "---|",
    ]
    for run in results.runs:
        per = [f"{run.per_category[c]:.0%}" if c in run.per_category else "—" for c in categories]
        cells = [run.name, _settings(run), f"{run.success:.1%}", *per, _versus(run, reference)]
        lines.append("| " + " | ".join(cells) + " |")
    return _with_footer(lines, results)


def _run_label(results: ResultsFile) -> str:
    threads = results.environment.get("torch_threads", "?")
    return f"`{results.commit[:7]}`, {threads} thread{'s' if threads != '1' else ''}, {results.created[:10]}"


def _outcomes(run: RunResult) -> dict[tuple[str, int], tuple[bool, int]]:
    return {(e.category, e.scene_index): (e.success, e.attempts) for e in run.episodes}


def render_runs_comparison(files: Sequence[ResultsFile]) -> str:
    """The same rows of several results files side by side: success, and episodes that differ from the first.

    Raises:
        ValueError: if the files do not evaluate the same scenes.
    """
    first = files[0]
    for other in files[1:]:
        if (other.scenes.get("categories"), other.scenes.get("episodes")) != (
            first.scenes.get("categories"),
            first.scenes.get("episodes"),
        ):
            raise ValueError(
                "The compared results files evaluate different scenes; compare files of one scene set."
            )
    names = list(dict.fromkeys(run.name for f in files for run in f.runs))
    labels = [_run_label(f) for f in files]
    head = " | ".join(labels) + "".join(f" | differs, {lab}" for lab in labels[1:])
    lines = [f"| row | {head} |", "|---|" + "---|" * (2 * len(files) - 1)]
    for name in names:
        runs = [next((r for r in f.runs if r.name == name), None) for f in files]
        cells = [f"{r.success:.1%}" if r is not None else "—" for r in runs]
        base = runs[0]
        for r in runs[1:]:
            if base is None or r is None or not base.episodes or not r.episodes:
                cells.append("—")
                continue
            a, b = _outcomes(base), _outcomes(r)
            moved = sum(a[k][0] != b.get(k, (None,))[0] for k in a)
            same = all(a[k] == b.get(k) for k in a)
            cells.append(
                "identical" if same else f"{moved} of {len(a)} episodes" if moved else "attempts only"
            )
        lines.append("| " + " | ".join([name, *cells]) + " |")
    scenes = first.scenes
    footer = (
        f"{scenes.get('episodes', '?')} episodes per row: {scenes.get('description', '')}. Commands: "
        + "; ".join(f"`{' '.join(f.command)}` ({f.environment.get('platform', '?')})" for f in files)
        + "."
    )
    return "\n".join([*lines, "", footer]) + "\n"


def _render_comparison(paths: Sequence[Path]) -> str:
    """Several results files in one table: held-out cause figures (a row per file) or evaluations' rows."""
    import json

    data = [json.loads(p.read_text()) for p in paths]
    if all(is_held_out(d) for d in data):
        return render_cause_comparison(data)
    return render_runs_comparison([ResultsFile.load(p) for p in paths])


def render_file(path: Path) -> str:
    """The table of one results file: evaluation rows, keyframe rows, a CPL comparison or a cause matrix."""
    import json

    from lerobot_scvla.cpl.compare import RESULTS_KIND as CPL_KIND
    from lerobot_scvla.cpl.compare import render_comparison_table
    from lerobot_scvla.robot.keyframe_eval import RESULTS_KIND, render_results_table

    data = json.loads(Path(path).read_text())
    if is_held_out(data):
        return render_cause_confusion(data)
    if data.get("kind") == RESULTS_KIND:
        return render_results_table(data)
    if data.get("kind") == CPL_KIND:
        return render_comparison_table(data)
    return render_table(ResultsFile.load(path))


def update_document(path: str | Path, root: str | Path | None = None) -> tuple[str, list[str]]:
    """``path``'s text with every marked table regenerated, and the tables (by file) that changed."""
    path = Path(path)
    root = Path(root) if root is not None else path.parent
    text = path.read_text()
    changed: list[str] = []

    def replace(m: re.Match[str]) -> str:
        paths = m.group("path").split()
        if len(paths) > 1:
            table = _render_comparison([root / p for p in paths])
        else:
            table = render_file(root / paths[0])
        if table != m.group("body"):
            changed.append(m.group("path"))
        return m.group(1) + table + m.group(4)

    return MARKER.sub(replace, text), changed


def documents(root: str | Path) -> list[Path]:
    """The documents that may hold generated tables: the README and ``docs/*.md``."""
    root = Path(root)
    return [p for p in [root / "README.md", *sorted((root / "docs").glob("*.md"))] if p.is_file()]


def main(argv: Sequence[str] | None = None) -> int:
    """``scvla-results-tables [--check] [--root DIR]``: regenerate (or check) the docs' result tables."""
    parser = argparse.ArgumentParser(prog="scvla-results-tables", description=__doc__.split("\n\n")[0])
    parser.add_argument("--root", default=".", help="the repository (README.md, docs/, docs/results/)")
    parser.add_argument("--check", action="store_true", help="only report tables that differ (exit 1)")
    args = parser.parse_args(argv)
    stale = []
    for doc in documents(args.root):
        text, changed = update_document(doc, args.root)
        for table in changed:
            stale.append(f"{doc}: the table from {table}")
        if changed and not args.check:
            doc.write_text(text)
    if args.check and stale:
        print(
            "Tables that differ from their results files (run scvla-results-tables):\n  " + "\n  ".join(stale)
        )
        return 1
    print(f"{len(stale)} table(s) {'differ' if args.check else 'regenerated'}.")
    return 0


__all__ = [
    "MARKER",
    "documents",
    "main",
    "render_file",
    "render_runs_comparison",
    "render_table",
    "update_document",
]
