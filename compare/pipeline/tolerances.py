"""Tolerance files: per scenario and metric, the band a divergence must stay in, and why.

These are regression checks: bands measured around a run (``ddxval tolerances --measure``
writes them from a results bundle), so that CI notices any change, in either direction. The
physics checks, which follow from first principles, are the error budgets' (``checks``).

A tolerance file is TOML with one table per (scenario, metric)::

    simulator = "mujoco"   # optional: the simulator whose divergence from the reference it bounds

    [paper_10_15.position_error_final_m]
    min = 0.05      # optional lower limit: a divergence that shrinks is a regression too
    max = 0.12      # optional upper limit (at least one of min, max)
    why = "paper law vs MuJoCo's near-rigid contact: transient slip; band measured 2026-12-13"

    ["*".frechet_m]  # "*" (quoted): the default for every scenario without its own entry
    max = 0.05
    why = "..."

    [paper_10_15]
    content = "3f1c0a9e5b7d2468"   # optional: the content hash of the scenario measured

Metric names are the keys of ``metrics.METRICS``; values are in their units. A
scenario's own entry for a metric replaces the ``"*"`` entry for that metric. ``why`` is
required: one line on where the numbers come from (e.g. the measured numerical uncertainty).
``content`` (``scenario_file.scenario_content``, written by ``--measure``) ties a
scenario's bands to what was measured: a scenario of that name with other content (a user's
file reusing a built-in name) gets none of them (``Tolerances.applies_to``).
"""

from __future__ import annotations

import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from ddxval.compare.inputs.reading import display_path, read_toml
from ddxval.compare.inputs.scenario_file import scenario_content
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.results import Check
from ddxval.compare.simulators import TWIN
from ddxval.errors import ParameterError
from ddxval.scenario import Scenario

BUILTIN_TOLERANCES = Path(__file__).with_name("tolerances.toml")
"""The regression bands of the built-in suite (made by ``ddxval tolerances --measure``)."""

DEFAULT = "*"
"""The pseudo-scenario whose bounds apply to every scenario without its own."""

BOUND_KEYS = ("min", "max", "why")
CONTENT = "content"
"""The key, in a scenario's table, of the content hash of the scenario it was measured on."""


@dataclass(frozen=True)
class Bound:
    """The allowed band min <= value <= max of one metric; ``None`` leaves that side open."""

    why: str
    min: float | None = None
    max: float | None = None

    def violation(self, value: float) -> str | None:
        """Why ``value`` is outside the band, or ``None`` if it is inside."""
        if not math.isfinite(value):
            return "is not a finite number"
        if self.min is not None and value < self.min:
            return f"< min {self.min:.6g}"
        if self.max is not None and value > self.max:
            return f"> max {self.max:.6g}"
        return None


@dataclass(frozen=True)
class Tolerances:
    """Bounds by scenario name (or ``"*"``) and metric name, read from ``source``, on the
    divergence of ``simulator`` from the reference."""

    source: str
    bounds: Mapping[str, Mapping[str, Bound]]
    simulator: str = TWIN
    contents: Mapping[str, str] = field(default_factory=dict)

    def applies_to(self, scenario: Scenario) -> bool:
        """Whether this file's own bands for ``scenario``'s name were measured on it: yes
        unless the file records another content hash for that name."""
        recorded = self.contents.get(scenario.name)
        return recorded is None or recorded == scenario_content(scenario)

    def bound(self, scenario_name: str, metric: str) -> Bound | None:
        """The bound that applies: the scenario's own, else the ``"*"`` default, else ``None``."""
        own = self.bounds.get(scenario_name, {})
        return own.get(metric, self.bounds.get(DEFAULT, {}).get(metric))

    def check(
        self,
        scenario_name: str,
        metrics: Mapping[str, float],
        not_applicable: Collection[str] = (),
    ) -> list[Check]:
        """One regression check per bounded metric of the scenario (metrics that do not apply
        to it are not checked). A bounded metric missing from ``metrics``, or not finite, fails.
        """
        checks: list[Check] = []
        for metric in METRICS:
            bound = self.bound(scenario_name, metric)
            if bound is None or metric in not_applicable:
                continue
            if metric in metrics:
                value = metrics[metric]
                reason = bound.violation(value)
                problem = f"= {value:.6g}" + (f" {reason}" if reason else " within its band")
            else:
                reason = "missing"
                problem = "is missing from the metrics"
            checks.append(
                Check(
                    scenario_name,
                    self.simulator,
                    metric,
                    "regression",
                    reason is None,
                    f"{metric} {problem} ({self.source}: {bound.why})",
                )
            )
        return checks

    def unbounded(
        self,
        scenario_names: Collection[str],
        not_applicable: Mapping[str, Collection[str]] | None = None,
    ) -> dict[str, list[str]]:
        """For each scenario with a metric that no bound covers, those metrics, in METRICS order
        (leaving out a scenario's metrics that do not apply to it, ``not_applicable``)."""
        skip = not_applicable or {}
        missing = {
            name: [metric for metric in METRICS
                   if self.bound(name, metric) is None and metric not in skip.get(name, ())]
            for name in scenario_names
        }  # fmt: skip
        return {name: metrics for name, metrics in missing.items() if metrics}


def _number(where: str, field: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(field, value, "a finite number", where)
    return float(value)


def _bound(where: str, field: str, table: object) -> Bound:
    if not isinstance(table, dict):
        raise ParameterError(field, table, "a table with keys " + ", ".join(BOUND_KEYS), where)
    for key, value in table.items():
        if key not in BOUND_KEYS:
            raise ParameterError(f"{field}.{key}", value, "one of " + ", ".join(BOUND_KEYS), where)
    why = table.get("why")
    if not isinstance(why, str) or not why.strip() or "\n" in why.strip():
        allowed = "one non-empty line: where the numbers come from (required)"
        raise ParameterError(f"{field}.why", why, allowed, where)
    if "min" not in table and "max" not in table:
        raise ParameterError(field, table, "at least one of min, max", where)
    low = _number(where, f"{field}.min", table["min"]) if "min" in table else None
    high = _number(where, f"{field}.max", table["max"]) if "max" in table else None
    if low is not None and high is not None and low > high:
        raise ParameterError(f"{field}.min", low, f"<= max = {high}", where)
    return Bound(why=why.strip(), min=low, max=high)


def load_tolerances(path: str | Path, scenario_names: Collection[str] | None = None) -> Tolerances:
    """Read and validate a tolerance file.

    Args:
        path: the TOML file.
        scenario_names: if given, the scenarios the file may name (besides ``"*"``), so that a
            misspelt scenario name is an error rather than a bound that is never checked.

    Raises:
        ParameterError: naming the file and the field, for invalid TOML, an unknown scenario or
            metric (the known ones are listed), a missing ``why``, a non-numeric limit, a bound
            with neither limit, or min > max.
    """
    path = Path(path)
    where = str(path)
    document = read_toml(path, "tolerance")
    bounds: dict[str, dict[str, Bound]] = {}
    contents: dict[str, str] = {}
    simulator = document.pop("simulator", TWIN)
    if not isinstance(simulator, str):
        raise ParameterError("simulator", simulator, "a simulator's name", where)
    for scenario_name, metrics in document.items():
        if scenario_names is not None and scenario_name not in {DEFAULT, *scenario_names}:
            allowed = "one of " + ", ".join(map(repr, [DEFAULT, *scenario_names]))
            raise ParameterError(scenario_name, metrics, allowed, where)
        if not isinstance(metrics, dict):
            allowed = 'a table per scenario (or "*") of metric bounds, e.g. [paper_10_15.frechet_m]'
            raise ParameterError(scenario_name, metrics, allowed, where)
        for metric, table in metrics.items():
            field = f"{scenario_name}.{metric}"
            if metric == CONTENT:
                if not isinstance(table, str) or not table:
                    allowed = "the scenario's content hash (ddxval tolerances --measure writes it)"
                    raise ParameterError(field, table, allowed, where)
                contents[scenario_name] = table
                continue
            if metric not in METRICS:
                raise ParameterError(
                    field, table, "one of the metrics " + ", ".join(METRICS), where
                )
            bounds.setdefault(scenario_name, {})[metric] = _bound(where, field, table)
    return Tolerances(source=display_path(path), bounds=bounds, simulator=simulator,
                      contents=contents)  # fmt: skip
