"""The results bundle: everything a run measured, written atomically and read back whole."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.pipeline import bundle
from ddxval.compare.pipeline.bundle import (
    read_bundle,
    read_trajectory,
    trajectory_bytes,
    write_bundle,
)
from ddxval.compare.pipeline.checks import check
from ddxval.compare.pipeline.results import BUNDLE_ID, Run
from ddxval.errors import ParameterError
from ddxval.simulator import Failure
from ddxval.trajectory import SERIES
from tests.conftest import circle_trajectory, synthetic_item, synthetic_suite


def _suite():  # a budget, a plain comparison, and a scenario whose twin failed
    failed = synthetic_item("broken", 10.0, 15.0, 0.6)
    failed = dataclasses.replace(
        failed,
        runs={**failed.runs, "mujoco": Run("mujoco", None, Failure("mujoco", "broken", 1.25,
                                                                   "mjWARN_BADQACC"))},
        comparisons={},
    )  # fmt: skip
    items = [synthetic_item("circle", 10.0, 15.0, 0.6, budget=True),
             synthetic_item("straight", 10.0, 10.0, 0.6), failed]  # fmt: skip
    result = synthetic_suite(items)
    return dataclasses.replace(result, checks=check(result))


def test_a_trajectory_survives_parquet() -> None:
    original = circle_trajectory("mujoco", "circle")
    original = dataclasses.replace(original, extras={"sink1_m": np.full_like(original.t, 2e-4)},
                                   info={"timestep_s": 0.001, "path": "rollout"})  # fmt: skip
    path_bytes = trajectory_bytes(original)
    assert path_bytes[:4] == b"PAR1"
    back = read_trajectory_from_bytes(path_bytes)
    for name in ("t", *SERIES):
        np.testing.assert_array_equal(
            back.series(name) if name != "t" else back.t,
            original.series(name) if name != "t" else original.t,
        )
    np.testing.assert_array_equal(back.extras["sink1_m"], original.extras["sink1_m"])
    assert back.info == original.info and back.simulator == "mujoco"


def read_trajectory_from_bytes(data: bytes):  # type: ignore[no-untyped-def]
    import tempfile

    with tempfile.NamedTemporaryFile(suffix=".parquet") as file:
        file.write(data)
        file.flush()
        return read_trajectory(Path(file.name))


def test_a_bundle_reads_back_what_was_written(tmp_path: Path) -> None:
    result = _suite()
    write_bundle(result, tmp_path / "bundle")
    back = read_bundle(tmp_path / "bundle")
    assert back.simulators == result.simulators and back.reference == result.reference
    # every bundle written gets an id of its own (the report and recording name it)
    assert back.info == {**result.info, BUNDLE_ID: back.info[BUNDLE_ID]}
    assert len(back.info[BUNDLE_ID]) == 16
    assert back.checks == result.checks
    for before, after in zip(result.scenarios, back.scenarios, strict=True):
        assert after.scenario == before.scenario
        assert after.failures == before.failures
        assert set(after.comparisons) == set(before.comparisons)
        for name, comparison in before.comparisons.items():
            assert after.comparisons[name].metrics == pytest.approx(comparison.metrics, nan_ok=True)
            assert after.comparisons[name].not_applicable == comparison.not_applicable
        for name, run in before.runs.items():
            assert after.runs[name].uncertainty == pytest.approx(run.uncertainty, nan_ok=True)
            if run.trajectory is not None:
                np.testing.assert_array_equal(after.runs[name].trajectory.x, run.trajectory.x)
        if before.budget is not None:
            assert after.budget.steps == before.budget.steps
            assert after.budget.residual_m == before.budget.residual_m
            assert after.budget.closed == before.budget.closed
            np.testing.assert_array_equal(after.budget.aligned.y, before.budget.aligned.y)


def test_results_json_has_the_budget_schema_and_nulls_for_non_finite(tmp_path: Path) -> None:
    result = _suite()
    item = result.scenarios[1]
    metrics = dict(item.comparisons["mujoco"].metrics, position_error_final_m=math.inf)
    comparison = dataclasses.replace(item.comparisons["mujoco"], metrics=metrics)
    result.scenarios[1] = dataclasses.replace(item, comparisons={"mujoco": comparison})
    write_bundle(result, tmp_path / "b")
    document = json.loads((tmp_path / "b" / "results.json").read_text())
    assert document["format"] == bundle.FORMAT
    circle, straight, broken = document["scenarios"]
    budget = circle["budget"]
    assert {"steps", "residual_m", "extrapolation_uncertainty_m", "closed"} <= set(budget)
    assert [s["name"] for s in budget["steps"]] == ["linear creep", "rolling radius",
                                                    "MuJoCo dt -> 0"]  # fmt: skip
    assert budget["steps"][2]["predicted_m"] is None  # no prediction: NaN is null
    entry = straight["comparisons"]["mujoco"]["metrics"]["position_error_final_m"]
    assert entry["value"] is None and entry["unit"] == "m"
    assert broken["runs"]["mujoco"] == {
        "status": "failed", "trajectory": None, "info": {}, "convergence": None,
        "uncertainty": {}, "failure": {"simulator": "mujoco", "scenario": "broken",
                                       "time_s": 1.25, "message": "mjWARN_BADQACC"}}  # fmt: skip
    assert broken["passed"] is False and document["passed"] is False


def test_a_crash_mid_write_keeps_the_previous_bundle(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = write_bundle(_suite(), tmp_path / "bundle")
    before = {p: p.read_bytes() for p in target.rglob("*") if p.is_file()}

    def crash(_trajectory: object) -> bytes:
        raise RuntimeError("disk full")

    monkeypatch.setattr(bundle, "trajectory_bytes", crash)
    with pytest.raises(RuntimeError, match="disk full"):
        write_bundle(_suite(), target)
    assert {p: p.read_bytes() for p in target.rglob("*") if p.is_file()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["bundle"]


def test_something_that_is_not_a_bundle_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="results bundle"):
        read_bundle(tmp_path)
    (tmp_path / "results.json").write_text('{"format": "something else"}')
    with pytest.raises(ParameterError, match="format"):
        read_bundle(tmp_path)
    (tmp_path / "results.json").write_bytes(b"\xff\xfe not json")
    with pytest.raises(ParameterError, match="unreadable"):
        read_bundle(tmp_path)
