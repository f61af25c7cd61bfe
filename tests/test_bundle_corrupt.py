"""Corrupt bundles: whatever is damaged in results.json or a trajectory
file, reading the bundle is one ParameterError naming the file and the field, and the
commands that read bundles exit 3 with one line, never a traceback."""

from __future__ import annotations

import copy
import dataclasses
import json
from collections.abc import Iterator
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from ddxval.compare.cli import EXIT_INPUT, main
from ddxval.compare.pipeline.bundle import RESULTS, read_bundle, write_bundle
from ddxval.compare.pipeline.checks import check
from ddxval.errors import ParameterError
from tests.conftest import synthetic_item, synthetic_suite


@pytest.fixture(scope="module")
def bundle(tmp_path_factory: pytest.TempPathFactory) -> Path:
    items = [synthetic_item("circle", 10.0, 15.0, 0.6, budget=True),
             synthetic_item("straight", 10.0, 10.0, 0.6)]  # fmt: skip
    result = synthetic_suite(items)
    result = dataclasses.replace(result, checks=check(result))
    return write_bundle(result, tmp_path_factory.mktemp("b") / "bundle")


def _paths(node: object, path: tuple = ()) -> Iterator[tuple]:
    """Every key and index path of a JSON document, tables and arrays included."""
    yield path
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _paths(value, (*path, i))


def _copy(bundle: Path, tmp_path: Path, edit) -> Path:  # type: ignore[no-untyped-def]
    import shutil

    target = tmp_path / "bad"
    shutil.rmtree(target, ignore_errors=True)
    shutil.copytree(bundle, target)
    edit(target)
    return target


def test_any_value_of_results_json_damaged_is_a_parameter_error_or_harmless(
    bundle: Path, tmp_path: Path
) -> None:
    document = json.loads((bundle / RESULTS).read_text())
    paths = [p for p in _paths(document) if p]
    # every path is tried deleted and with a value of another kind (a sample of them: each read
    # opens the trajectory files)
    sample = paths[:: max(1, len(paths) // 40)]
    refused = 0
    for path in sample:
        for mutation in ("delete", "retype"):
            broken = copy.deepcopy(document)
            parent = broken
            for key in path[:-1]:
                parent = parent[key]
            leaf = path[-1]
            if mutation == "delete":
                if isinstance(parent, list):
                    continue
                del parent[leaf]
            else:
                parent[leaf] = 7 if isinstance(parent[leaf], str) else "oops"
            (tmp_path / "b").mkdir(exist_ok=True)
            target = _copy(bundle, tmp_path, lambda d, doc=broken: (d / RESULTS).write_text(
                json.dumps(doc)))  # fmt: skip
            try:
                read_bundle(target)
            except ParameterError as error:
                refused += 1
                message = str(error)
                assert "\n" not in message and str(target) in message, (path, message)
    assert refused > len(sample) / 2


@pytest.mark.parametrize(
    ("edit", "fragments"),
    [
        (lambda doc: doc.pop("scenarios"), ["results.json", "scenarios = None", "an array"]),
        (lambda doc: doc.__setitem__("scenarios", [5]), ["scenarios[0] = 5", "a table"]),
        (lambda doc: doc["scenarios"][0]["comparisons"]["mujoco"]["metrics"]["frechet_m"]
         .__setitem__("value", "big"),
         ["scenarios[circle].comparisons.mujoco.metrics.frechet_m.value = 'big'", "a number"]),
        (lambda doc: doc["scenarios"][1]["runs"].__setitem__("mujoco", []),
         ["scenarios[straight].runs.mujoco", "a table"]),
    ],
)
@pytest.mark.parametrize("command", ["check", "report", "record", "tolerances"])
def test_the_commands_refuse_a_damaged_results_json_in_one_line(
    bundle: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], edit, fragments, command
) -> None:  # type: ignore[no-untyped-def]
    def damage(target: Path) -> None:
        document = json.loads((target / RESULTS).read_text())
        edit(document)
        (target / RESULTS).write_text(json.dumps(document))

    target = _copy(bundle, tmp_path, damage)
    argv = {"check": ["check", str(target), "--tolerances", "none"],
            "report": ["report", str(target), "--out", str(tmp_path / "r")],
            "record": ["record", str(target), "--out", str(tmp_path / "r.rrd")],
            "tolerances": ["tolerances", "--measure", str(target)]}[command]  # fmt: skip
    capsys.readouterr()
    assert main(argv) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    for fragment in fragments:
        assert fragment in err
    assert not (tmp_path / "r").exists() and not (tmp_path / "r.rrd").exists()


@pytest.mark.parametrize(
    ("edit", "fragments"),
    [
        (lambda table: table.drop(["x"]), ["column 'x' = 'missing'"]),
        (lambda table: table.replace_schema_metadata({}), ["metadata = None"]),
        (lambda table: table.replace_schema_metadata({"ddxval": '{"simulator": 3}'}),
         ["metadata.simulator = 3", "a string"]),
    ],
)
def test_a_damaged_trajectory_file_is_named_with_what_it_lacks(
    bundle: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], edit, fragments
) -> None:  # type: ignore[no-untyped-def]
    def damage(target: Path) -> None:
        path = target / "trajectories" / "straight" / "mujoco.parquet"
        pq.write_table(edit(pq.read_table(path)), path)

    target = _copy(bundle, tmp_path, damage)
    assert main(["check", str(target), "--tolerances", "none"]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "straight/mujoco.parquet" in err
    for fragment in fragments:
        assert fragment in err
    (target / "trajectories" / "straight" / "mujoco.parquet").write_bytes(b"garbage")
    with pytest.raises(ParameterError, match=r"straight/mujoco\.parquet"):
        read_bundle(target)
