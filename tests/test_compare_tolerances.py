"""Tolerance files: loading, validation messages, checking metrics against bands, coverage."""

from __future__ import annotations

import dataclasses
import math
import tomllib
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ddxval.compare.inputs.scenario_file import builtin_scenarios
from ddxval.compare.pipeline.measure import FLOOR, measured_tolerances
from ddxval.compare.pipeline.metrics import METRICS, Metric
from ddxval.compare.pipeline.tolerances import BUILTIN_TOLERANCES, Bound, load_tolerances
from ddxval.errors import ParameterError
from tests.conftest import synthetic_item, synthetic_suite

FILE = """
[paper_10_15.position_error_final_m]
min = 0.05
max = 0.12
why = "paper law vs near-rigid contact: a measured band"

[paper_10_15.frechet_m]
max = 0.2
why = "own bound replaces the default"

["*".frechet_m]
max = 0.01
why = "default for every scenario"

[coulomb_10_15.drift_per_path_length]
max = 0.005
why = "matched physics: under 0.5 % of the path length"
"""


def write(directory: Path, text: str) -> Path:
    path = directory / "tolerances.toml"
    path.write_text(text, encoding="utf-8")
    return path


def test_load_and_look_up_bounds(tmp_path: Path) -> None:
    tolerances = load_tolerances(write(tmp_path, FILE))
    assert tolerances.bound("paper_10_15", "position_error_final_m") == Bound(
        why="paper law vs near-rigid contact: a measured band", min=0.05, max=0.12
    )
    assert tolerances.bound("paper_10_15", "frechet_m").max == 0.2
    assert tolerances.bound("coulomb_10_15", "frechet_m").max == 0.01
    assert tolerances.bound("spin_in_place", "frechet_m").max == 0.01
    assert tolerances.bound("spin_in_place", "current_rms_A") is None


def failed(checks: list) -> list[str]:
    """The messages of the failed checks, each prefixed with its scenario."""
    assert all(c.kind == "regression" and c.simulator == "mujoco" for c in checks)
    return [f"{c.scenario}: {c.message}" for c in checks if not c.passed]


def test_check_inside_the_band_passes(tmp_path: Path) -> None:
    tolerances = load_tolerances(write(tmp_path, FILE))
    metrics = {"position_error_final_m": 0.08, "frechet_m": 0.15, "current_rms_A": 99.0}
    checks = tolerances.check("paper_10_15", metrics)
    assert [c.name for c in checks] == ["position_error_final_m", "frechet_m"]
    assert failed(checks) == []


def test_check_catches_both_directions(tmp_path: Path) -> None:
    path = write(tmp_path, FILE)
    tolerances = load_tolerances(path)
    too_big = failed(
        tolerances.check("paper_10_15", {"position_error_final_m": 0.13, "frechet_m": 0.1})
    )
    assert too_big == [
        f"paper_10_15: position_error_final_m = 0.13 > max 0.12 ({path}: "
        "paper law vs near-rigid contact: a measured band)"
    ]
    too_small = failed(
        tolerances.check("paper_10_15", {"position_error_final_m": 0.01, "frechet_m": 0})
    )
    assert len(too_small) == 1
    assert "position_error_final_m = 0.01 < min 0.05" in too_small[0]


def test_check_the_default_bound(tmp_path: Path) -> None:
    failures = failed(load_tolerances(write(tmp_path, FILE)).check("slalom", {"frechet_m": 0.02}))
    assert failures == [
        f"slalom: frechet_m = 0.02 > max 0.01 ({tmp_path / 'tolerances.toml'}: "
        "default for every scenario)"
    ]


def test_missing_or_non_finite_values_fail(tmp_path: Path) -> None:
    tolerances = load_tolerances(write(tmp_path, FILE))
    (missing,) = failed(tolerances.check("coulomb_10_15", {"frechet_m": 0.0}))
    assert missing.startswith("coulomb_10_15: drift_per_path_length is missing from the metrics")
    (nan,) = failed(
        tolerances.check("coulomb_10_15", {"frechet_m": 0.0, "drift_per_path_length": math.nan})
    )
    assert "drift_per_path_length = nan is not a finite number" in nan


def test_metrics_that_do_not_apply_are_not_checked(tmp_path: Path) -> None:
    # spin in place: drift per path length means nothing; its bound must not give a verdict
    tolerances = load_tolerances(write(tmp_path, FILE))
    metrics = {"frechet_m": 0.0, "drift_per_path_length": math.nan}
    checks = tolerances.check("coulomb_10_15", metrics, not_applicable={"drift_per_path_length"})
    assert [c.name for c in checks] == ["frechet_m"] and failed(checks) == []


def test_a_file_names_the_simulator_it_bounds(tmp_path: Path) -> None:
    assert load_tolerances(write(tmp_path, FILE)).simulator == "mujoco"
    other = load_tolerances(write(tmp_path, 'simulator = "kinematic"\n' + FILE))
    assert other.simulator == "kinematic"
    assert {c.simulator for c in other.check("paper_10_15", {})} == {"kinematic"}


def test_unbounded_lists_uncovered_metrics(tmp_path: Path) -> None:
    tolerances = load_tolerances(write(tmp_path, FILE))
    uncovered = tolerances.unbounded(["paper_10_15", "slalom"])
    assert uncovered["paper_10_15"] == [
        m for m in METRICS if m not in ("position_error_final_m", "frechet_m")
    ]
    assert uncovered["slalom"] == [m for m in METRICS if m != "frechet_m"]


def test_fully_covered_scenarios_are_not_listed(tmp_path: Path) -> None:
    text = "\n".join(f'["*".{metric}]\nmax = 1.0\nwhy = "all"\n' for metric in METRICS)
    assert load_tolerances(write(tmp_path, text)).unbounded(["slalom", "reversal"]) == {}


BAD = [
    # (tolerance file text, fragments the message must contain)
    ('[paper_10_15.frechet]\nmax = 1\nwhy = "x"', ["paper_10_15.frechet", "frechet_m, "]),
    ("[paper_10_15.frechet_m]\nmax = 1", ["paper_10_15.frechet_m.why = None", "non-empty"]),
    ('[paper_10_15.frechet_m]\nmax = 1\nwhy = "  "', ["paper_10_15.frechet_m.why", "non-empty"]),
    (
        '[paper_10_15.frechet_m]\nmax = 1\nwhy = "a\\nb"',
        ["frechet_m.why = 'a\\nb'", "one non-empty line"],
    ),
    ('[paper_10_15.frechet_m]\nwhy = "x"', ["paper_10_15.frechet_m", "at least one of min, max"]),
    (
        '[paper_10_15.frechet_m]\nmin = 2\nmax = 1\nwhy = "x"',
        ["paper_10_15.frechet_m.min = 2.0", "<= max = 1.0"],
    ),
    ('[paper_10_15.frechet_m]\nmax = "1"\nwhy = "x"', ["frechet_m.max = '1'", "a finite number"]),
    ('[paper_10_15.frechet_m]\nmax = nan\nwhy = "x"', ["frechet_m.max = nan", "a finite number"]),
    (
        '[paper_10_15.frechet_m]\nmax = 1\nwhy = "x"\nlimit = 3',
        ["paper_10_15.frechet_m.limit", "one of min, max, why"],
    ),
    ("[paper_10_15]\nfrechet_m = 1.0", ["paper_10_15.frechet_m = 1.0", "a table"]),
    ("frechet_m = 1.0", ["frechet_m = 1.0", "a table per scenario"]),
    ("[paper_10_15.frechet_m\nmax = 1", ["TOML syntax", "valid TOML"]),
]


@pytest.mark.parametrize(("text", "fragments"), BAD)
def test_invalid_files_name_file_field_and_allowed(
    tmp_path: Path, text: str, fragments: list[str]
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(ParameterError) as caught:
        load_tolerances(path)
    message = str(caught.value)
    assert message.startswith(f"{path}: ")
    for fragment in fragments:
        assert fragment in message


def test_unknown_scenario_names_are_caught_when_known_names_are_given(tmp_path: Path) -> None:
    path = write(tmp_path, '[paper_10_51.frechet_m]\nmax = 1\nwhy = "typo"')
    assert load_tolerances(path).bound("paper_10_51", "frechet_m") is not None
    with pytest.raises(ParameterError, match=r"paper_10_51 = .*'\*', 'paper_10_15', 'slalom'"):
        load_tolerances(path, scenario_names=["paper_10_15", "slalom"])


def test_the_default_section_is_always_allowed(tmp_path: Path) -> None:
    path = write(tmp_path, '["*".frechet_m]\nmax = 1\nwhy = "everywhere"')
    assert load_tolerances(path, scenario_names=["slalom"]).bound("slalom", "frechet_m").max == 1


limits = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(low=limits, high=limits, value=limits)
def test_band_check_agrees_with_the_inequality(low: float, high: float, value: float) -> None:
    """With min <= max, a value passes exactly when min <= value <= max."""
    low, high = sorted((low, high))
    bound = Bound(why="test", min=low, max=high)
    assert (bound.violation(value) is None) == (low <= value <= high)
    assert (Bound(why="test", max=high).violation(value) is None) == (value <= high)
    assert (Bound(why="test", min=low).violation(value) is None) == (value >= low)


def test_metrics_that_do_not_apply_are_not_uncovered(tmp_path: Path) -> None:
    # spin in place: drift per path length does not apply, so no band is missing for it
    tolerances = load_tolerances(write(tmp_path, FILE))
    uncovered = tolerances.unbounded(["slalom"], {"slalom": {"drift_per_path_length": "short"}})
    assert uncovered["slalom"] == [
        m for m in METRICS if m not in ("frechet_m", "drift_per_path_length")
    ]


def test_the_builtin_bands_cover_every_metric_of_every_builtin_scenario() -> None:
    # The shipped file is measured by `ddxval tolerances --measure`, which bands every metric
    # that applies; only a metric with an applicability rule (drift per path length of a spin
    # in place) may lack a band, so a run's "no band" note is never about a forgotten metric.
    tolerances = load_tolerances(BUILTIN_TOLERANCES)
    default_rule = Metric.__dataclass_fields__["not_applicable"].default
    ruled = {key for key, metric in METRICS.items() if metric.not_applicable is not default_rule}
    names = [scenario.name for scenario in builtin_scenarios()]
    uncovered = tolerances.unbounded(names)
    assert {name: [m for m in metrics if m not in ruled]
            for name, metrics in uncovered.items()} == {name: [] for name in uncovered}  # fmt: skip


def test_measured_bands_cover_every_metric_and_leave_round_off_unbanded() -> None:
    # Two synthetic circles (conftest), each metric's uncertainty set to 1e-3 of its value:
    # every metric that differs (value > MODEL_FORM_RATIO x noise) is model form and gets a
    # two-sided band around its value. A metric at round-off (5e-15, against an uncertainty of
    # 5e-18 the ratio alone would call model form) gets an upper bound only: a two-sided band at
    # 1e-15 would be a coin flip on another machine. Metrics equal in both runs (0) likewise.
    item = synthetic_item("circle", 10.0, 15.0, 0.6)
    comparison = item.comparisons["mujoco"]
    metrics = dict(comparison.metrics, final_heading_error_rad=5e-15)
    uncertainty = {key: 1e-3 * value for key, value in metrics.items()}
    runs = {name: dataclasses.replace(run, uncertainty=uncertainty)
            for name, run in item.runs.items()}  # fmt: skip
    item = dataclasses.replace(
        item, comparisons={"mujoco": dataclasses.replace(comparison, metrics=metrics)}, runs=runs
    )
    bands = tomllib.loads(measured_tolerances(synthetic_suite([item])))["circle"]
    applies = [key for key in METRICS if key not in comparison.not_applicable]
    assert sorted(key for key in bands if key != "content") == sorted(applies)
    for key in applies:
        band, value = bands[key], metrics[key]
        if value > FLOOR:
            assert band["min"] < value < band["max"], key
            assert "model form" in band["why"], key
        else:
            assert "min" not in band and band["max"] >= FLOOR, key
            assert "noise level, upper bound only" in band["why"], key
