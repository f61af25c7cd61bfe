"""The layout's rules, read from the source by an AST scan of every import (module docstring of
``ddxval.compare``): who may import whom, no import circles, no private names across modules, no
old top-level import names, no long functions."""

from __future__ import annotations

import ast
import functools
from collections.abc import Iterator
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = {"ddxval": "ddxval", "bgmodel": "bgmodel", "reference": "ddxval.reference",
           "mjcf": "ddxval.mjcf", "compare": "ddxval.compare"}  # fmt: skip
"""Product folder at the root -> its import name (pyproject's package-dir)."""
OTHER_CODE = ("tests", "benchmarks", "examples")
OLD_NAMES = ("compare", "reference", "mjcf")
"""Import names of before the layout: running from the root, ``import compare`` would still find
the folder and load a second copy of every module beside ``ddxval.compare``'s."""

CORE = "ddxval (core)"
PARTS = (
    "bgmodel", CORE, "ddxval.reference", "ddxval.mjcf", "ddxval.compare.simulators",
    "ddxval.compare.analysis", "ddxval.compare.inputs", "ddxval.compare.pipeline",
    "ddxval.compare.outputs", "ddxval.compare.sweeps", "ddxval.compare.cli",
)  # fmt: skip
ALLOWED: dict[str, set[str]] = {
    "bgmodel": set(),
    CORE: set(),
    "ddxval.reference": {CORE, "bgmodel"},
    "ddxval.mjcf": {CORE},
    "ddxval.compare.simulators": {CORE},  # the built-in ones load as entry points
    "ddxval.compare.analysis": {CORE, "ddxval.reference", "ddxval.mjcf"},
    "ddxval.compare.inputs": {CORE, "ddxval.compare.simulators", "ddxval.compare.analysis"},
    "ddxval.compare.pipeline": {CORE, "ddxval.compare.simulators", "ddxval.compare.analysis",
                                "ddxval.compare.inputs"},
    "ddxval.compare.outputs": {CORE, "ddxval.compare.simulators", "ddxval.compare.analysis",
                               "ddxval.compare.inputs", "ddxval.compare.pipeline"},
    "ddxval.compare.sweeps": {CORE, "ddxval.compare.simulators", "ddxval.compare.inputs",
                              "ddxval.compare.pipeline"},
    "ddxval.compare.cli": set(PARTS),
}  # fmt: skip
"""Each part of the product and the parts it may import (its own always): the table of
``ddxval.compare``'s docstring."""

MAX_FUNCTION_LINES = 60


def _module_name(path: Path) -> str:
    relative = path.relative_to(ROOT).with_suffix("")
    parts = list(relative.parts)
    if parts[0] in FOLDERS:
        parts[0:1] = FOLDERS[parts[0]].split(".")
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _files(folders: tuple[str, ...]) -> list[Path]:
    return sorted(p for folder in folders for p in (ROOT / folder).rglob("*.py")
                  if ".venv" not in p.parts and "build" not in p.parts)  # fmt: skip


PRODUCT = {_module_name(p): p for p in _files(tuple(FOLDERS))}


def _imports(path: Path) -> Iterator[tuple[int, str, tuple[str, ...]]]:
    """(line, module, names) of every import in the file, at any depth (absolute, resolved)."""
    package = _module_name(path)
    if path.name != "__init__.py":
        package = package.rpartition(".")[0]
    yield from _imports_in(path.read_text(encoding="utf-8"), package)


def _imports_in(source: str, package: str) -> Iterator[tuple[int, str, tuple[str, ...]]]:
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name, ()
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join([*base, *([module] if module else [])])
            yield node.lineno, module, tuple(alias.name for alias in node.names)


def _targets(module: str, names: tuple[str, ...]) -> list[str]:
    """The product modules an import loads: ``from package import module`` names a module."""
    found = [f"{module}.{name}" for name in names if f"{module}.{name}" in PRODUCT]
    if module in PRODUCT and len(found) < len(names):
        found.append(module)
    return found


def _part(module: str) -> str:
    if module.split(".")[0] == "bgmodel":
        return "bgmodel"
    for part in sorted(PARTS, key=len, reverse=True):
        if module == part or module.startswith(part + "."):
            return part
    if module in ("ddxval.compare", "ddxval.compare.__main__"):  # the command's entry point
        return "ddxval.compare.cli"
    return CORE


@functools.cache
def _graph() -> nx.DiGraph:
    graph = nx.DiGraph()
    for module, path in PRODUCT.items():
        graph.add_node(module)
        for line, imported, names in _imports(path):
            for target in _targets(imported, names):
                graph.add_edge(module, target, line=line)
    return graph


def test_the_scan_sees_the_whole_product() -> None:
    # A guard against a scan that finds nothing and so passes every rule below: the parts
    # named in the table each hold modules, and the known import edges are there.
    graph = _graph()
    assert {_part(m) for m in PRODUCT} == set(PARTS)
    assert graph.has_edge("ddxval.compare.pipeline.suite", "ddxval.compare.analysis.budget")
    assert any(_part(m) == "bgmodel" for m in graph.successors("ddxval.reference.robot"))


def test_every_import_follows_the_layer_rules() -> None:
    broken = []
    for source, target, data in _graph().edges(data=True):
        part, other = _part(source), _part(target)
        if other != part and other not in ALLOWED[part]:
            broken.append(f"{PRODUCT[source].relative_to(ROOT)}:{data['line']}: {part} "
                          f"imports {target} ({other})")  # fmt: skip
    assert not broken, "\n".join(broken)


def test_no_import_circles() -> None:
    graph = _graph()
    circles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    circles += [[m] for m in graph if graph.has_edge(m, m)]
    assert not circles, circles


@pytest.mark.parametrize("folder", [*FOLDERS, *OTHER_CODE])
def test_no_private_name_is_imported_from_another_module(folder: str) -> None:
    found = [f"{path.relative_to(ROOT)}:{line}: {module}.{name}"
             for path in _files((folder,)) for line, module, names in _imports(path)
             for name in names
             if name.startswith("_") and not name.startswith("__")
             and module.split(".")[0] in {"ddxval", "bgmodel", *OLD_NAMES}]  # fmt: skip
    assert not found, "\n".join(found)


@pytest.mark.parametrize("folder", [*FOLDERS, *OTHER_CODE])
def test_nothing_imports_the_old_top_level_names(folder: str) -> None:
    found = [f"{path.relative_to(ROOT)}:{line}: {module}"
             for path in _files((folder,)) for line, module, _ in _imports(path)
             if module.split(".")[0] in OLD_NAMES]  # fmt: skip
    assert not found, "\n".join(found)


def test_the_scan_sees_every_form_of_import() -> None:
    # Old names in each form, deferred inside a function, and a relative import resolved.
    source = ("import compare\nfrom reference.robot import x\n"
              "def f():\n    import mjcf.build as b\n    from .sibling import _y\n")  # fmt: skip
    found = sorted(_imports_in(source, "ddxval.compare.pipeline"))
    assert [(module, names) for _, module, names in found] == [
        ("compare", ()), ("reference.robot", ("x",)), ("mjcf.build", ()),
        ("ddxval.compare.pipeline.sibling", ("_y",)),
    ]


def test_no_product_function_is_over_the_limit() -> None:
    long = []
    for path in PRODUCT.values():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                lines = node.end_lineno - node.lineno + 1  # type: ignore[operator]
                where = f"{path.relative_to(ROOT).as_posix()}:{node.name}"
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"{where}: {lines} lines")
    assert not long, "\n".join(long)
