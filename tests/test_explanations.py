"""A simulator's own error budget (``Simulator.explain``, ``ddxval.explanation``): computed by the
suite for scenarios with a budget role, held to the closure rule by the physics checks, carried
by the bundle, shown in the report; a plugin whose ``explain`` breaks is recorded, not fatal.

The simulators here are the reference moved by a known offset, so every number is known by hand:
the divergence is the offset, a step that names the offset leaves nothing, one that names half
of it leaves the other half."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.outputs.report import write_report
from ddxval.compare.pipeline.bundle import read_bundle, write_bundle
from ddxval.compare.pipeline.checks import check, coverage
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import register, registered, unregister
from ddxval.explanation import CLOSURE_FLOOR_M, ExplainedStep, Explanation
from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.scenario import Scenario, paper_scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory

OFFSET_M = 2e-3
"""How far the offset simulators run ahead of the reference along x, m."""


@dataclasses.dataclass(frozen=True)
class NoOptions:
    pass


class Offset(Simulator):
    """The reference's run moved OFFSET_M along x; explains ``explained_share`` of it."""

    label = "offset reference"
    options_type = NoOptions

    def __init__(self, name: str, explained_share: float | None) -> None:
        self.name = name  # type: ignore[misc]
        self.explained_share = explained_share

    def simulate(self, scenario: Scenario) -> Trajectory:
        run = REFERENCE.simulate(scenario)
        return dataclasses.replace(run, simulator=self.name, x=run.x + OFFSET_M)

    def convergence(self, scenarios: Sequence[Scenario],
                    trajectories: Sequence[Trajectory]) -> list[Convergence | Failure]:  # fmt: skip
        return [Convergence("exact", t, 1e-9) for t in trajectories]

    def explain(self, scenario: Scenario, run: Trajectory, estimate: Convergence,
                reference: Trajectory,
                reference_estimate: Convergence) -> Explanation | None:  # fmt: skip
        if self.explained_share is None:
            raise RuntimeError("explain is broken")
        gap = run.final_position_m - reference.final_position_m
        share = self.explained_share * OFFSET_M
        return Explanation(
            simulator=self.name,
            method="by construction",
            divergence_m=(float(gap[0]), float(gap[1])),
            steps=(ExplainedStep("offset", "moved along x by hand", (share, 0.0)),),
            uncertainty_m=math.hypot(estimate.uncertainty_m, reference_estimate.uncertainty_m),
        )


@pytest.fixture(scope="module")
def result() -> Iterator[object]:
    """A 2 s turn with budget = "check" on the reference and three offset simulators, which
    stay registered while the tests run (reading a bundle needs its simulators loaded)."""
    scenario = paper_scenario("short_turn", 10.0, 15.0, duration_s=2.0).replace(budget="check")
    offsets = [Offset("whole", 1.0), Offset("half", 0.5), Offset("broken", None)]
    for simulator in offsets:
        register(simulator)
    try:
        yield run_suite([scenario], simulators=[registered()["reference"], *offsets])
    finally:
        for simulator in offsets:
            unregister(simulator.name)


def test_each_simulators_explanation_is_computed_and_closes_by_the_rule(result: object) -> None:
    (item,) = result.scenarios  # type: ignore[attr-defined]
    whole, half = item.explanations["whole"], item.explanations["half"]
    # Divergence: the offset itself (the same reference run, moved by hand).
    assert whole.divergence_m == pytest.approx((OFFSET_M, 0.0), abs=1e-15)
    # Explaining all of it leaves round-off; half of it leaves the other half, 1 mm.
    assert whole.residual_m < 1e-15 and whole.closed
    assert half.residual_m == pytest.approx(OFFSET_M / 2, rel=1e-12) and not half.closed
    # The tolerance: max(1 um, 10 x hypot(1e-9, the reference's uncertainty)).
    assert half.tolerance_m == max(CLOSURE_FLOOR_M, 10.0 * half.uncertainty_m)
    assert isinstance(item.explanations["broken"], Failure)
    assert "explain raised RuntimeError: explain is broken" in item.explanations["broken"].message
    assert not item.failures  # an explanation that breaks is not a failed simulation


def test_physics_checks_hold_every_explanation_of_a_check_scenario(result: object) -> None:
    checks = {(c.simulator, c.name): c for c in check(result) if c.kind == "physics"}  # type: ignore[arg-type]
    assert checks["whole", "budget closes"].passed
    assert not checks["half", "budget closes"].passed
    assert "residual 1e+03 micrometre > 1 micrometre" in checks["half", "budget closes"].message
    assert not checks["broken", "budget closes"].passed
    counted = coverage(dataclasses.replace(result, checks=check(result)))  # type: ignore[type-var]
    assert counted["whole"]["physics"] == 1


def test_explanations_survive_the_bundle_and_reach_the_report(result: object,
                                                              tmp_path: Path) -> None:  # fmt: skip
    bundle = write_bundle(result, tmp_path / "bundle")  # type: ignore[arg-type]
    (item,) = read_bundle(bundle).scenarios
    (written,) = result.scenarios  # type: ignore[attr-defined]
    assert item.explanations == written.explanations
    report = write_report(read_bundle(bundle), tmp_path / "report")
    text = Path(report).read_text(encoding="utf-8")
    assert "whole's own error budget (closed" in text
    assert "half's own error budget (open: 1 mm unexplained" in text
    assert "broken's own error budget: none, explain raised RuntimeError" in text
    assert np.isfinite(item.explanations["half"].residual_m)
