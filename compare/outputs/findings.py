"""Sentences worth reporting, computed from a run: budgets, declared groups and baselines, and
contact effects visible in the trajectories.

Nothing here matches scenario names: which scenarios form a group (``group = "..."``) and which
one varies another (``baseline = "..."``) is declared in the scenario files, and what differs
between them is read off their definitions.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping

import numpy as np

from ddxval.compare.analysis.budget import Budget
from ddxval.compare.inputs.scenario_file import scenario_table
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.pipeline.metrics import position_error_m
from ddxval.compare.pipeline.results import ScenarioResult, SuiteResult
from ddxval.scenario import Scenario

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
            sentences.append(
                f"{item.scenario.name} against its baseline {base.scenario.name} "
                f"({_describe(base.scenario, item.scenario)}): final divergence from "
                f"{simulator} {here * 1000:.4g} mm instead of {there * 1000:.4g} mm."
            )
    return sentences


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
    # the centripetal force m v theta_dot, friction gives at most mu m g.
    centripetal = p.mass_kg * float(np.max(np.abs(reference.v * reference.theta_dot)))
    available = p.friction_coefficient * p.mass_kg * p.gravity_m_s2
    if centripetal > available:
        sentences.append(
            f"{name}: the reference's path needs up to {centripetal:.2f} N of centripetal force "
            f"(m v theta_dot) but friction provides at most mu m g = {available:.2f} N; its "
            f"no-side-slip constraint supplies it anyway, {compared}'s robot slides outwards: a "
            "model-form divergence of the reference."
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
    for item in result.scenarios:
        for compared in item.comparisons:
            sentences += contact_findings(item, compared)
    return sentences
