"""The typed records of a comparison run: per simulator, per scenario, per check.

One ``SuiteResult`` holds a ``ScenarioResult`` per scenario; each has one ``Run`` per simulator
(its trajectory or its failure, its converged estimate and its own numerical uncertainty), one
``Comparison`` per simulator other than the reference, one ``PairComparison`` per pair of those
(with three or more simulators: whether the others agree with each other where they differ
from the reference), and the scenario's error budget if it asked for one, with the other
simulators' own explanations of their divergence (``ddxval.explanation``). ``Check`` records
are added by the check stage (``checks``). A scenario whose results came from the result cache
says so (``ScenarioResult.reused``: which run computed them, and when). Everything here is plain
data: ``bundle`` writes it to disk and reads it back.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ddxval.compare.analysis.budget import Budget
from ddxval.compare.pipeline.metrics import METRICS, common_grid
from ddxval.compare.simulators import TWIN
from ddxval.explanation import Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure
from ddxval.trajectory import Array, Trajectory

BUNDLE_ID = "bundle id"
"""The key, in ``SuiteResult.info``, of the id of the bundle it was written to or read from:
random, one per bundle written (``compare.bundle.with_bundle_id``); the report shows it and the
recording stores it, so that each says which bundle it was made from."""

MODEL_FORM_RATIO = 10.0
"""A divergence above this many times the larger numerical uncertainty is called model form."""

VERDICT_RULE = (
    f"model form: divergence > {MODEL_FORM_RATIO:g} x the larger numerical uncertainty; "
    "numerical noise: divergence <= the larger uncertainty; unclear: in between; "
    "not applicable: the metric means nothing for this scenario (reason given)"
)


@dataclass(frozen=True)
class Run:
    """One simulator on one scenario.

    Attributes:
        simulator: its name.
        trajectory: what it produced, or None if it failed.
        failure: why it failed, or None.
        convergence: its estimate of the exact solution of its own equations (None if not
            measured, a ``Failure`` if that run failed).
        uncertainty: every metric between ``trajectory`` and the converged estimate: this
            simulator's own numerical error, in the units of the metrics.
    """

    simulator: str
    trajectory: Trajectory | None
    failure: Failure | None = None
    convergence: Convergence | Failure | None = None
    uncertainty: Mapping[str, float] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.trajectory is not None


@dataclass(frozen=True)
class Comparison:
    """One simulator against the reference on one scenario.

    Attributes:
        simulator: the compared simulator's name.
        metrics: every metric of ``metrics.METRICS`` (NaN where it does not apply).
        not_applicable: metric key -> why it means nothing here.
    """

    simulator: str
    metrics: Mapping[str, float]
    not_applicable: Mapping[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class PairComparison:
    """Two simulators compared with each other on one scenario, neither being the reference.

    Attributes:
        first, second: their names, in the run's order of simulators (``first``'s samples are
            the common grid, ``metrics.common_grid``).
        metrics: every metric of ``metrics.METRICS`` between the two (NaN where it does not
            apply), as ``Comparison.metrics`` has them against the reference.
        not_applicable: metric key -> why it means nothing here.
    """

    first: str
    second: str
    metrics: Mapping[str, float]
    not_applicable: Mapping[str, str] = field(default_factory=dict)

    @property
    def key(self) -> str:
        """``pair.<first>.<second>``: its name in sweep rows and tables."""
        return pair_key(self.first, self.second)


def pair_key(first: str, second: str) -> str:
    """The name of the pair (``first``, ``second``) in sweep rows: ``pair.<first>.<second>``."""
    return f"pair.{first}.{second}"


def simulator_pairs(compared: Sequence[str]) -> list[tuple[str, str]]:
    """Every pair of the compared simulators (the reference left out), in their order."""
    return list(itertools.combinations(compared, 2))


@dataclass(frozen=True)
class Check:
    """One check of a result: a physics requirement or a measured regression band.

    Attributes:
        scenario: the scenario's name.
        simulator: the compared simulator ("" for checks of the whole scenario).
        name: what was checked (a metric key, or e.g. "budget closes").
        kind: ``physics`` (follows from first principles) or ``regression`` (a measured band).
        passed: whether it holds.
        message: one line: the value, the bound and where the bound comes from.
    """

    scenario: str
    simulator: str
    name: str
    kind: str
    passed: bool
    message: str


@dataclass(frozen=True)
class Reuse:
    """Where a scenario's results came from when this run did not compute them: an entry of
    the result cache (``ddxval.compare.pipeline.cache``).

    Attributes:
        computed_by: the run that computed them, e.g. "ddxval run, bundle 0123456789abcdef"
            or "ddxval sweep voltage_friction".
        computed_at: when it stored them (local time, as the run info's date).
    """

    computed_by: str
    computed_at: str

    def __str__(self) -> str:
        return f"from the result cache, computed by {self.computed_by} at {self.computed_at}"


@dataclass(frozen=True)
class ScenarioResult:
    """Everything measured on one scenario."""

    scenario: Scenario
    reference: str
    runs: Mapping[str, Run]
    comparisons: Mapping[str, Comparison]
    budget: Budget | None = None
    pairs: tuple[PairComparison, ...] = ()
    explanations: Mapping[str, Explanation | Failure] = field(default_factory=dict)
    """By simulator: its own explanation of its divergence (``Simulator.explain``), or the
    ``Failure`` of an ``explain`` that raised; simulators without one are absent."""
    content_hash: str = ""
    """The content hash of these results (``content_hash.point_hash``: what the result cache
    files them under), "" where the run computed none (without a cache)."""
    reused: Reuse | None = None
    """Where the results came from if this run took them from the result cache (None: it
    computed them)."""

    @property
    def failures(self) -> list[Failure]:
        """What failed on this scenario: a simulator that could not simulate it, or could not
        estimate its own numerical uncertainty (its ``convergence`` failed)."""
        failed = [run.failure for run in self.runs.values() if run.failure is not None]
        return failed + [run.convergence for run in self.runs.values()
                         if isinstance(run.convergence, Failure)]  # fmt: skip

    def trajectory(self, simulator: str) -> Trajectory | None:
        return self.runs[simulator].trajectory

    def uncertainty(self, simulator: str, metric: str) -> float:
        """``simulator``'s own numerical uncertainty of ``metric`` (NaN if not measured)."""
        return float(self.runs[simulator].uncertainty.get(metric, math.nan))

    def position_errors(self) -> dict[str, tuple[Array, Array]]:
        """Per compared simulator that ran: (t, its distance from the reference), on the
        reference's samples within the span both cover, s and m."""
        reference = self.trajectory(self.reference)
        errors: dict[str, tuple[Array, Array]] = {}
        for name in self.comparisons:
            other = self.trajectory(name)
            if reference is not None and other is not None:
                a, b = common_grid(reference, other)
                errors[name] = (a.t, np.hypot(a.x - b.x, a.y - b.y))
        return errors

    def pair_errors(self) -> dict[tuple[str, str], tuple[Array, Array]]:
        """Per pair of ``pairs``: (t, the distance between the two), on the first one's samples
        within the span both cover, s and m."""
        errors: dict[tuple[str, str], tuple[Array, Array]] = {}
        for pair in self.pairs:
            first, second = self.trajectory(pair.first), self.trajectory(pair.second)
            if first is not None and second is not None:
                a, b = common_grid(first, second)
                errors[(pair.first, pair.second)] = (a.t, np.hypot(a.x - b.x, a.y - b.y))
        return errors

    def budget_residual(self) -> tuple[Array, Array] | None:
        """(t, distance of the budget's aligned reference from MuJoCo's dt -> 0 limit), s and
        m, or None without a budget."""
        run = self.runs.get(TWIN)
        if self.budget is None or run is None or not isinstance(run.convergence, Convergence):
            return None
        target, aligned = run.convergence.converged, self.budget.aligned
        return target.t, np.hypot(target.x - aligned.x, target.y - aligned.y)


BUDGETS_INFO = "error budgets"
BUDGETS_SKIPPED = "skipped"
"""A run's info records under ``BUDGETS_INFO`` whether it computed the error budgets
("computed") or ``BUDGETS_SKIPPED`` them (``run_suite(budgets=False)``)."""


CACHE_INFO = "result cache"
CACHE_OFF = "not used"
"""A run's info records under ``CACHE_INFO`` how many scenarios it took from the result cache
and from where, or ``CACHE_OFF``."""


@dataclass(frozen=True)
class SuiteResult:
    """A whole run: one result per scenario, the checks made, facts about the run."""

    scenarios: list[ScenarioResult]
    simulators: list[str]
    reference: str
    info: Mapping[str, str] = field(default_factory=dict)
    checks: list[Check] = field(default_factory=list)

    def by_name(self) -> dict[str, ScenarioResult]:
        return {result.scenario.name: result for result in self.scenarios}

    @property
    def compared(self) -> list[str]:
        """The simulators compared against the reference."""
        return [name for name in self.simulators if name != self.reference]

    @property
    def failed_checks(self) -> list[Check]:
        return [check for check in self.checks if not check.passed]

    @property
    def reused(self) -> list[ScenarioResult]:
        """The scenarios whose results came from the result cache, not from this run."""
        return [item for item in self.scenarios if item.reused is not None]


def verdict(divergence: float, uncertainties: list[float], reason: str | None = None) -> str:
    """Whether a divergence is model form or numerical noise (``VERDICT_RULE``)."""
    if reason is not None:
        return "not applicable"
    if math.isnan(divergence):
        return "n/a"
    known = [abs(u) for u in uncertainties if not math.isnan(u)]
    if not known:
        return "no uncertainty"
    noise = max(known)
    if abs(divergence) <= noise:
        return "numerical noise"
    if abs(divergence) > MODEL_FORM_RATIO * noise:
        return "model form"
    return "unclear"


def metric_unit(key: str) -> str:
    """A metric's unit ("" for keys that are not metrics)."""
    metric = METRICS.get(key)
    return metric.unit if metric else ""
