"""The error budget of a twin with noslip: its "noslip" step (the reference on the noslip law),
its "noslip stopping" step (the twin as run against its noslip converged), where it applies and
where it is named as unexplained."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ddxval import paper_scenario
from ddxval.compare.analysis.budget import (
    CONE_MARGIN,
    budget_stages,
    friction_share_of_cone,
    noslip_outside_cone,
    unexplained_settings,
)
from ddxval.compare.pipeline.suite import run_suite
from ddxval.mjcf.options import MujocoOptions
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import reference_options, simulate_reference
from ddxval.scenario import Scenario

GRAPH = ("rolling_radius", "side_slip", "contact_inertia")
NOSLIP = MujocoOptions(noslip_iterations=10)


def _turn(reference: ReferenceOptions, twin: MujocoOptions = NOSLIP, duration_s: float = 3.0,
          mu: float = 0.6, voltages: tuple[float, float] = (10.0, 15.0)) -> Scenario:  # fmt: skip
    scenario = paper_scenario("noslip", *voltages, mu=mu, duration_s=duration_s)
    return scenario.with_options("reference", reference).with_options("mujoco", twin)


@pytest.mark.parametrize(("reference", "twin", "names", "noslip"), [
    (ReferenceOptions(contact_law="coulomb"), NOSLIP,
     ["reference solver", "linear creep", "rolling radius", "side-slip", "contact inertia",
      "noslip"], True),
    (ReferenceOptions(contact_law="soft"), NOSLIP, ["reference solver", "noslip"], True),
    (ReferenceOptions(contact_law="soft", soft_effects=GRAPH, noslip=True), MujocoOptions(),
     ["reference solver", "noslip", "friction cone", "normal dynamics"], False),
    (ReferenceOptions(contact_law="soft", soft_effects=GRAPH, noslip=True), NOSLIP,
     ["reference solver"], True),
])  # fmt: skip
def test_the_noslip_step_takes_the_reference_to_the_twins_rows(
    reference: ReferenceOptions, twin: MujocoOptions, names: list[str], noslip: bool
) -> None:
    """After the graph's soft effects, the "noslip" step makes the friction rows hard where the
    twin runs noslip (no cone steps follow: the cone law's rows are soft), or soft again where
    the reference ran noslip and the twin does not (the cone steps then follow)."""
    stages = budget_stages(_turn(reference, twin))
    assert [name for name, _ in stages] == names
    last = reference_options(stages[-1][1]) if names[-1] == "noslip" else None
    if last is not None:
        assert last.noslip is noslip and last.soft_effects == GRAPH


def test_a_free_twins_noslip_has_no_step_and_is_named() -> None:
    scenario = _turn(ReferenceOptions(contact_law="coulomb"),
                     MujocoOptions(variant="free", noslip_iterations=10))  # fmt: skip
    assert "noslip" not in [name for name, _ in budget_stages(scenario)]
    assert unexplained_settings(scenario) == ("mujoco.noslip_iterations = 10",)
    planar = _turn(ReferenceOptions(contact_law="coulomb"))
    assert unexplained_settings(planar) == ()


def test_the_noslip_budget_closes_and_its_steps_hold() -> None:
    """A 3 s turn at 10/15 V with the twin's noslip at 10 sweeps (1e-6): the noslip step's
    closed-form prediction (``predict``: the hard rows J nu' + kappa = -B J nu) matches its
    re-simulation; the twin's side takes the noslip's stopping, then the solver's (nothing left:
    one Newton iteration solves a step inside the cone), then dt -> 0; the budget closes."""
    scenario = dataclasses.replace(_turn(ReferenceOptions(contact_law="coulomb")), budget="check")
    (result,) = run_suite([scenario]).scenarios
    budget = result.budget
    assert budget is not None
    steps = {step.name: step for step in budget.steps}
    assert [step.name for step in budget.steps][-4:] == [
        "noslip", "noslip stopping", "MuJoCo solver stopping", "MuJoCo dt -> 0"]
    noslip = steps["noslip"]
    assert noslip.modelled_m > 1e-3 and noslip.prediction_error < 1e-4
    info = result.runs["mujoco"].convergence.info  # type: ignore[union-attr]
    np.testing.assert_allclose(steps["noslip stopping"].modelled_shift_m,
                               (info["noslip_shift_x_m"], info["noslip_shift_y_m"]), rtol=0,
                               atol=0)  # fmt: skip
    assert steps["noslip stopping"].modelled_m > 1e-5
    assert steps["MuJoCo solver stopping"].modelled_m < 1e-12
    assert budget.unexplained == () and budget.closed, budget.residual_m


def test_noslip_where_the_friction_leaves_the_cone_is_named() -> None:
    """At -15/7.5 V on mu = 0.1 the wheels need more than mu N = 2.45 N each (the hard rows'
    forces are not capped; MuJoCo's sweeps cap them at mu f_n): the noslip law does not hold
    there, and the budget names the setting with the share of the cone it would take."""
    law = ReferenceOptions(contact_law="soft", soft_effects=GRAPH, noslip=True)
    skid = _turn(law, duration_s=1.0, mu=0.1, voltages=(-15.0, 7.5))
    aligned = simulate_reference(skid)
    share = friction_share_of_cone(aligned, 0.1)
    assert share > 1.0
    (named,) = noslip_outside_cone(skid, aligned)
    assert named.startswith("mujoco.noslip_iterations = 10 with the friction at")
    assert f"{share:.0%}" in named
    turn = _turn(law, duration_s=1.0)
    aligned = simulate_reference(turn)
    assert friction_share_of_cone(aligned, 0.6) < CONE_MARGIN
    assert noslip_outside_cone(turn, aligned) == ()
