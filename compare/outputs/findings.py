"""Sentences worth reporting, computed from a run: budgets, declared groups and baselines,
contact effects visible in the trajectories, and, with three or more simulators, how the
others agree with each other where they differ from the reference.

Nothing here matches scenario names: which scenarios form a group (``group = "..."``) and which
one varies another (``baseline = "..."``) is declared in the scenario files, and what differs
between them is read off their definitions.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ddxval.compare.analysis.budget import Budget
from ddxval.compare.inputs.scenario_file import scenario_table
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.pipeline.metrics import position_error_m
from ddxval.compare.pipeline.results import PairComparison, ScenarioResult, SuiteResult, verdict
from ddxval.compare.simulators import TWIN
from ddxval.explanation import Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence
from ddxval.trajectory import Trajectory

STUDY_KEYS = ("name", "description", "budget", "group", "baseline", "paper_figures")
"""Scenario-table keys that say what a study does, not what is simulated."""
SPREAD_METRIC = "position_error_max_m"


def _flat(table: Mapping[str, object], prefix: str = "") -> dict[str, object]:
    flat: dict[str, object] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(_flat(value, name + "."))
        else:
            flat[name] = value
    return flat


def differences(a: Scenario, b: Scenario) -> list[str]:
    """The scenario-table fields (dotted) in which ``a`` and ``b`` differ, study keys aside."""
    fa, fb = (_flat(scenario_table(s)) for s in (a, b))
    keys = sorted((set(fa) | set(fb)) - set(STUDY_KEYS))
    return [key for key in keys if fa.get(key) != fb.get(key)]


def _describe(a: Scenario, b: Scenario) -> str:
    fa, fb = (_flat(scenario_table(s)) for s in (a, b))
    changes = [f"{key} {fa.get(key, 'default')} -> {fb.get(key, 'default')}"
               for key in differences(a, b)]  # fmt: skip
    return "; ".join(changes) if changes else "nothing"


def group_findings(result: SuiteResult) -> list[str]:
    """Per declared group: how far changing what varies moves each simulator's trajectory."""
    groups: dict[str, list[ScenarioResult]] = {}
    for item in result.scenarios:
        if item.scenario.group:
            groups.setdefault(item.scenario.group, []).append(item)
    sentences = []
    for name, members in groups.items():
        if len(members) < 2:
            continue
        varying = sorted({k for a, b in itertools.combinations(members, 2)
                          for k in differences(a.scenario, b.scenario)})  # fmt: skip
        labels = ", ".join(varying) or "nothing"
        for simulator in result.simulators:
            runs = [m for m in members if m.trajectory(simulator) is not None]
            if len(runs) < 2:
                continue
            spread = max(
                float(np.max(position_error_m(a.trajectory(simulator), b.trajectory(simulator))))  # type: ignore[arg-type]
                for a, b in itertools.combinations(runs, 2)
            )
            noise = max((m.uncertainty(simulator, SPREAD_METRIC) for m in runs), default=math.nan)
            sentences.append(
                f"group {name} ({len(runs)} scenarios, varying {labels}): {simulator}'s "
                f"trajectories differ by at most {spread * 1000:.3g} mm between them (its own "
                f"numerical uncertainty: {noise * 1000:.3g} mm)."
            )
    return sentences


def baseline_findings(result: SuiteResult) -> list[str]:
    """Per scenario with a baseline: what the change does to each compared divergence."""
    named = result.by_name()
    sentences = []
    for item in result.scenarios:
        base = named.get(item.scenario.baseline)
        if base is None:
            continue
        for simulator, comparison in item.comparisons.items():
            if simulator not in base.comparisons:
                continue
            here = comparison.metrics["position_error_final_m"]
            there = base.comparisons[simulator].metrics["position_error_final_m"]
            # A change no run of this pair sees (a MuJoCo option, for the unicycle) leaves
            # the divergence exactly as it was: say so rather than "X instead of X".
            change = (f"unchanged at {here * 1000:.4g} mm" if here == there
                      else f"{here * 1000:.4g} mm instead of {there * 1000:.4g} mm")  # fmt: skip
            sentences.append(
                f"{item.scenario.name} against its baseline {base.scenario.name} "
                f"({_describe(base.scenario, item.scenario)}): final divergence from "
                f"{simulator} {change}."
            )
    return sentences


CREEP_FLOOR_M_S = 1e-9
"""Wheel slip below this (m/s) is rounding, not creep: a simulator whose slip series never
exceed it has wheels that roll without slipping (the kinematic unicycle reports 0)."""


def creep_m_s(trajectory: Trajectory) -> float:
    """The largest wheel slip |r w - wheel centre speed| of a run, m/s (``slip1``, ``slip2``)."""
    return float(max(np.max(np.abs(trajectory.slip1)), np.max(np.abs(trajectory.slip2))))


def contact_findings(item: ScenarioResult, compared: str) -> list[str]:
    """Contact effects in one scenario: a turn friction cannot hold, wheels off the floor."""
    reference = item.trajectory(item.reference)
    other = item.trajectory(compared)
    if reference is None or other is None:
        return []
    name = item.scenario.name
    p = item.scenario.parameters
    sentences = []
    # The paper's model forbids side-slip with whatever lateral force it takes; a circle needs
    # the centripetal force m v theta_dot, friction gives at most mu m g. Only a simulator
    # whose wheels creep on the floor can slide outwards: one without creep (a kinematic
    # model) turns on the reference's circle whatever friction it would take.
    centripetal = p.mass_kg * float(np.max(np.abs(reference.v * reference.theta_dot)))
    available = p.friction_coefficient * p.mass_kg * p.gravity_m_s2
    creep = creep_m_s(other)
    if centripetal > available and creep > CREEP_FLOOR_M_S:
        sentences.append(
            f"{name}: the reference's path needs up to {centripetal:.2f} N of centripetal force "
            f"(m v theta_dot) but friction provides at most mu m g = {available:.2f} N; its "
            f"no-side-slip constraint supplies it anyway, {compared}'s robot (its wheels "
            f"slipping at up to {creep * 1000:.3g} mm/s) slides outwards: a model-form "
            "divergence of the reference."
        )
    extras = other.extras
    shares = [float(np.mean(extras[key][:-1])) for key in ("off_contact1", "off_contact2")
              if key in extras]  # fmt: skip
    share = max(shares, default=0.0)
    if share > 0.01:
        sentences.append(
            f"{name}: while its wheels slide, {compared}'s soft contact pushes them off the "
            f"floor: a wheel is in the air {share:.0%} of the time, so it transmits only "
            f"{1.0 - share:.0%} of the friction it has while touching (on average still mu "
            "times its load: it presses harder while down)."
        )
    return sentences


FINAL = "position_error_final_m"
STANDS_APART_RATIO = 2.0
"""Of three simulators, one stands apart when the other two end closer to each other than
1/``STANDS_APART_RATIO`` of its distance from either of them."""


@dataclass(frozen=True)
class Triangle:
    """The final-position distances between the reference and two other simulators, m."""

    pair: PairComparison
    between_m: float
    first_m: float
    second_m: float

    def stands_apart(self, reference: str) -> str:
        """The simulator whose distance from both others exceeds ``STANDS_APART_RATIO`` times
        theirs from each other ("" if none does): the odd one of the three."""
        a, b = self.pair.first, self.pair.second
        sides = ((self.between_m, reference, self.first_m, self.second_m),
                 (self.second_m, a, self.between_m, self.first_m),
                 (self.first_m, b, self.between_m, self.second_m))  # fmt: skip
        for short, apart, *long in sides:
            if STANDS_APART_RATIO * short < min(long):
                return apart
        return ""


def triangles(item: ScenarioResult) -> list[Triangle]:
    """One ``Triangle`` per pair of ``item`` whose two members were compared with the
    reference (the pair's and the comparisons' final position errors)."""
    out = []
    for pair in item.pairs:
        if pair.first in item.comparisons and pair.second in item.comparisons:
            first, second = (item.comparisons[n].metrics.get(FINAL, math.nan)
                             for n in (pair.first, pair.second))  # fmt: skip
            out.append(Triangle(pair, pair.metrics.get(FINAL, math.nan), first, second))
    return out


def _converged_end(item: ScenarioResult, simulator: str) -> np.ndarray | None:
    convergence = item.runs[simulator].convergence if simulator in item.runs else None
    if not isinstance(convergence, Convergence):
        return None
    return convergence.converged.final_position_m


def estimate_triangle(item: ScenarioResult, pair: PairComparison) -> Triangle | None:
    """The same triangle between the three simulators' converged estimates (each one's own
    equations solved exactly, its numerical error removed), or None if one is missing."""
    ends = [_converged_end(item, name) for name in (item.reference, pair.first, pair.second)]
    if any(end is None for end in ends):
        return None
    reference, first, second = ends
    distance = lambda a, b: float(np.linalg.norm(a - b))  # noqa: E731
    return Triangle(pair, distance(first, second), distance(first, reference),
                    distance(second, reference))  # fmt: skip


@dataclass(frozen=True)
class OwnBudget:
    """A simulator's divergence from the reference explained step by step: the suite's error
    budget for the MuJoCo twin, a plugin's own ``Simulator.explain`` for the others.

    Attributes:
        simulator: whose.
        divergence_m: the final-position gap it explains, m.
        steps: (name, size of its shift, m), in order.
        residual_m, uncertainty_m: what remains, and the comparison's own uncertainty, m.
        closed: whether the residual is within the budget rule.
    """

    simulator: str
    divergence_m: float
    steps: tuple[tuple[str, float], ...]
    residual_m: float
    uncertainty_m: float
    closed: bool

    @property
    def largest(self) -> tuple[str, float]:
        """The step that moves the gap most (name, m)."""
        return max(self.steps, key=lambda step: step[1], default=("no step", 0.0))


def own_budget(item: ScenarioResult, simulator: str) -> OwnBudget | None:
    """``simulator``'s explanation of its divergence on ``item`` (None without one)."""
    if simulator == TWIN and item.budget is not None:
        b = item.budget
        return OwnBudget(simulator, float(np.hypot(*b.divergence_m)),
                         tuple((s.name, s.modelled_m) for s in b.steps), b.residual_m,
                         b.uncertainty_m, b.closed)  # fmt: skip
    explained = item.explanations.get(simulator)
    if not isinstance(explained, Explanation):
        return None
    return OwnBudget(simulator, math.hypot(*explained.divergence_m),
                     tuple((s.name, s.shift_norm_m) for s in explained.steps),
                     explained.residual_m, explained.uncertainty_m, explained.closed)  # fmt: skip


def _apart_text(triangle: Triangle, reference: str) -> str:
    """Who of the three stands apart, with the distances."""
    a, b = triangle.pair.first, triangle.pair.second
    distances = (triangle.between_m, triangle.first_m, triangle.second_m)
    between, first, second = (format_length(d, 3) for d in distances)
    apart = triangle.stands_apart(reference)
    if apart == reference:
        return (f"{a} and {b} agree to {between} where both differ from the reference, "
                f"by {first} and {second}: the reference stands apart")  # fmt: skip
    if apart:
        other = b if apart == a else a
        near, far = (second, first) if apart == a else (first, second)
        return (f"{other} and the reference agree to {near} where {apart} differs from "
                f"them by {between} and {far}: {apart} stands apart")  # fmt: skip
    return (f"{a} and {b} end {between} apart, {first} and {second} from the reference: "
            "none of the three stands apart")  # fmt: skip


def _own_text(budget: OwnBudget) -> str:
    name, size = budget.largest
    state = "closed" if budget.closed else f"open ({format_length(budget.residual_m, 2)} left)"
    return (f"{budget.simulator}'s {format_length(budget.divergence_m, 3)} with its largest "
            f"step {name} ({format_length(size, 3)}), {state}")  # fmt: skip


def _triangle_sentence(item: ScenarioResult, triangle: Triangle) -> str:
    a, b = triangle.pair.first, triangle.pair.second
    own = [item.uncertainty(name, FINAL) for name in (a, b)]
    said = verdict(triangle.between_m, own, triangle.pair.not_applicable.get(FINAL))
    if said == "no uncertainty":
        said = "their numerical uncertainty not measured"
    text = f"{item.scenario.name}: {_apart_text(triangle, item.reference)}"
    text += f" (final positions; {a} - {b}: {said})"
    exact = estimate_triangle(item, triangle.pair)
    if exact is not None:
        apart = _apart_text(exact, item.reference)
        text += f"; solved exactly (their converged estimates), {apart}"
    budgets = [budget for name in (a, b) if (budget := own_budget(item, name)) is not None]
    if budgets:
        text += "; explained: " + ", ".join(_own_text(budget) for budget in budgets)
    return text + "."


def _span(values: list[float]) -> str:
    low, high = min(values), max(values)
    if format_length(low, 3) == format_length(high, 3):
        return format_length(low, 3)
    return f"{format_length(low, 3)} to {format_length(high, 3)}"


def _who_where(members: list[tuple[ScenarioResult, Triangle]]) -> str:
    """"the reference in s1, s2; none in s3": which one stands apart in which scenario."""
    where: dict[str, list[str]] = {}
    for item, triangle in members:
        apart = triangle.stands_apart(item.reference)
        label = "the reference" if apart == item.reference else apart or "none"
        where.setdefault(label, []).append(item.scenario.name)
    return "; ".join(f"{label} in {', '.join(names)}" for label, names in where.items())


def _group_sentence(name: str, members: list[tuple[ScenarioResult, Triangle]]) -> str:
    a, b = members[0][1].pair.first, members[0][1].pair.second
    text = (
        f"group {name} ({len(members)} scenarios): {a} and {b} end "
        f"{_span([t.between_m for _, t in members])} apart, "
        f"{_span([t.first_m for _, t in members])} and "
        f"{_span([t.second_m for _, t in members])} from the reference (final positions); "
        f"standing apart: {_who_where(members)}"
    )
    exact = [(item, estimate_triangle(item, t.pair)) for item, t in members]
    if all(triangle is not None for _, triangle in exact):
        text += f"; solved exactly (their converged estimates): {_who_where(exact)}"  # type: ignore[arg-type]
    for simulator in (a, b):
        budgets = [own_budget(item, simulator) for item, _ in members]
        known = [budget for budget in budgets if budget is not None]
        if known:
            steps = sorted({budget.largest[0] for budget in known})
            text += (f"; {simulator}'s own budget closed in {sum(k.closed for k in known)} of "
                     f"{len(known)} (largest step: {', '.join(steps)})")  # fmt: skip
    return text + "."


def pair_findings(result: SuiteResult) -> list[str]:
    """With three or more simulators: per pair of compared simulators, how closely they agree
    with each other where they differ from the reference, and which of the three stands
    apart, on their runs and on their converged estimates, beside each one's own budget; one
    sentence per declared group (naming its scenarios by who stands apart) and per other
    scenario."""
    grouped: dict[tuple[str, str, str], list[tuple[ScenarioResult, Triangle]]] = {}
    sentences = []
    for item in result.scenarios:
        for triangle in triangles(item):
            if item.scenario.group:
                key = (item.scenario.group, triangle.pair.first, triangle.pair.second)
                grouped.setdefault(key, []).append((item, triangle))
            else:
                sentences.append(_triangle_sentence(item, triangle))
    for (name, _, _), members in grouped.items():
        if len(members) == 1:
            sentences.append(_triangle_sentence(*members[0]))
        else:
            sentences.append(_group_sentence(name, members))
    return sentences


SENTENCE_FLOOR_M = 1e-7
"""Steps that shift the gap by less than this are left out of a budget's sentence."""


def budget_sentence(budget: Budget) -> str:
    """The budget in one sentence: the divergence, each step's shift, the residual."""
    total = float(np.hypot(*budget.divergence_m))
    parts = [f"{format_length(s.modelled_m)} from {s.name}" for s in budget.steps
             if s.modelled_m >= SENTENCE_FLOOR_M]  # fmt: skip
    residual = format_length(budget.residual_m, 2)
    state = ("closed" if budget.closed else f"open: {residual} unexplained, its largest "
             f"remaining cause {budget.largest_open_cause}")  # fmt: skip
    uncertainty = format_length(budget.uncertainty_m, 2)
    return (
        f"{budget.scenario}: of the {format_length(total)}, " + ", ".join(parts)
        + f"; residual {residual} (uncertainty {uncertainty}): {state}."
    )  # fmt: skip


def findings(result: SuiteResult) -> list[str]:
    """Every finding of the run, budgets first."""
    sentences = [budget_sentence(i.budget) for i in result.scenarios if i.budget is not None]
    sentences += baseline_findings(result)
    sentences += group_findings(result)
    sentences += pair_findings(result)
    for item in result.scenarios:
        for compared in item.comparisons:
            sentences += contact_findings(item, compared)
    return sentences
