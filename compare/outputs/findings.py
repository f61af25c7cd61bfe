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

from ddxval.compare.analysis.budget import ROTATIONAL_STEPS, SHAPE_STEPS, Budget
from ddxval.compare.analysis.cone_effect import ConeEffect, on_the_elliptic_cone, pyramid_effect
from ddxval.compare.analysis.matching import twin_constraint, twin_rotational_rows
from ddxval.compare.analysis.twin_settings import (
    NoslipEffect,
    SolverEffect,
    noslip_effect,
    solver_effect,
)
from ddxval.compare.analysis.wheel_shape import twin_wheel_shape
from ddxval.compare.inputs.scenario_file import scenario_table
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.pipeline.metrics import position_error_m
from ddxval.compare.pipeline.results import PairComparison, ScenarioResult, SuiteResult, verdict
from ddxval.compare.simulators import TWIN, registered
from ddxval.explanation import Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence
from ddxval.soft_contact import soft_contact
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


def _filled(scenario: Scenario) -> dict[str, object]:
    """The scenario's table, flat (dotted keys), with every loaded simulator's options: those
    it leaves out at their defaults, so that an option left at its default and the same value
    written out read the same."""
    for name, simulator in registered().items():
        if name not in scenario.options:
            scenario = scenario.with_options(name, simulator.options(scenario))
    return _flat(scenario_table(scenario))


def differences(a: Scenario, b: Scenario) -> list[str]:
    """The scenario-table fields (dotted) in which ``a`` and ``b`` differ, study keys aside
    (options left at their defaults counted at their default values)."""
    fa, fb = _filled(a), _filled(b)
    keys = sorted((set(fa) | set(fb)) - set(STUDY_KEYS))
    return [key for key in keys if fa.get(key) != fb.get(key)]


def _describe(a: Scenario, b: Scenario) -> str:
    fa, fb = _filled(a), _filled(b)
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


def shape_findings(item: ScenarioResult) -> list[str]:
    """What the twin's wheel shape does to the robot, where the budget has its steps: the
    points and their load split, the scrub torque in closed form (``compare.analysis.
    wheel_shape``), and the shift of the end and the heading each shape step makes."""
    budget = item.budget
    if budget is None:
        return []
    shifts = {}
    for before, step in zip(budget.steps, budget.steps[1:], strict=False):
        if step.name in SHAPE_STEPS:
            shifts[step.name] = (step, before.heading_gap_rad - step.heading_gap_rad)
    if "wheel scrub" not in shifts:
        return []
    shape = twin_wheel_shape(item.scenario)
    offsets = ", ".join(f"{delta * 1000:+.3g}" for delta in shape.offsets_m)
    text = (
        f"{item.scenario.name}: MuJoCo's {shape.geometry} wheels touch the floor at "
        f"{len(shape.offsets_m)} points each, {offsets} mm along the axle, sharing the wheel's "
        f"load ({shape.point_load_N:.4g} N each, sunk {shape.point_sink_m * 1000:.3g} mm). "
        f"Turning at omega, the points slide forward and back by their offsets times omega and "
        f"their friction resists the turn: a scrub torque of {shape.scrub_damping_N_m_s:.3g} N m "
        f"s x omega per wheel inside the friction cone (to {shape.cone_yaw_rate_rad_s:.3g} "
        f"rad/s), near mu N w/2 = {shape.saturated_scrub_N_m:.3g} N m per wheel once the points "
        f"slide on it. Here "
    )
    scrub, turned = shifts["wheel scrub"]
    if scrub.modelled_m < SENTENCE_FLOOR_M:
        text += "the robot does not turn, and the scrub does nothing"
    else:
        where = ("its points sliding on the cone" if scrub.predicted_shift_m is None
                 else "its points creeping inside the cone")  # fmt: skip
        less = "less" if turned * _turn_sign(item) < 0 else "more"
        text += (f"({where}) the scrub moves the end {format_length(scrub.modelled_m)} and the "
                 f"heading {turned:+.3g} rad: the robot turns {abs(turned):.3g} rad {less} over "
                 "the run")  # fmt: skip
    if "contact points" in shifts:
        moved = format_length(shifts["contact points"][0].modelled_m)
        text += f"; the points' load split (rolling radius, creep) moves the end {moved}"
    return [text + "."]


def _turn_sign(item: ScenarioResult) -> float:
    """+1 for a run that turns anticlockwise (the reference's final heading > 0), else -1."""
    reference = item.trajectory(item.reference)
    return 1.0 if reference is None or reference.theta[-1] >= 0.0 else -1.0


ROTATIONAL_MOTIONS: dict[str, tuple[str, str, str]] = {
    "torsional friction": ("torsion", "turning about the floor's normal, the chassis' yaw rate",
                           "yaw rate"),
    "rolling friction": ("rolling", "spin about its axle", "wheel speed"),
}
"""Per rotational budget step: its torques' extras key, what the row resists, and its rate."""


def rotational_friction_findings(item: ScenarioResult) -> list[str]:
    """What the twin's torsional and rolling friction do to the robot, one sentence per budget
    step of theirs: the row's damper (B/R_j per wheel), its cap mu_j N and the rate above which
    it reaches it alone, the rate and torque the aligned reference reaches, the share of sliding
    friction mu N the torque leaves the wheel (the elliptic cone, (f_t / mu)^2 + (tau / mu_j)^2
    <= N^2), the heading and the final position the step moves; and where the rows' torques
    reach the cone, how much less the wheels sink (its projection raises f_n with them)."""
    budget = item.budget
    if budget is None:
        return []
    rows = dict(zip(ROTATIONAL_STEPS, twin_rotational_rows(item.scenario), strict=True))
    aligned, name = budget.aligned, item.scenario.name
    sentences = []
    for before, step in itertools.pairwise(budget.steps):
        row = rows.get(step.name)
        key, motion, rate_name = ROTATIONAL_MOTIONS.get(step.name, ("", "", ""))
        if row is None or f"{key}1_N_m" not in aligned.extras:
            continue
        rates = [aligned.theta_dot] if key == "torsion" else [aligned.w1, aligned.w2]
        rate = max(float(np.max(np.abs(r))) for r in rates)
        peak = max(float(np.max(np.abs(aligned.extras[f"{key}{side}_N_m"])
                                / (row.friction_m * getattr(aligned, f"N{side}"))))
                   for side in ("1", "2"))  # fmt: skip
        left = math.sqrt(max(0.0, 1.0 - peak * peak))
        # the reference's own heading at the end moves by the fall of MuJoCo's lead over it
        turned = (before.heading_gap_rad - step.heading_gap_rad + math.pi) % (2 * math.pi) - math.pi
        symbol = "mu_s" if key == "torsion" else "mu_r"
        sentences.append(
            f"{name}: MuJoCo's {step.name} ({symbol} = {row.friction_m:g} m) resists each "
            f"wheel's {motion}, as a damper of {row.damping_N_m_s:.3g} N m s/rad (B/R_j, R_j = "
            f"R_f mu^2 / {symbol}^2) up to {symbol} N = {row.torque_cap_N_m:.3g} N m at rest, "
            f"which it reaches alone above {row.saturation_rate_rad_s:.3g} rad/s; here the "
            f"{rate_name} reaches {rate:.3g} rad/s and its torque up to {peak:.0%} of that "
            f"cap, leaving the wheel at least {left:.0%} of its sliding friction mu N: it turns "
            f"the robot {abs(turned):.3g} rad {'less' if turned < 0 else 'more'} by the end and "
            f"moves its final position by {format_length(step.modelled_m)}."
        )
    rest = soft_contact(item.scenario.parameters, twin_constraint(item.scenario)).sink_m
    sink = float(np.min(aligned.extras.get("sink1_m", [rest])))
    if sentences and sink < SINK_CHANGE * rest:
        sentences.append(
            f"{name}: on the cone the rows' torques raise each wheel's normal force with them "
            f"(the cone's projection), so the wheels sink as little as {format_length(sink, 3)} "
            f"instead of {format_length(rest, 3)} at rest and roll on a radius up to "
            f"{format_length(0.5 * (rest - sink), 3)} larger."
        )
    return sentences


SINK_CHANGE = 0.9
"""The sink a budget's rows leave below this share of the rest sink is worth a sentence."""


def cone_findings(result: SuiteResult) -> list[str]:
    """Per scenario whose planar twin runs MuJoCo's pyramidal cone: what it does to the robot
    against the elliptic cone (``compare.analysis.cone_effect``), with its size, and how far
    apart the dt -> 0 estimates of its twin and of its baseline's end where that is the same
    twin on the elliptic cone."""
    named = result.by_name()
    sentences = []
    for item in result.scenarios:
        twin = item.trajectory(TWIN) if TWIN in item.runs else None
        effect = None if twin is None else pyramid_effect(item.scenario, twin)
        if effect is None:
            continue
        sentence = f"{item.scenario.name}: " + _pyramid_sentence(effect)
        base = named.get(item.scenario.baseline)
        ours, theirs = _limit(item), _limit(base)
        if (base is not None and ours is not None and theirs is not None
                and on_the_elliptic_cone(item.scenario, base.scenario)):  # fmt: skip
            apart = float(np.hypot(*(ours - theirs)))
            sentence += (f" MuJoCo's dt -> 0 estimates of this twin and of its baseline "
                         f"{item.scenario.baseline}'s, on the elliptic cone, end "
                         f"{format_length(apart, 3)} apart.")  # fmt: skip
        sentences.append(sentence)
    return sentences


def _limit(item: ScenarioResult | None) -> np.ndarray | None:
    """The final position of the twin's dt -> 0 estimate, or None if it was not made."""
    run = None if item is None else item.runs.get(TWIN)
    estimate = None if run is None else run.convergence
    return estimate.converged.final_position_m if isinstance(estimate, Convergence) else None


def _pyramid_sentence(effect: ConeEffect) -> str:
    pyramid, ellipse = effect.pyramidal, effect.elliptic
    radius = pyramid.rolling_radius_m - ellipse.rolling_radius_m
    text = (
        "MuJoCo's pyramidal cone puts four edges under each wheel, which share its load: it "
        f"sinks {format_length(pyramid.sink_m, 3)} instead of the elliptic cone's "
        f"{format_length(ellipse.sink_m, 3)} and rolls on a radius {format_length(radius, 3)} "
        f"longer; its creep is {pyramid.creep_damping_N_s_per_m:.0f} N s/m and its contact mass "
        f"{pyramid.contact_mass_kg:.3g} kg instead of {ellipse.creep_damping_N_s_per_m:.0f} N s/m "
        f"and {ellipse.contact_mass_kg:.3g} kg (the wheels creep "
        f"{ellipse.creep_damping_N_s_per_m / pyramid.creep_damping_N_s_per_m:.3g}x as fast for "
        "the same force). Every edge pushes while the friction along the world-fixed contact "
        f"frame's tangents stays below mu N / 2 = {effect.active_limit_N:.3g} N"
    )
    if effect.total_shift_m is not None:
        radius_m, friction_m, total_m = (float(np.hypot(*shift)) for shift in (
            effect.radius_shift_m, effect.friction_shift_m, effect.total_shift_m))  # type: ignore[misc]
        return text + (
            f" (here at most {effect.share_of_zone:.0%} of it): in closed form the longer "
            f"radius alone moves the robot's final position by {format_length(radius_m, 3)}, "
            f"the softer creep and contact mass alone by {format_length(friction_m, 3)}, all of "
            f"them by {format_length(total_m, 3)}."
        )
    lift = effect.lift_slip_speed_m_s
    reach = ("the wheels slide off the floor part of the time" if math.isinf(effect.share_of_zone)
             else f"it reaches {effect.share_of_zone:.3g} times that")  # fmt: skip
    return text + (
        f"; here {reach}, so edges go slack along "
        "the run, where a sliding wheel's friction lies on the pyramid's face "
        "|f_t1| + |f_t2| = mu f_n (mu f_n along a tangent, mu f_n / sqrt(2) at 45 degrees), and "
        f"a wheel sliding along a tangent lifts above {format_length(lift[1], 3)}/s (the "
        f"elliptic cone's {format_length(lift[0], 3)}/s)."
    )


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
"""Steps that shift the gap by less than this are left out of a budget's sentence..."""
SENTENCE_SHARE = 0.01
"""... unless the whole divergence is so small that this share of it is less: a spin in place
ends picometres apart, and its steps are what the sentence is about."""


def budget_sentence(budget: Budget) -> str:
    """The budget in one sentence: the divergence, each step's shift (those above
    ``SENTENCE_FLOOR_M``, or ``SENTENCE_SHARE`` of the divergence if that is less), the
    residual."""
    total = float(np.hypot(*budget.divergence_m))
    floor = min(SENTENCE_FLOOR_M, SENTENCE_SHARE * total)
    parts = [f"{format_length(s.modelled_m)} from {s.name}" for s in budget.steps
             if s.modelled_m >= floor and s.modelled_m > 0.0]  # fmt: skip
    if not parts:
        parts = [f"no step shifts it by {format_length(floor)} or more" if floor > 0.0
                 else "no step shifts it"]  # fmt: skip
    residual = format_length(budget.residual_m, 2)
    state = ("closed" if budget.closed else f"open: {residual} unexplained, its largest "
             f"remaining cause {budget.largest_open_cause}")  # fmt: skip
    uncertainty = format_length(budget.uncertainty_m, 2)
    return (
        f"{budget.scenario}: of the {format_length(total)}, " + ", ".join(parts)
        + f"; residual {residual} (uncertainty {uncertainty}): {state}."
    )  # fmt: skip


def noslip_sentence(name: str, effect: NoslipEffect) -> str:
    """What MuJoCo's noslip does to the robot, from its budget (``twin_settings``)."""
    creep = effect.outward_creep_m_s
    outwards = "" if creep is None else f" (up to {creep * 1e3:.3g} mm/s here)"
    text = (
        f"{name}: MuJoCo's noslip ({effect.iterations} sweeps at most, stopping below "
        f"{effect.tolerance:g}) makes the wheels' friction rows hard: the soft rows' creep and "
        "contact mass are gone, each contact point's sliding decays at "
        f"B = {effect.damping_1_s:.4g} /s, and turning still creeps the wheels outwards at "
        f"v omega / B{outwards}; on the reference that moves the path by "
        f"{format_length(effect.hard_rows_m, 3)}"
    )
    if effect.stopping_m is not None:
        text += (f", and its sweeps, each leaving {effect.sweep_contraction:.0%} of the "
                 "wheels' longitudinal error, stop "
                 f"{format_length(effect.stopping_m, 3)} short of converged")  # fmt: skip
    return text + "."


def solver_sentence(name: str, effect: SolverEffect) -> str:
    """What the twin's main-solver settings do, from its budget (``twin_settings``)."""
    settings = ", ".join(f"{key} {value}" for key, value in effect.settings)
    share = (f" ({effect.stopping_m / effect.divergence_m:.2%} of the divergence)"
             if effect.divergence_m > 0 else "")  # fmt: skip
    return (f"{name}: with {settings}, MuJoCo's solver stops "
            f"{format_length(effect.stopping_m, 3)} short of every step solved exactly{share}, "
            "the budget's MuJoCo solver stopping step.")  # fmt: skip


def settings_findings(result: SuiteResult) -> list[str]:
    """Per budgeted scenario whose twin runs noslip or other solver settings than MuJoCo's
    defaults: what they do to the robot, with their size."""
    sentences = []
    for item in result.scenarios:
        if item.budget is None:
            continue
        noslip = noslip_effect(item.scenario, item.budget)
        if noslip is not None:
            sentences.append(noslip_sentence(item.scenario.name, noslip))
        solver = solver_effect(item.scenario, item.budget)
        if solver is not None:
            sentences.append(solver_sentence(item.scenario.name, solver))
    return sentences


def findings(result: SuiteResult) -> list[str]:
    """Every finding of the run, budgets first."""
    sentences = [budget_sentence(i.budget) for i in result.scenarios if i.budget is not None]
    sentences += [s for item in result.scenarios for s in rotational_friction_findings(item)]
    sentences += settings_findings(result)
    sentences += baseline_findings(result)
    sentences += cone_findings(result)
    sentences += group_findings(result)
    sentences += pair_findings(result)
    for item in result.scenarios:
        sentences += shape_findings(item)
        for compared in item.comparisons:
            sentences += contact_findings(item, compared)
    return sentences
