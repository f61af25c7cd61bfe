"""A run's numbers as Arrow tables: one row per metric, per budget, per budget step.

For notebooks and data frames (``table.to_pandas()`` where pandas is installed), from a
``SuiteResult`` just computed (``suite.run_suite``) or read back (``bundle.read_bundle``):

- ``metrics_table``: every metric of every comparison, each simulator against the reference
  and every two others against each other, with both sides' numerical uncertainty and the
  verdict (``results.verdict``);
- ``budgets_table``: one row per error budget (the twin's) and per simulator's own
  explanation (``Simulator.explain``): divergence, residual, uncertainty, tolerance, closed;
- ``budget_steps_table``: their steps in order, each with its shift of the final-position gap
  and the gap left after it.

Lengths are in metres, angles in radians; a number that does not exist (no prediction, a
metric that does not apply) is null, not NaN.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import pyarrow as pa

from ddxval.compare.pipeline.results import ScenarioResult, SuiteResult, metric_unit, verdict
from ddxval.compare.simulators import TWIN
from ddxval.explanation import Explanation

METRICS_SCHEMA = pa.schema([
    ("scenario", pa.string()),
    ("simulator", pa.string()),
    ("against", pa.string()),
    ("metric", pa.string()),
    ("value", pa.float64()),
    ("unit", pa.string()),
    ("simulator_uncertainty", pa.float64()),
    ("against_uncertainty", pa.float64()),
    ("verdict", pa.string()),
    ("not_applicable", pa.string()),
])  # fmt: skip
"""``against`` is the reference for a comparison, the second simulator for a pair; each side's
uncertainty is its own numerical error of that metric; ``not_applicable`` says why a metric
means nothing for the scenario (null where it applies)."""

BUDGETS_SCHEMA = pa.schema([
    ("scenario", pa.string()),
    ("simulator", pa.string()),
    ("role", pa.string()),
    ("divergence_m", pa.float64()),
    ("residual_m", pa.float64()),
    ("uncertainty_m", pa.float64()),
    ("tolerance_m", pa.float64()),
    ("closed", pa.bool_()),
    ("steps", pa.int64()),
    ("open_because", pa.string()),
])  # fmt: skip
"""``simulator``: the one explained (the twin for the suite's budget); ``open_because``: an open
budget's largest remaining cause, or what an explanation says it leaves out (null if none)."""

STEPS_SCHEMA = pa.schema([
    ("scenario", pa.string()),
    ("simulator", pa.string()),
    ("index", pa.int64()),
    ("step", pa.string()),
    ("cause", pa.string()),
    ("shift_x_m", pa.float64()),
    ("shift_y_m", pa.float64()),
    ("shift_m", pa.float64()),
    ("predicted_shift_m", pa.float64()),
    ("prediction_error", pa.float64()),
    ("remaining_m", pa.float64()),
    ("remaining_along_m", pa.float64()),
    ("remaining_cross_m", pa.float64()),
    ("heading_gap_rad", pa.float64()),
])  # fmt: skip
"""One step: its (modelled) shift of the gap simulator - reference, final (x, y) and its
length; the closed-form prediction of that length and its relative miss (the twin's budget
only); the gap left after it, its length and, for the twin's budget, along and across MuJoCo's
final heading and the heading gap."""


def _number(value: float | None) -> float | None:
    """A float, or None for NaN and missing values (Arrow's null)."""
    return None if value is None or math.isnan(value) else float(value)


def _metric_rows(item: ScenarioResult) -> Iterator[dict[str, object]]:
    sides = [(name, item.reference, c.metrics, c.not_applicable)
             for name, c in item.comparisons.items()]  # fmt: skip
    sides += [(p.first, p.second, p.metrics, p.not_applicable) for p in item.pairs]
    for simulator, against, metrics, not_applicable in sides:
        for key, value in metrics.items():
            own, other = item.uncertainty(simulator, key), item.uncertainty(against, key)
            yield {
                "scenario": item.scenario.name,
                "simulator": simulator,
                "against": against,
                "metric": key,
                "value": _number(value),
                "unit": metric_unit(key),
                "simulator_uncertainty": _number(own),
                "against_uncertainty": _number(other),
                "verdict": verdict(value, [other, own], not_applicable.get(key)),
                "not_applicable": not_applicable.get(key),
            }


def metrics_table(result: SuiteResult) -> pa.Table:
    """Every metric of every comparison and pair (``METRICS_SCHEMA``), in run order."""
    rows = [row for item in result.scenarios for row in _metric_rows(item)]
    return pa.Table.from_pylist(rows, schema=METRICS_SCHEMA)


def _explanations(item: ScenarioResult) -> Iterator[tuple[str, Explanation]]:
    for simulator, explained in item.explanations.items():
        if isinstance(explained, Explanation):
            yield simulator, explained


def budgets_table(result: SuiteResult) -> pa.Table:
    """One row per budget and per simulator's own explanation (``BUDGETS_SCHEMA``)."""
    rows: list[dict[str, object]] = []
    for item in result.scenarios:
        budget = item.budget
        if budget is not None:
            rows.append({
                "scenario": item.scenario.name, "simulator": TWIN, "role": budget.role,
                "divergence_m": math.hypot(*budget.divergence_m),
                "residual_m": budget.residual_m, "uncertainty_m": budget.uncertainty_m,
                "tolerance_m": budget.tolerance_m, "closed": budget.closed,
                "steps": len(budget.steps), "open_because": budget.largest_open_cause or None,
            })  # fmt: skip
        for simulator, explained in _explanations(item):
            rows.append({
                "scenario": item.scenario.name, "simulator": simulator,
                "role": item.scenario.budget, "divergence_m": math.hypot(*explained.divergence_m),
                "residual_m": explained.residual_m, "uncertainty_m": explained.uncertainty_m,
                "tolerance_m": explained.tolerance_m, "closed": explained.closed,
                "steps": len(explained.steps), "open_because": explained.left_out or None,
            })  # fmt: skip
    return pa.Table.from_pylist(rows, schema=BUDGETS_SCHEMA)


def budget_steps_table(result: SuiteResult) -> pa.Table:
    """Every step of every budget and explanation, in order (``STEPS_SCHEMA``)."""
    rows: list[dict[str, object]] = []
    for item in result.scenarios:
        name = item.scenario.name
        if item.budget is not None:
            for index, step in enumerate(item.budget.steps):
                rows.append({
                    "scenario": name, "simulator": TWIN, "index": index, "step": step.name,
                    "cause": step.cause, "shift_x_m": step.modelled_shift_m[0],
                    "shift_y_m": step.modelled_shift_m[1], "shift_m": step.modelled_m,
                    "predicted_shift_m": _number(step.predicted_m),
                    "prediction_error": _number(step.prediction_error),
                    "remaining_m": step.remaining_norm_m,
                    "remaining_along_m": step.remaining_along_m,
                    "remaining_cross_m": step.remaining_cross_m,
                    "heading_gap_rad": step.heading_gap_rad,
                })  # fmt: skip
        for simulator, explained in _explanations(item):
            gap_x, gap_y = explained.divergence_m
            for index, step in enumerate(explained.steps):
                gap_x, gap_y = gap_x - step.shift_m[0], gap_y - step.shift_m[1]
                rows.append({
                    "scenario": name, "simulator": simulator, "index": index, "step": step.name,
                    "cause": step.cause, "shift_x_m": step.shift_m[0],
                    "shift_y_m": step.shift_m[1], "shift_m": step.shift_norm_m,
                    "remaining_m": math.hypot(gap_x, gap_y),
                })  # fmt: skip
    return pa.Table.from_pylist(rows, schema=STEPS_SCHEMA)
