"""The layering of docs/architecture.md, checked on the source: imports, private names, module sizes.

Every import counts: at module level, inside functions and under ``if TYPE_CHECKING:``.
"""

from __future__ import annotations

import ast
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("lerobot_scvla", "lerobot_policy_scvla", "dataset_builders")
MAX_LINES = 600
# Modules above both the library and the builders: the main job's stages run the builders.
MAY_IMPORT_BUILDERS = ("lerobot_scvla.pipeline",)


@dataclass
class ImportGraph:
    """Modules of some packages, the imports between them and the private names imported across them."""

    files: dict[str, Path]
    edges: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    private: list[tuple[str, str, str]] = field(default_factory=list)

    def folder(self, module: str) -> Path:
        return self.files[module].parent

    def resolve(self, name: str) -> str | None:
        """The module (or package) ``name`` lies in, if it is one of ours."""
        while name and name not in self.files:
            name = name.rpartition(".")[0]
        return name or None

    def cycles(self) -> list[list[str]]:
        """Strongly connected components of more than one module (Tarjan, iterative)."""
        index: dict[str, int] = {}
        low: dict[str, int] = {}
        stack: list[str] = []
        on_stack: set[str] = set()
        found: list[list[str]] = []
        counter = 0
        for root in sorted(self.files):
            if root in index:
                continue
            work = [(root, iter(sorted(self.edges[root])))]
            index[root] = low[root] = counter
            counter += 1
            stack.append(root)
            on_stack.add(root)
            while work:
                node, children = work[-1]
                child = next(children, None)
                if child is not None:
                    if child not in index:
                        index[child] = low[child] = counter
                        counter += 1
                        stack.append(child)
                        on_stack.add(child)
                        work.append((child, iter(sorted(self.edges[child]))))
                    elif child in on_stack:
                        low[node] = min(low[node], index[child])
                    continue
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[node])
                if low[node] == index[node]:
                    component = []
                    while True:
                        member = stack.pop()
                        on_stack.discard(member)
                        component.append(member)
                        if member == node:
                            break
                    if len(component) > 1:
                        found.append(sorted(component))
        return found


def build_graph(root: Path, packages: tuple[str, ...]) -> ImportGraph:
    files: dict[str, Path] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            files[".".join(parts)] = path
    graph = ImportGraph(files)
    for module, path in files.items():
        package = module if path.name == "__init__.py" else module.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.Import):
                targets = [(a.name, None) for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package.split(".")[: len(package.split(".")) - node.level + 1]
                    source = ".".join(base + ([node.module] if node.module else []))
                else:
                    source = node.module or ""
                targets = [(f"{source}.{a.name}" if f"{source}.{a.name}" in files else source, a.name)
                           for a in node.names]  # fmt: skip
            else:
                continue
            for name, imported in targets:
                target = graph.resolve(name)
                if target is None or target == module:
                    continue
                graph.edges[module].add(target)
                if imported and imported.startswith("_") and not imported.startswith("__"):
                    graph.private.append((module, target, imported))
    return graph


@pytest.fixture(scope="module")
def graph() -> ImportGraph:
    return build_graph(REPO, PACKAGES)


def test_no_import_cycle_between_folders(graph):
    crossing = [c for c in graph.cycles() if len({graph.folder(m) for m in c}) > 1]
    assert not crossing, "import cycles across folders (see docs/architecture.md):\n" + "\n".join(
        " -> ".join(c) for c in crossing
    )


def test_library_never_imports_the_builders(graph):
    bad = sorted(
        (m, t)
        for m, targets in graph.edges.items()
        for t in targets
        if m.startswith("lerobot_scvla")
        and t.startswith("dataset_builders")
        and not m.startswith(MAY_IMPORT_BUILDERS)
    )
    assert not bad, f"library modules importing dataset_builders: {bad}"


def test_no_private_name_imported_from_another_module(graph):
    assert not graph.private, f"(importer, module, private name): {graph.private}"


def test_no_module_is_too_long(graph):
    long = {m: n for m, p in graph.files.items() if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert not long, f"modules over {MAX_LINES} lines: {long}"


def test_the_checks_find_what_they_look_for(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "a").mkdir(parents=True)
    (pkg / "b").mkdir()
    for init in (pkg, pkg / "a", pkg / "b"):
        (init / "__init__.py").write_text("")
    (pkg / "a" / "one.py").write_text("def f():\n    from pkg.b.two import g\n")
    (pkg / "b" / "two.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg.a.one import f\n"
        "from pkg.a import one\nfrom .three import _hidden\n"
    )
    (pkg / "b" / "three.py").write_text("_hidden = 1\n")
    found = build_graph(tmp_path, ("pkg",))
    cycles = found.cycles()
    assert cycles == [["pkg.a.one", "pkg.b.two"]]
    assert len({found.folder(m) for m in cycles[0]}) == 2
    assert found.private == [("pkg.b.two", "pkg.b.three", "_hidden")]
