"""Three or more simulators: comparisons between the non-reference simulators (pipeline,
bundle, findings), and the centripetal finding only where the compared robot can slide.

Every expected number follows from rigid shifts of one trajectory: a copy moved by a constant
vector d lies |d| from the original at every sample, so two copies moved by d1 and d2 lie
|d1 - d2| apart (and identical copies 0 apart).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.outputs.findings import contact_findings, findings, pair_findings
from ddxval.compare.pipeline.bundle import read_bundle, write_bundle
from ddxval.compare.pipeline.results import Run, ScenarioResult, SuiteResult
from ddxval.compare.pipeline.suite import compare_runs, run_suite
from ddxval.errors import ParameterError
from ddxval.explanation import ExplainedStep, Explanation
from ddxval.reference.simulator import SIMULATOR as REFERENCE_SIMULATOR
from ddxval.scenario import paper_scenario
from ddxval.simulator import Convergence, Simulator
from tests.conftest import circle_trajectory, shifted

POSITION_METRICS = ("position_error_rms_m", "position_error_max_m", "position_error_final_m")
MEASURED = (*POSITION_METRICS, "final_heading_error_rad")
"""The metrics these tests compute (the Frechet distances, 0.1 s a pair, left out)."""


def test_the_suite_compares_every_pair_of_non_reference_simulators(
    shifted_simulators: list[Simulator], tmp_path
) -> None:
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=1.0)
    result = run_suite([scenario], simulators=[REFERENCE_SIMULATOR, *shifted_simulators],
                       uncertainty=False, budgets=False, metrics=MEASURED)  # fmt: skip
    (item,) = result.scenarios
    assert [(p.first, p.second) for p in item.pairs] == [
        ("east", "east_again"), ("east", "north_east"), ("east_again", "north_east")]  # fmt: skip
    expected = {("east", "east_again"): 0.0, ("east", "north_east"): 0.014,
                ("east_again", "north_east"): 0.014}  # fmt: skip
    for pair in item.pairs:
        for key in POSITION_METRICS:
            assert pair.metrics[key] == pytest.approx(expected[(pair.first, pair.second)],
                                                      abs=1e-12), key  # fmt: skip
        assert pair.metrics["final_heading_error_rad"] == 0.0  # a shift does not turn
    assert item.comparisons["north_east"].metrics["position_error_final_m"] == pytest.approx(
        math.hypot(0.8, 0.014), abs=1e-12)  # fmt: skip
    # the bundle stores the pairs and reads them back the same
    again = read_bundle(write_bundle(result, tmp_path / "bundle")).scenarios[0]
    assert [(p.first, p.second) for p in again.pairs] == [(p.first, p.second) for p in item.pairs]
    for stored, computed in zip(again.pairs, item.pairs, strict=True):
        assert stored.metrics == pytest.approx(computed.metrics, nan_ok=True)
        assert stored.not_applicable == computed.not_applicable


def test_a_bundle_without_pairs_reads_as_none_and_a_damaged_one_is_refused(
    shifted_simulators: list[Simulator], tmp_path: Path
) -> None:
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=1.0)
    result = run_suite([scenario], simulators=[REFERENCE_SIMULATOR, *shifted_simulators[:2]],
                       uncertainty=False, budgets=False, metrics=MEASURED)  # fmt: skip
    bundle = write_bundle(result, tmp_path / "bundle")
    document = json.loads((bundle / "results.json").read_text())
    document["scenarios"][0]["pairs"][0]["simulators"] = ["east", "nobody"]
    (bundle / "results.json").write_text(json.dumps(document))
    with pytest.raises(ParameterError, match=r"scenarios\[turn\]\.pairs\[0\]\.simulators"):
        read_bundle(bundle)
    del document["scenarios"][0]["pairs"]  # as bundles written before pairs existed
    (bundle / "results.json").write_text(json.dumps(document))
    assert read_bundle(bundle).scenarios[0].pairs == ()


def test_two_simulators_alone_have_no_pairs() -> None:
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=10.0)
    reference = circle_trajectory("reference", "turn")
    runs = {"reference": Run("reference", reference),
            "mujoco": Run("mujoco", shifted(reference, "mujoco", 0.1, 0.0))}  # fmt: skip
    comparisons, pairs = compare_runs(scenario, runs, MEASURED)
    assert pairs == () and list(comparisons) == ["mujoco"]


def _triangle(name: str, a: tuple[float, float], b: tuple[float, float],
              group: str = "") -> ScenarioResult:  # fmt: skip
    """A scenario whose simulators ``a`` and ``b`` are the reference's circle moved by the
    vectors given, m; the reference's own uncertainty 1 µm, theirs 0.1 mm."""
    scenario = paper_scenario(name, 10.0, 15.0, duration_s=10.0).replace(group=group)
    reference = circle_trajectory("reference", name)
    trajectories = {"reference": reference, "a": shifted(reference, "a", *a),
                    "b": shifted(reference, "b", *b)}  # fmt: skip
    noise = {"reference": 1e-6, "a": 1e-4, "b": 1e-4}
    runs = {n: Run(n, t, uncertainty={"position_error_final_m": noise[n]})
            for n, t in trajectories.items()}  # fmt: skip
    comparisons, pairs = compare_runs(scenario, runs, MEASURED)
    return ScenarioResult(scenario, "reference", runs, comparisons, pairs=pairs)


def _suite(*items: ScenarioResult) -> SuiteResult:
    return SuiteResult(list(items), ["reference", "a", "b"], "reference")


def test_two_simulators_that_agree_where_both_differ_from_the_reference() -> None:
    # a 0.8 m east, b 0.814 m east: 14 mm apart, 0.8 and 0.814 m from the reference; 2 x 14 mm
    # is far below 0.8 m, so the reference is the odd one of the three. 14 mm is 140 x the
    # larger uncertainty of a and b (0.1 mm): model form.
    (sentence,) = pair_findings(_suite(_triangle("wide", (0.8, 0.0), (0.814, 0.0))))
    assert sentence == (
        "wide: a and b agree to 14 mm where both differ from the reference, by 800 mm and "
        "814 mm: the reference stands apart (final positions; a - b: model form)."
    )


def test_the_simulator_that_stands_apart_is_named() -> None:
    # a 1 mm from the reference, b 0.5 m: b lies 0.499 m from a, so b is the odd one
    (sentence,) = pair_findings(_suite(_triangle("odd_b", (0.001, 0.0), (0.5, 0.0))))
    assert sentence.startswith(
        "odd_b: a and the reference agree to 1 mm where b differs from them by 499 mm and "
        "500 mm: b stands apart")  # fmt: skip
    # an equilateral triangle of side 1 m: nobody stands apart
    side = (0.5, math.sqrt(3.0) / 2.0)
    (even,) = pair_findings(_suite(_triangle("even", (1.0, 0.0), side)))
    assert "a and b end 1 m apart, 1 m and 1 m from the reference: none of the three" in even


def test_a_group_is_one_sentence_with_ranges_and_counts() -> None:
    items = (_triangle("g1", (0.8, 0.0), (0.814, 0.0), "mu_sweep"),
             _triangle("g2", (0.9, 0.0), (0.92, 0.0), "mu_sweep"),
             _triangle("g3", (0.001, 0.0), (0.5, 0.0), "mu_sweep"))  # fmt: skip
    (sentence,) = pair_findings(_suite(*items))
    # a - b: 14, 20, 499 mm; a - reference: 0.8, 0.9 m, 1 mm; b: 0.814, 0.92, 0.5 m; every
    # scenario is named under the one that stands apart in it
    assert sentence == (
        "group mu_sweep (3 scenarios): a and b end 14 mm to 499 mm apart, 1 mm to 900 mm and "
        "500 mm to 920 mm from the reference (final positions); standing apart: the reference "
        "in g1, g2; b in g3."
    )
    assert sentence in findings(_suite(*items))


def _estimated(item: ScenarioResult, moves: dict[str, tuple[float, float]]) -> ScenarioResult:
    """``item`` with each simulator's converged estimate: its run moved by ``moves[name]``
    (its numerical error, m)."""
    runs = {}
    for name, run in item.runs.items():
        estimate = shifted(run.trajectory, name, *moves.get(name, (0.0, 0.0)))
        runs[name] = dataclasses.replace(run, convergence=Convergence("moved", estimate, 1e-6))
    return dataclasses.replace(item, runs=runs)


def _explained(name: str, gap: tuple[float, float], steps: dict[str, tuple[float, float]],
               uncertainty_m: float) -> Explanation:  # fmt: skip
    return Explanation(name, "by hand", gap, tuple(ExplainedStep(step, "", shift)
                                                   for step, shift in steps.items()),
                       uncertainty_m)  # fmt: skip


def test_solved_exactly_another_may_stand_apart_and_both_budgets_are_named() -> None:
    # Runs: a 20 mm east, b 28 mm east: a - b 8 mm, and 2 x 8 mm < 20 mm, so the reference
    # stands apart. b's numerical error is 41 mm east (its estimate lies 13 mm west of the
    # reference), a's none: solved exactly a - b = 33 mm, a 20 mm and b 13 mm from the
    # reference; no side is below half of both others (26 > 20, 40 > 13, 66 > 13): none
    # stands apart.
    item = _estimated(_triangle("moved", (0.02, 0.0), (0.028, 0.0)), {"b": (-0.041, 0.0)})
    explanations = {
        "a": _explained("a", (0.02, 0.0), {"creep": (0.012, 0.0), "radius": (0.008, 0.0)},
                        1e-7),
        "b": _explained("b", (0.028, 0.0), {"creep": (-0.013, 0.0), "solver": (0.041, 0.0)},
                        1e-7),
    }  # fmt: skip
    item = dataclasses.replace(item, explanations=explanations)
    (sentence,) = pair_findings(_suite(item))
    assert sentence == (
        "moved: a and b agree to 8 mm where both differ from the reference, by 20 mm and 28 mm: "
        "the reference stands apart (final positions; a - b: model form); solved exactly "
        "(their converged estimates), a and b end 33 mm apart, 20 mm and 13 mm from the "
        "reference: none of the three stands apart; explained: a's 20 mm with its largest step "
        "creep (12 mm), closed, b's 28 mm with its largest step solver (41 mm), closed."
    )
    # In a group every scenario is named twice: on the runs and solved exactly.
    group = [dataclasses.replace(i, scenario=i.scenario.replace(group="g")) for i in
             (item, _estimated(_triangle("plain", (0.001, 0.0), (0.5, 0.0)), {}))]  # fmt: skip
    (line,) = pair_findings(_suite(*group))
    assert "standing apart: the reference in moved; b in plain" in line
    assert "solved exactly (their converged estimates): none in moved; b in plain" in line
    assert "a's own budget closed in 1 of 1 (largest step: creep)" in line


def _sliding_turn(slip_m_s: float) -> ScenarioResult:
    """A circle of 0.75 m at 1 m/s on mu = 0.1: it needs m v omega = 5 x 1 x 1/0.75 = 6.67 N
    of centripetal force, friction gives mu m g = 0.1 x 5 x 9.81 = 4.905 N. The compared
    simulator drives the same circle with wheel slip ``slip_m_s`` on both wheels."""
    scenario = paper_scenario("slippery", 10.0, 15.0, mu=0.1, duration_s=10.0)
    reference = circle_trajectory("reference", "slippery")
    other = dataclasses.replace(shifted(reference, "other", 0.01, 0.0),
                                slip1=np.full_like(reference.t, slip_m_s),
                                slip2=np.full_like(reference.t, -slip_m_s))  # fmt: skip
    runs = {"reference": Run("reference", reference), "other": Run("other", other)}
    comparisons, pairs = compare_runs(scenario, runs, MEASURED)
    return ScenarioResult(scenario, "reference", runs, comparisons, pairs=pairs)


def test_only_a_robot_whose_wheels_creep_slides_outwards() -> None:
    (sentence,) = contact_findings(_sliding_turn(0.002), "other")
    assert "needs up to 6.67 N" in sentence and "at most mu m g = 4.91 N" in sentence
    assert "other's robot (its wheels slipping at up to 2 mm/s) slides outwards" in sentence
    # a kinematic model (no slip at all, as the unicycle reports) turns on the reference's
    # circle whatever friction that takes: nothing slides
    assert contact_findings(_sliding_turn(0.0), "other") == []


def test_a_baseline_change_no_run_of_a_pair_sees_reads_unchanged(
    shifted_simulators: list[Simulator],
) -> None:
    # A shifted copy lies |d| = 0.8 m east of the reference whatever the scenario, so the
    # variant's divergence from "east" is the baseline's exactly: the finding says unchanged
    # instead of "800 mm instead of 800 mm".
    base = paper_scenario("turn", 10.0, 15.0, duration_s=1.0)
    variant = paper_scenario("turn_harder", 10.0, 12.0, duration_s=1.0).replace(baseline="turn")
    result = run_suite([base, variant], simulators=[REFERENCE_SIMULATOR, shifted_simulators[0]],
                       uncertainty=False, budgets=False, metrics=MEASURED)  # fmt: skip
    (sentence,) = [s for s in findings(result) if "against its baseline" in s]
    assert sentence.endswith("final divergence from east unchanged at 800 mm.")
