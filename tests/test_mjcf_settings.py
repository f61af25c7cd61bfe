"""The MuJoCo settings a user picks (cone, wheel shape, condim and its frictions, solver and its
caps) as sweep axes, in the convergence estimate's exact solves and in the budget's refusals."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ddxval import paper_scenario
from ddxval.compare.analysis.budget import Budget, BudgetStep, unexplained_settings
from ddxval.compare.inputs.scenario_file import load_scenario_file
from ddxval.compare.sweeps.spec import load_sweep
from ddxval.errors import ParameterError
from ddxval.mjcf import simulate
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import mujoco_options
from ddxval.mjcf.simulator import (
    EXACT_ITERATIONS,
    EXACT_LS_ITERATIONS,
    EXACT_TOLERANCE,
    SIMULATOR,
    exact_solver,
    solves_exactly,
)
from ddxval.scenario import Scenario

SWEEP = """
[sweep]
name = "settings"

[base]
name = "base"
duration_s = 1.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }

[grid]
"mujoco.cone" = { values = ["elliptic", "pyramidal"] }
"mujoco.wheel_geometry" = { values = ["sphere", "cylinder", "capsule", "ellipsoid"] }
"mujoco.condim" = { values = [3, 6] }
"mujoco.solver" = { values = ["newton", "pgs"] }
"mujoco.iterations" = { values = [5, 100] }
"mujoco.torsional_friction_m" = { values = [0.005, 0.05] }
"""


def test_every_new_setting_is_a_sweep_axis(tmp_path: Path) -> None:
    """The grid is the product of its axes (2 x 4 x 2 x 2 x 2 x 2 = 128 points), and every
    point's scenario carries its coordinates as its MuJoCo options."""
    path = tmp_path / "s.toml"
    path.write_text(SWEEP)
    spec = load_sweep(path)
    assert spec.size == 128
    seen = set()
    for point in spec.points():
        assert point.scenario is not None
        options = mujoco_options(point.scenario)
        values = tuple(getattr(options, axis.removeprefix("mujoco."))
                       for axis in point.coordinates)  # fmt: skip
        assert values == tuple(point.coordinates.values())
        seen.add(values)
    assert len(seen) == 128


@pytest.mark.parametrize(("axis", "values", "fragment"), [
    ("mujoco.condim", "[3, 4.0]", "an integer"),
    ("mujoco.iterations", "[5, 0]", ">= 1"),
    ("mujoco.cone", '["elliptic", "square"]', "'elliptic', 'pyramidal'"),
    ("mujoco.solver", "[1, 2]", "a string"),
])  # fmt: skip
def test_bad_axis_values_are_refused_naming_the_axis(tmp_path: Path, axis: str, values: str,
                                                     fragment: str) -> None:  # fmt: skip
    text = SWEEP.split("[grid]")[0] + f'[grid]\n"{axis}" = {{ values = {values} }}\n'
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as caught:
        load_sweep(path)
    assert axis in str(caught.value) and fragment in str(caught.value)


@pytest.mark.parametrize(("setting", "named"), [
    ('variant = "free", wheel_geometry = "capsule"',
     "mujoco.wheel_geometry = 'capsule' on the free chassis"),
    ('wheel_geometry = "cylinder", condim = 4', "mujoco.wheel_geometry = 'cylinder' with this"),
    ('variant = "free", condim = 4', "mujoco.condim = 4"),
    ('variant = "free", noslip_iterations = 10', "mujoco.noslip_iterations = 10"),
    ('condim = 6, noslip_iterations = 10', "mujoco.noslip_iterations = 10"),
    ('cone = "pyramidal", variant = "free"', "mujoco.cone = 'pyramidal'"),
])  # fmt: skip
def test_a_check_budget_is_refused_where_no_step_models_a_setting(tmp_path: Path, setting: str,
                                                                  named: str) -> None:  # fmt: skip
    """``budget = "check"`` must be able to close; ``report`` shows how far it gets. The
    settings here are ones no step models: on the free chassis a shaped wheel's points move
    with its roll, its condim's rows and its noslip have other Jacobians; two-point wheels'
    rows carry no torsional row; noslip is a one-point condim-3 contact's."""
    text = f"""
[[scenario]]
name = "user"
duration_s = 2.0
budget = "check"
left_voltage = {{ type = "constant", voltage_V = 10.0 }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}
mujoco = {{ {setting} }}
"""
    path = tmp_path / "s.toml"
    path.write_text(text)
    with pytest.raises(ParameterError) as caught:
        load_scenario_file(path)
    message = str(caught.value)
    assert "budget = 'check'" in message and named in message and str(path) in message
    path.write_text(text.replace('"check"', '"report"'))
    (scenario,) = load_scenario_file(path)
    assert any(named in entry for entry in unexplained_settings(scenario))


def test_the_pyramidal_cone_is_explained_on_the_planar_twin_only() -> None:
    """The budget models the pyramid on the planar chassis (its cone law's); on the built-in
    free chassis the casters' rest and the load transfers are derived for the elliptic cone's
    normal, and the line says so."""
    scenario = paper_scenario("p", 10, 15)
    planar = scenario.with_options("mujoco", MujocoOptions(cone="pyramidal"))
    free = scenario.with_options("mujoco", MujocoOptions(cone="pyramidal", variant="free"))
    assert unexplained_settings(planar) == ()
    (line,) = unexplained_settings(free)
    assert line.startswith("mujoco.cone = 'pyramidal' on the built-in free chassis")


def test_solver_settings_alone_need_no_new_step() -> None:
    """Solver, caps and tolerance are explained by the solver-stopping step: nothing is left
    unexplained, and the twin's default settings are MuJoCo's solve to round-off's caps."""
    options = MujocoOptions(solver="cg", iterations=5, ls_iterations=5, tolerance=1e-6)
    assert unexplained_settings(paper_scenario("p", 10, 15).with_options("mujoco", options)) == ()
    exact = exact_solver(options)
    assert (exact.solver, exact.tolerance, exact.iterations, exact.ls_iterations) == (
        "newton", EXACT_TOLERANCE, EXACT_ITERATIONS, EXACT_LS_ITERATIONS)
    assert solves_exactly(exact) and not solves_exactly(options)
    assert (MujocoOptions().iterations, MujocoOptions().ls_iterations) == (
        EXACT_ITERATIONS, EXACT_LS_ITERATIONS)
    assert exact_solver(MujocoOptions(iterations=300)).iterations == 300  # never lowered


def test_an_open_budget_names_the_setting_no_step_models() -> None:
    aligned = simulate(paper_scenario("tiny", 10.0, 10.0, duration_s=0.01))
    step = BudgetStep("linear creep", (0.5, 0.0), (0.5, 0.0), (1e-3, 0.0), 1e-3, 0.0, 0.0)
    budget = Budget("s", "report", (1.0, 0.0), (step,), 1e-3, 1e-7, aligned,
                    unexplained=("mujoco.cone = 'pyramidal'",))  # fmt: skip
    assert not budget.closed
    assert budget.largest_open_cause == "a setting no step models: mujoco.cone = 'pyramidal'"


def test_the_convergence_estimate_reports_the_shift_of_a_capped_solver() -> None:
    """A skid (-15/7.5 V at mu = 0.1, where Newton takes several iterations a step) on PGS capped
    at 3 iterations: the estimate's solver shift is the twin as run minus the same twin with
    every step solved to round-off at the same dt (run here directly)."""
    scenario = paper_scenario("capped", -15.0, 7.5, mu=0.1, duration_s=0.3)
    capped = scenario.with_options("mujoco", MujocoOptions(solver="pgs", iterations=3))
    twin = simulate(capped)
    exact = simulate(scenario.with_options("mujoco", dataclasses.replace(
        MujocoOptions(), tolerance=EXACT_TOLERANCE)))  # fmt: skip
    (estimate,) = SIMULATOR.convergence([capped], [twin])
    shift = np.array([estimate.info["solver_shift_x_m"], estimate.info["solver_shift_y_m"]])
    np.testing.assert_allclose(shift, twin.final_position_m - exact.final_position_m,
                               rtol=0, atol=1e-15)  # fmt: skip
    assert np.hypot(*shift) > 1e-9  # three PGS iterations do not solve a skid's steps


def _solver_shift_m(scenario: Scenario, options: MujocoOptions) -> float:
    """The budget's "MuJoCo solver stopping" shift of ``scenario`` on a twin with ``options``."""
    capped = scenario.with_options("mujoco", options)
    (estimate,) = SIMULATOR.convergence([capped], [simulate(capped)])
    return float(np.hypot(estimate.info["solver_shift_x_m"], estimate.info["solver_shift_y_m"]))


def test_the_solver_step_vanishes_where_one_newton_step_solves_the_problem() -> None:
    """Inside the friction cone every row of a step is in its quadratic zone, so the step's
    cost (the Gauss term plus the rows' quadratics) is a quadratic in qacc: one Newton step,
    its line search exact on a quadratic at its first evaluation, minimises it. Newton capped at
    one iteration and one line-search iteration then leaves nothing to the solver step (round-
    off over 1 s of a 10/15 V turn), while CG's first iteration (a steepest-descent step) does.
    In a skid the cone's middle zone is not quadratic: the same Newton cap stops short."""
    turn = paper_scenario("turn", 10.0, 15.0, duration_s=1.0)
    one = MujocoOptions(iterations=1, ls_iterations=1)
    assert _solver_shift_m(turn, one) < 1e-12
    assert _solver_shift_m(turn, MujocoOptions(solver="cg", iterations=1)) > 1e-7
    skid = paper_scenario("skid", -15.0, 7.5, mu=0.1, duration_s=1.0)
    assert _solver_shift_m(skid, one) > 1e-7
