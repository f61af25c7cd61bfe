"""The check stage: what CI holds a run to, as ``Check`` records.

Three kinds, so that a report says which is which:

- ``run``: every simulator simulated every scenario (a failure is a result, and fails here);
- ``physics``: every scenario with ``budget = "check"`` has an error budget that closes
  (residual <= max(1 micrometre, 10 x the comparison's own uncertainty)), and every step of it
  larger than 0.1 mm was predicted, in closed form, within 5% (``ddxval.compare.analysis.budget``);
- ``regression``: the measured tolerance bands of ``compare/pipeline/tolerances.toml`` (or the files
  given), which catch any change in either direction but say nothing about being right.
"""

from __future__ import annotations

from collections.abc import Sequence

from ddxval.compare.analysis.budget import PREDICTION_TOLERANCE
from ddxval.compare.pipeline.results import (
    BUDGETS_INFO,
    BUDGETS_SKIPPED,
    Check,
    ScenarioResult,
    SuiteResult,
)
from ddxval.compare.pipeline.tolerances import Tolerances
from ddxval.compare.simulators import TWIN
from ddxval.explanation import CLOSURE_FACTOR, CLOSURE_FLOOR_M, MAX_UNCERTAINTY_M
from ddxval.simulator import Failure

KINDS = ("run", "physics", "regression")
CLOSURE_RULE = f"max({CLOSURE_FLOOR_M * 1e6:g} micrometre, {CLOSURE_FACTOR:g} x uncertainty)"
"""The closure rule as the checks' messages state it (the twin's budget and every explanation)."""


def run_checks(item: ScenarioResult) -> list[Check]:
    """One failed ``run`` check per simulator that could not simulate the scenario."""
    name = item.scenario.name
    return [Check(name, failure.simulator, "simulation", "run", False, str(failure))
            for failure in item.failures]  # fmt: skip


def physics_checks(item: ScenarioResult, budgets_skipped: bool = False) -> list[Check]:
    """The budget of a ``budget = "check"`` scenario closes, and its predictions hold (checks
    of the twin: the budget explains its divergence). A run that skipped the budgets
    (``budgets_skipped``) fails them, saying so."""
    name = item.scenario.name
    if item.scenario.budget != "check":
        return []
    budget = item.budget
    if budget is None:
        why = ("no budget: the run skipped the error budgets (ddxval run --no-budget)"
               if budgets_skipped else
               "no budget: a simulator or its converged estimate is missing")  # fmt: skip
        return [Check(name, TWIN, "budget closes", "physics", False, why),
                *explanation_checks(item)]  # fmt: skip
    checks = [
        Check(name, TWIN, "budget closes", "physics", budget.closed,
              f"residual {budget.residual_m * 1e6:.3g} micrometre "
              f"{'<=' if budget.closed else '>'} {budget.tolerance_m * 1e6:.3g} micrometre = "
              f"{CLOSURE_RULE}, uncertainty {budget.uncertainty_m * 1e6:.3g} micrometre")
    ]  # fmt: skip
    for step in budget.steps:
        if not step.prediction_checked:
            continue
        checks.append(
            Check(name, TWIN, f"prediction: {step.name}", "physics", step.prediction_holds,
                  f"predicted {step.predicted_m * 1000:.6g} mm, modelled "
                  f"{step.modelled_m * 1000:.6g} mm: off by {step.prediction_error:.2%} of the "
                  f"step (allowed {PREDICTION_TOLERANCE:.0%})")
        )  # fmt: skip
    return checks + explanation_checks(item)


def explanation_checks(item: ScenarioResult) -> list[Check]:
    """Each other simulator's own explanation of a ``budget = "check"`` scenario closes, by the
    same rule (``ddxval.explanation``); one whose ``explain`` failed fails. A simulator with
    no explanation of the scenario is not held to one."""
    name = item.scenario.name
    if item.scenario.budget != "check":
        return []
    checks = []
    for simulator, explained in item.explanations.items():
        if isinstance(explained, Failure):
            checks.append(Check(name, simulator, "budget closes", "physics", False,
                                f"no budget: {explained.message}"))  # fmt: skip
            continue
        relation = "<=" if explained.residual_m <= explained.tolerance_m else ">"
        ceiling = ""
        if explained.uncertainty_m > MAX_UNCERTAINTY_M:
            ceiling = f", above the {MAX_UNCERTAINTY_M * 1e6:g} micrometre a closure allows"
        checks.append(
            Check(name, simulator, "budget closes", "physics", explained.closed,
                  f"residual {explained.residual_m * 1e6:.3g} micrometre {relation} "
                  f"{explained.tolerance_m * 1e6:.3g} micrometre = {CLOSURE_RULE}, uncertainty "
                  f"{explained.uncertainty_m * 1e6:.3g} micrometre{ceiling} "
                  f"({explained.method})")
        )  # fmt: skip
    return checks


def regression_checks(item: ScenarioResult, tolerances: Sequence[Tolerances]) -> list[Check]:
    """The measured bands of each tolerance file on its simulator's comparison."""
    checks: list[Check] = []
    for bands in tolerances:
        comparison = item.comparisons.get(bands.simulator)
        if comparison is None or not bands.applies_to(item.scenario):
            continue
        checks += bands.check(item.scenario.name, comparison.metrics, comparison.not_applicable)
    return checks


def check(result: SuiteResult, tolerances: Sequence[Tolerances] = ()) -> list[Check]:
    """Every check of the run, scenario by scenario, in the order of ``KINDS``."""
    checks: list[Check] = []
    skipped = result.info.get(BUDGETS_INFO) == BUDGETS_SKIPPED
    for item in result.scenarios:
        checks += run_checks(item) + physics_checks(item, skipped)
        checks += regression_checks(item, tolerances)
    return checks


def coverage(result: SuiteResult) -> dict[str, dict[str, int]]:
    """For each simulator of the run, how many checks of each kind it was held to: every
    compared simulator (none at all: empty), and the reference if a check names it."""
    counts: dict[str, dict[str, int]] = {
        name: {} for name in result.simulators if name != result.reference
    }
    for item in result.checks:
        if item.simulator:
            by_kind = counts.setdefault(item.simulator, {})
            by_kind[item.kind] = by_kind.get(item.kind, 0) + 1
    order = [n for n in result.simulators if n in counts] + [n for n in counts
                                                             if n not in result.simulators]
    return {name: counts[name] for name in order}


def coverage_line(result: SuiteResult) -> str:
    """Which simulator was checked by what, e.g. "mujoco: 95 physics, 146 regression;
    unicycle: 0 checks"."""
    parts = []
    for name, by_kind in coverage(result).items():
        kinds = ", ".join(f"{by_kind[k]} {k}" for k in KINDS if by_kind.get(k))
        parts.append(f"{name}: {kinds or '0 checks'}")
    return "; ".join(parts)
