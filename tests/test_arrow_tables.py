"""A run's numbers as Arrow tables (``compare.pipeline.arrow_tables``): each row against the
records it was made from, with numbers chosen by hand (dyadic, so every sum is exact)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.compare.pipeline.arrow_tables import (
    BUDGETS_SCHEMA,
    METRICS_SCHEMA,
    STEPS_SCHEMA,
    budget_steps_table,
    budgets_table,
    metrics_table,
)
from ddxval.compare.pipeline.bundle import read_bundle, write_bundle
from ddxval.compare.pipeline.results import (
    Comparison,
    PairComparison,
    Run,
    ScenarioResult,
    SuiteResult,
)
from ddxval.explanation import ExplainedStep, Explanation
from ddxval.scenario import paper_scenario
from tests.conftest import circle_trajectory, synthetic_item, synthetic_suite

FINAL = "position_error_final_m"


def _result() -> SuiteResult:
    """Three simulators on one scenario: mujoco 0.0625 m from the reference, mujoco - drake
    0.0029296875 m, a two-step twin budget and a two-step explanation of drake's."""
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=1.0).replace(budget="check")
    path = circle_trajectory("reference", "turn")
    runs = {
        "reference": Run("reference", path, uncertainty={FINAL: 2.0**-20}),
        "mujoco": Run("mujoco", path, uncertainty={FINAL: 2.0**-9}),
        "drake": Run("drake", path, uncertainty={FINAL: 2.0**-10}),
    }
    comparisons = {
        "mujoco": Comparison("mujoco", {FINAL: 0.0625, "frechet_m": math.nan},
                             {"frechet_m": "not measured here"}),
        "drake": Comparison("drake", {FINAL: 0.0625}),
    }  # fmt: skip
    pairs = (PairComparison("mujoco", "drake", {FINAL: 0.0029296875}),)
    steps = (
        # Modelled (0.0375, 0.05) of the divergence (0.0375, 0.0625) leaves (0, 0.0125);
        # predicted off by (0.00234375, 0.003125), 3-4-5 times 0.00078125.
        BudgetStep("linear creep", (0.03984375, 0.053125), (0.0375, 0.05), (0.0, 0.0125),
                   0.0125, 0.0, 0.25),
        BudgetStep("MuJoCo dt -> 0", None, (0.0, 0.0125), (0.0, 0.0), 0.0, 0.0, 0.0),
    )  # fmt: skip
    budget = Budget("turn", "check", (0.0375, 0.0625), steps, 0.0, 2.0**-24, path)
    explanation = Explanation("drake", "by hand", (0.375, 0.0), (
        ExplainedStep("creep", "the contact's creep", (0.25, 0.0)),
        ExplainedStep("time step", "the solver's first-order error", (0.125, 0.0)),
    ), 2.0**-20, "nothing known")  # fmt: skip
    item = ScenarioResult(scenario, "reference", runs, comparisons, budget, pairs,
                          {"drake": explanation})  # fmt: skip
    return SuiteResult([item], ["reference", "mujoco", "drake"], "reference")


def test_metrics_table_rows_are_comparisons_then_pairs() -> None:
    rows = metrics_table(_result()).to_pylist()
    assert [(r["simulator"], r["against"], r["metric"]) for r in rows] == [
        ("mujoco", "reference", FINAL), ("mujoco", "reference", "frechet_m"),
        ("drake", "reference", FINAL), ("mujoco", "drake", FINAL),
    ]  # fmt: skip
    mujoco, frechet, drake, pair = rows
    # 0.0625 m against the larger uncertainty 2^-9 = 1.95 mm: 32x, above 10x -> model form.
    assert mujoco == {
        "scenario": "turn", "simulator": "mujoco", "against": "reference", "metric": FINAL,
        "value": 0.0625, "unit": "m", "simulator_uncertainty": 2.0**-9,
        "against_uncertainty": 2.0**-20, "verdict": "model form", "not_applicable": None,
    }  # fmt: skip
    # NaN becomes null; the reason is kept and decides the verdict.
    assert frechet["value"] is None and frechet["simulator_uncertainty"] is None
    assert frechet["verdict"] == "not applicable"
    assert frechet["not_applicable"] == "not measured here"
    # drake: 0.0625 / 2^-10 = 64x -> model form.
    assert drake["verdict"] == "model form"
    # mujoco - drake: 0.0029296875 m = 1.5 x 2^-9, the larger of their uncertainties: between
    # 1x and 10x -> unclear; each side's own uncertainty in its column.
    assert pair["simulator_uncertainty"] == 2.0**-9 and pair["against_uncertainty"] == 2.0**-10
    assert pair["verdict"] == "unclear"


def test_budgets_table_has_the_twin_budget_and_each_explanation() -> None:
    twin, drake = budgets_table(_result()).to_pylist()
    # The twin's: divergence |(0.0375, 0.0625)| = 0.0728869 m, residual 0 (the last step's
    # gap), tolerance max(1 um, 10 x 2^-24 m = 0.596 um) = 1 um.
    assert twin["simulator"] == "mujoco" and twin["role"] == "check"
    assert twin["divergence_m"] == pytest.approx(math.hypot(0.0375, 0.0625), rel=1e-15)
    assert twin["residual_m"] == 0.0 and twin["tolerance_m"] == 1e-6
    assert twin["closed"] is True and twin["steps"] == 2 and twin["open_because"] is None
    # drake's: 0.375 - 0.25 - 0.125 = 0 left; tolerance 10 x 2^-20 m = 9.54 um.
    assert drake["simulator"] == "drake" and drake["role"] == "check"
    assert drake["divergence_m"] == 0.375 and drake["residual_m"] == 0.0
    assert drake["tolerance_m"] == 10 * 2.0**-20 and drake["closed"] is True
    assert drake["open_because"] == "nothing known"


def test_budget_steps_table_shifts_and_gaps() -> None:
    creep, time_step, drake_creep, drake_step = budget_steps_table(_result()).to_pylist()
    # Shift (0.0375, 0.05): length 0.0625 (3-4-5); the prediction misses by
    # (0.00234375, 0.003125), length 0.00390625 = 6.25% of it.
    assert (creep["index"], creep["step"]) == (0, "linear creep")
    assert creep["shift_m"] == pytest.approx(0.0625, rel=1e-15)
    assert creep["predicted_shift_m"] == pytest.approx(math.hypot(0.03984375, 0.053125))
    assert creep["prediction_error"] == pytest.approx(0.0625, rel=1e-12)
    assert creep["remaining_m"] == 0.0125 and creep["remaining_along_m"] == 0.0125
    assert creep["heading_gap_rad"] == 0.25
    assert creep["cause"].startswith("MuJoCo's friction")
    # No closed form: no prediction and no miss (null, not NaN).
    assert time_step["predicted_shift_m"] is None and time_step["prediction_error"] is None
    # Drake's: the gap after each step is the divergence minus the shifts so far.
    assert [drake_creep["remaining_m"], drake_step["remaining_m"]] == [0.125, 0.0]
    assert drake_creep["shift_x_m"] == 0.25 and drake_step["shift_m"] == 0.125
    assert drake_step["predicted_shift_m"] is None and drake_step["remaining_along_m"] is None


def test_empty_run_gives_empty_tables_with_their_schemas() -> None:
    empty = SuiteResult([], ["reference", "mujoco"], "reference")
    for make, schema in ((metrics_table, METRICS_SCHEMA), (budgets_table, BUDGETS_SCHEMA),
                         (budget_steps_table, STEPS_SCHEMA)):  # fmt: skip
        table = make(empty)
        assert table.num_rows == 0 and table.schema == schema


def test_tables_of_a_bundle_read_back_equal_the_run_s(tmp_path: Path) -> None:
    run = synthetic_suite([synthetic_item("circle", 10.0, 15.0, 0.6, budget=True),
                           synthetic_item("straight", 10.0, 10.0, 0.6)])  # fmt: skip
    back = read_bundle(write_bundle(run, tmp_path / "bundle"))
    for make in (metrics_table, budgets_table, budget_steps_table):
        assert make(back).equals(make(run))
    # One row per metric of each scenario's one comparison (no pairs with two simulators).
    expected = sum(len(item.comparisons["mujoco"].metrics) for item in run.scenarios)
    assert metrics_table(back).num_rows == expected
    assert budgets_table(back).column("scenario").to_pylist() == ["circle"]


def test_to_pandas() -> None:
    frame = metrics_table(_result()).to_pandas()
    assert list(frame.columns) == METRICS_SCHEMA.names and len(frame) == 4
    assert frame.loc[frame["against"] == "drake", "verdict"].item() == "unclear"
