"""How the Drake twin is installed and refused: runs on every Python, with or without pydrake."""

from __future__ import annotations

import ast
import importlib
import sys
import tomllib
from pathlib import Path

import pytest

PYPROJECT = Path(__file__).resolve().parents[1] / "pyproject.toml"


def test_the_drake_extra_carries_a_python_marker() -> None:
    # Drake and numba (which compiles the replica of its SAP step), both for Python >= 3.12
    # only, so that the extra installs nothing on 3.11.
    project = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"]
    drake, numba = project["optional-dependencies"]["drake"]
    assert drake.replace(" ", "") == "drake>=1.58;python_version>='3.12'"
    assert numba.replace(" ", "") == "numba>=0.61;python_version>='3.12'"


def test_drake_is_loaded_on_request_not_declared_for_every_run() -> None:
    # Declared as an entry point of ddxval, Drake would join every run where it is installed
    # (about 30 s a scenario) and warn in every run on Python 3.11: it is loaded by name instead.
    project = tomllib.loads(PYPROJECT.read_text(encoding="utf-8"))["project"]
    assert "drake" not in project["entry-points"]["ddxval.simulators"]


@pytest.mark.skipif(sys.version_info >= (3, 12), reason="the refusal is for Python < 3.12")
def test_python_3_11_is_refused_in_one_line() -> None:
    with pytest.raises(ImportError) as refused:
        importlib.import_module("ddxval_drake")
    message = str(refused.value)
    assert message.startswith("Drake needs Python >= 3.12; this is Python 3.")
    assert "\n" not in message
    assert "ddxval_drake" not in sys.modules


@pytest.mark.skipif(sys.version_info < (3, 12), reason="Drake needs Python >= 3.12")
def test_the_suite_loads_the_drake_simulator_by_its_spec() -> None:
    pytest.importorskip("pydrake", reason="pydrake is not installed: pip install -e '.[drake]'")
    from ddxval.compare import simulators

    simulator = simulators.load("ddxval_drake:SIMULATOR")
    assert (simulator.name, simulator.label) == ("drake", "Drake twin")
    assert simulators.registered()["drake"] is simulator
    assert simulator.options_type().time_step_s == 0.001


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
    return names


def test_the_plugin_imports_only_the_core_and_nothing_imports_the_plugin() -> None:
    root = PYPROJECT.parent
    for path in sorted((root / "ddxval_drake").glob("*.py")):
        for name in _imported_modules(path):
            if name.startswith("ddxval."):
                assert name.split(".")[1] not in ("compare", "reference", "mjcf"), (path, name)
    for folder in ("ddxval", "bgmodel", "reference", "mjcf", "compare"):
        for path in sorted((root / folder).rglob("*.py")):
            assert not any(n.startswith("ddxval_drake") for n in _imported_modules(path)), path
