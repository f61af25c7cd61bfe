"""The whole pipeline on the built-in suite: every simulator, metrics, error budgets, checks."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ddxval.compare.analysis.budget import BUDGET_RTOL, compute_budget
from ddxval.compare.inputs.scenario_file import builtin_scenario, builtin_scenarios
from ddxval.compare.outputs.findings import findings
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.pipeline.checks import check
from ddxval.compare.pipeline.results import SuiteResult
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.pipeline.tolerances import BUILTIN_TOLERANCES, load_tolerances
from ddxval.mjcf import build as mjcf_build
from ddxval.mjcf.simulate import mujoco_options as mjcf_options
from ddxval.mjcf.simulate import prepare
from ddxval.mjcf.simulator import MujocoSimulator
from ddxval.mjcf.support import resting_twin
from ddxval.reference.options import SOFT_EFFECTS
from ddxval.reference.simulator import ReferenceSimulator, simulate_reference
from ddxval.scenario import Scenario
from ddxval.soft_contact import lever_load_coefficients
from ddxval.trajectory import Trajectory


@pytest.fixture(scope="module")
def tolerances():
    return load_tolerances(BUILTIN_TOLERANCES, {s.name for s in builtin_scenarios()})


@pytest.fixture(scope="module")
def suite() -> SuiteResult:
    """The built-in suite at its default settings, budgets included (about 25 s here)."""
    return run_suite(builtin_scenarios())


def test_every_builtin_scenario_passes_every_physics_and_regression_check(
    suite: SuiteResult, tolerances
) -> None:
    checks = check(suite, [tolerances])
    assert [c.message for c in checks if not c.passed] == []
    kinds = {c.kind for c in checks}
    assert kinds == {"physics", "regression"}  # no run failed, so no "run" check at all


def test_every_check_budget_closes_below_a_micrometre_inside_the_cone(suite: SuiteResult) -> None:
    # The budget's target: below 1 micrometre on every case inside the friction cone (and here
    # also on the reversal and the slalom); the budget itself allows max(1 um, 10 x its
    # uncertainty), which is what the sliding cases get: MuJoCo's chatter converges slowly.
    # The free chassis end below 1 um too, but their turn's first second leaves up to 1.9 um
    # along the path (MuJoCo ahead by ~1 um/s while the loads first move), below their
    # tolerances of 1.9 and 3 um (10 x uncertainties of 0.19 and 0.30 um).
    sliding = {"low_friction_step", "skid_low_mu", "spin_low_mu", "pgs_skid_low_mu",
               "caps_5_skid_low_mu", "pyramidal_skid_low_mu",
               "cylinder_10_15", "cylinder_spin"}  # the last two: their scrub on the cone
    free = {"free_two_casters_10_15", "free_one_caster_10_15"}
    budgets = [i.budget for i in suite.scenarios if i.scenario.budget == "check"]
    assert len(budgets) == 37 and all(b is not None for b in budgets)
    for budget in budgets:
        assert budget.closed, budget.scenario
        if budget.scenario in sliding:
            assert budget.uncertainty_m <= 1e-4, budget.scenario  # the closure's ceiling: 100 um
            continue
        if budget.scenario in free:
            assert budget.residual_m < 1e-6 and budget.residual_max_m < 2e-6, budget.scenario
            continue
        assert budget.residual_m < 1e-6, budget.scenario
        assert budget.residual_max_m < 1e-6, (
            budget.scenario
        )  # over the whole run, not only at the end


def test_budget_steps_add_up_to_the_divergence(suite: SuiteResult) -> None:
    # gap_k = gap_(k-1) - shift_k, so sum(shifts) = starting gap - residual, as vectors.
    for item in suite.scenarios:
        budget = item.budget
        if budget is None:
            continue
        total = np.sum([step.modelled_shift_m for step in budget.steps], axis=0)
        residual = np.array(budget.steps[-1].remaining_m)
        np.testing.assert_allclose(total + residual, budget.divergence_m, atol=1e-12)


def test_the_paper_law_divergence_is_almost_all_contact_law(suite: SuiteResult) -> None:
    # paper_10_15: the damper S = 14.7 N s/m against MuJoCo's 4863 N s/m creep (a 330x softer
    # contact) explains metres; the rolling radius r - s/2 (s = 0.212 mm, 0.21% of r) over the
    # ~19 m path explains ~0.21% of it, ~40 mm of arc; MuJoCo's dt = 1 ms about a millimetre.
    budget = suite.by_name()["paper_10_15"].budget
    steps = {step.name: step for step in budget.steps}
    assert list(steps) == ["reference solver", "linear creep", "rolling radius", "side-slip",
                           "contact inertia", "friction cone", "normal dynamics",
                           "MuJoCo solver stopping", "MuJoCo dt -> 0"]  # fmt: skip
    # mu = 0.6 keeps both wheels inside the cone: the cone law is the soft law there
    assert steps["friction cone"].modelled_m < 1e-6 and steps["normal dynamics"].modelled_m < 1e-6
    assert steps["linear creep"].modelled_m > 2.0
    assert 0.030 < steps["rolling radius"].modelled_m < 0.045
    assert 0.005 < steps["contact inertia"].modelled_m < 0.02
    assert 5e-4 < steps["MuJoCo dt -> 0"].modelled_m < 2e-3
    assert steps["reference solver"].modelled_m < 1e-5
    # Inside the friction cone every row is in the quadratic zone: MuJoCo's Newton step solves
    # that exactly in one iteration, so stopping "early" costs nothing (floating-point noise).
    assert steps["MuJoCo solver stopping"].modelled_m < 1e-9


def test_a_straight_run_has_no_side_slip_to_explain(suite: SuiteResult) -> None:
    # Equal voltages: omega = 0 throughout, so the lateral creep -v omega / B is zero; what is
    # left is the solver's noise (two models with other state sets, each at rtol 1e-10).
    budget = suite.by_name()["coulomb_10_10"].budget
    steps = {step.name: step for step in budget.steps}
    assert steps["side-slip"].modelled_m < 1e-8 and steps["contact inertia"].modelled_m < 1e-8
    assert steps["side-slip"].predicted_m < 1e-12  # the closed form has no noise


def test_the_free_chassis_is_checked_and_the_skids_are_explained(suite: SuiteResult) -> None:
    # both free budgets close with margin (~0.5 um beside tolerances of 2.95 and 1.92 um), so
    # CI holds them
    for name in ("free_two_casters_10_15", "free_one_caster_10_15"):
        budget = suite.by_name()[name].budget
        assert budget.role == "check" and budget.closed, name
        assert budget.residual_m < 0.5 * budget.tolerance_m, name
    # the skids: the friction cone and the normal dynamics (lift, chatter) explain their
    # divergence; inside the cone (mu = 0.6) neither is re-simulated: both are exactly 0
    for name in ("low_friction_step", "skid_low_mu", "spin_low_mu"):
        skid = suite.by_name()[name].budget
        steps = {step.name: step for step in skid.steps}
        assert skid.role == "check" and skid.closed, name
        assert steps["friction cone"].modelled_m + steps["normal dynamics"].modelled_m > 0, name
    low = suite.by_name()["low_friction_step"].budget
    assert {s.name: s for s in low.steps}["normal dynamics"].modelled_m > 0.1
    assert low.residual_m < 1e-3 < 1.0 < float(np.hypot(*low.divergence_m))
    paper = {s.name: s for s in suite.by_name()["paper_10_15"].budget.steps}
    assert paper["friction cone"].modelled_m == 0.0 == paper["normal dynamics"].modelled_m


def test_the_solver_settings_scenarios_close_on_their_twin_side_steps(suite: SuiteResult) -> None:
    # Noslip (10 sweeps at 1e-6) on the 10/15 V turn: the reference moves onto the hard rows
    # (its closed-form prediction holding), the sweeps' stopping is measured on the twin, and
    # the main solver leaves nothing (one Newton iteration inside the cone). Newton capped at 5
    # and 5 in the skid never needs more than 2 iterations a step there: the twin is the
    # baseline's, bit for bit. PGS in that skid stops far from the exact solve, and the budget
    # still closes, its solver step carrying it.
    named = suite.by_name()
    noslip = {s.name: s for s in named["noslip_10_15"].budget.steps}
    assert noslip["noslip"].modelled_m > 1e-3 and noslip["noslip"].prediction_error < 1e-4
    assert noslip["noslip stopping"].modelled_m > 1e-5
    assert noslip["MuJoCo solver stopping"].modelled_m < 1e-9
    assert "friction cone" not in noslip
    capped, skid = named["caps_5_skid_low_mu"].budget, named["skid_low_mu"].budget
    assert capped.divergence_m == skid.divergence_m
    pgs = {s.name: s for s in named["pgs_skid_low_mu"].budget.steps}
    assert pgs["MuJoCo solver stopping"].modelled_m > 1e-4
    cg = {s.name: s for s in named["cg_10_15"].budget.steps}
    assert 1e-7 < cg["MuJoCo solver stopping"].modelled_m < 1e-4


def test_the_free_chassis_load_split_and_roll_transfer_explain_the_two_caster_gap(
    suite: SuiteResult,
) -> None:
    # Before these steps 6.85 mm were left open (the planar twin's steps alone). The casters
    # take over half the weight, so each wheel sinks 0.111 mm, not 0.212: the lever r - s/2
    # grows by 50 um, 0.1% of r, and the robot runs ~0.1% further along its ~20 m path (16 mm
    # with the creep's change): "chassis load split". Turning, the outer wheel carries
    # dN = (m h v + I_spin (w1 + w2)) omega / l ~ 2.5 N more than the inner: its lever shrinks
    # by rho_N dN / 2 (~5.6 um), the inner's grows by as much, so the yaw rate drops by
    # dw = (w2 drho2 - w1 drho1) / (2 l) ~ 8e-4 rad/s: "roll load transfer".
    item = suite.by_name()["free_two_casters_10_15"]
    budget = item.budget
    steps = {step.name: step for step in budget.steps}
    names = [step.name for step in budget.steps]
    assert names.index("chassis load split") + 1 == names.index("roll load transfer")
    for name in ("chassis load split", "roll load transfer"):
        assert steps[name].prediction_checked and steps[name].prediction_holds, name
    assert 10e-3 < steps["chassis load split"].modelled_m < 25e-3
    # The roll step's heading shift against MuJoCo's own measured load transfer: the kinematic
    # integral of dw over the run (each lever from its measured load, rho_N and rho_NN of
    # ddxval.soft_contact.lever_load_coefficients, checked by hand in test_free_chassis). The
    # yaw follows a lever change with the chassis' own lag (about 0.7 s here), so the
    # reference's heading moves about dw * 0.7 s less than the integral: within 10%.
    mujoco = item.trajectory("mujoco")
    support = resting_twin(item.scenario.parameters, mjcf_options(item.scenario)).wheel_support
    options = mjcf_options(item.scenario)
    rho_n, rho_nn = lever_load_coefficients(options.soft_constraint, support, 0.05,
                                            item.scenario.parameters.friction_coefficient)
    shares = np.array([-0.5, 0.5])[:, None] * (mujoco.N2 - mujoco.N1)
    lever = rho_n * shares + rho_nn * shares**2
    yaw_rate = (mujoco.w2 * lever[1] - mujoco.w1 * lever[0]) / (2 * 0.15)
    before = budget.steps[names.index("roll load transfer") - 1].heading_gap_rad
    shift = steps["roll load transfer"].heading_gap_rad - before
    assert shift == pytest.approx(-np.trapezoid(yaw_rate, mujoco.t), rel=0.1)
    # What is left after the free chassis' later steps (test_free_chassis) is ~0.5 um, 0.01%
    # of what was open, and the budget closes ("check").
    assert budget.residual_m < 0.0002 * 6.85e-3 and budget.closed
    assert abs(budget.steps[-1].heading_gap_rad) < 1e-4
    # One caster: the same steps move it by ~15 and ~10 mm; the CM 0.1 m ahead of the axle
    # turns it at 1.114 rad/s instead of 1.386 (test_free_chassis: its steady circle by hand),
    # the 1.5 m of its divergence, all but 0.1 mm of it explained by "centre of mass offset";
    # the pitch load transfer and the steps after it close it to ~0.5 um.
    one = suite.by_name()["free_one_caster_10_15"].budget
    offset = {step.name: step for step in one.steps}["centre of mass offset"]
    assert offset.prediction_checked and offset.prediction_holds
    assert offset.modelled_m > 1.0 > 1e-4 > 2e-6 > one.residual_m and one.closed


def test_divergences_stand_beside_each_simulators_own_noise(suite: SuiteResult) -> None:
    for item in suite.scenarios:
        for simulator in suite.simulators:
            assert set(item.runs[simulator].uncertainty) == set(item.comparisons["mujoco"].metrics)
    paper = suite.by_name()["paper_10_15"]
    noise = max(paper.uncertainty(s, "position_error_final_m") for s in suite.simulators)
    assert paper.comparisons["mujoco"].metrics["position_error_final_m"] > 10 * noise
    # MuJoCo's uncertainty is its distance from its own dt -> 0 limit: the budget's dt step
    budget_dt = paper.budget.steps[-1].modelled_m
    assert paper.uncertainty("mujoco", "position_error_final_m") == pytest.approx(budget_dt)


def test_spin_in_place_drift_per_path_length_does_not_apply(suite: SuiteResult) -> None:
    comparison = suite.by_name()["spin_in_place"].comparisons["mujoco"]
    assert "drift_per_path_length" in comparison.not_applicable
    assert np.isnan(comparison.metrics["drift_per_path_length"])


def test_findings_come_from_budgets_groups_and_baselines(suite: SuiteResult) -> None:
    sentences = findings(suite)
    named = suite.by_name()
    # a budget's sentence carries its divergence, every step's shift and the residual
    budget = named["paper_10_15"].budget
    (paper,) = [s for s in sentences if s.startswith("paper_10_15: of the")]
    assert paper.startswith(f"paper_10_15: of the {format_length(np.hypot(*budget.divergence_m))}")
    for step in budget.steps:
        if step.modelled_m >= 1e-7:
            assert f"{format_length(step.modelled_m)} from {step.name}" in paper
    assert paper.endswith("closed.")
    # a group's sentence: the largest distance between its members' MuJoCo runs, and what varies
    members = [i for i in suite.scenarios if i.scenario.group == "paper_mu_sweep"]
    assert sorted(i.scenario.friction_coefficient for i in members) == [0.5, 0.6, 0.7, 0.8]
    spread = max(
        float(np.max(np.hypot(a.trajectory("mujoco").x - b.trajectory("mujoco").x,
                              a.trajectory("mujoco").y - b.trajectory("mujoco").y)))
        for a in members for b in members
    )  # fmt: skip
    (mu_sweep,) = [s for s in sentences if s.startswith("group paper_mu_sweep") and "mujoco's" in s]
    assert "varying mu" in mu_sweep and f"at most {spread * 1000:.3g} mm" in mu_sweep
    # MuJoCo's trajectories hardly move with mu: no wheel slips (J / r^2 = 80 kg per wheel keeps
    # the traction needed near 1 N, far below mu N >= 12 N)
    assert spread < 1e-6
    # a baseline's sentence says what changed, and only that: the baseline leaves MuJoCo's
    # options at their defaults (planar, two casters), which the variant writes out
    (free,) = [s for s in sentences if s.startswith("free_one_caster_10_15 against its baseline")]
    assert "(mujoco.casters 2 -> 1; mujoco.variant planar -> free)" in free


def test_the_pyramids_closed_form_shift_is_the_twins_own(suite: SuiteResult) -> None:
    # Inside the cone the pyramid is the linear law with the pyramid's sink, rolling radius,
    # creep and contact mass (ddxval.soft_contact, tested against MuJoCo's rows), so the closed
    # form's shift of the final position from the elliptic cone's must be what the twin itself
    # does: the dt -> 0 estimates of pyramidal_defaults_10_15 and of its baseline coulomb_10_15
    # (the same turn on the elliptic cone, at 1 ms and implicitfast; each budget closes at a
    # few nm). 23.3 mm at 20 s.
    from ddxval.compare.analysis.cone_effect import pyramid_effect

    named = suite.by_name()
    pyramid, ellipse = named["pyramidal_defaults_10_15"], named["coulomb_10_15"]
    effect = pyramid_effect(pyramid.scenario, pyramid.trajectory("mujoco"))
    twins = [item.runs["mujoco"].convergence.converged.final_position_m  # type: ignore[union-attr]
             for item in (pyramid, ellipse)]  # fmt: skip
    assert np.allclose(effect.total_shift_m, twins[0] - twins[1], rtol=0, atol=1e-8)
    assert np.hypot(*effect.total_shift_m) == pytest.approx(0.0233, abs=1e-4)
    sentences = findings(suite)
    (sentence,) = [s for s in sentences if s.startswith("pyramidal_defaults_10_15: MuJoCo's")]
    assert f"all of them by {format_length(float(np.hypot(*effect.total_shift_m)), 3)}" in sentence


def test_a_twin_changed_behind_the_budgets_back_leaves_it_open(
    tolerances, monkeypatch: pytest.MonkeyPatch
) -> None:
    # solref 0.01 instead of 0.02 in the MJCF only (the options still say 0.02): the sink drops
    # about 4x and the creep stiffens about 2x; the budget aligns the reference to the options,
    # as it must, so it stays open and the physics check fails.
    original = mjcf_build._set_wheel_geom

    def stiffer(geom, parameters, options):  # type: ignore[no-untyped-def]
        original(geom, parameters, options)
        geom.solref = [0.01, 1.0]

    monkeypatch.setattr(mjcf_build, "_set_wheel_geom", stiffer)
    prepare.cache_clear()
    try:
        result = run_suite([builtin_scenario("coulomb_10_15")])
    finally:
        prepare.cache_clear()
    budget = result.scenarios[0].budget
    assert not budget.closed and budget.residual_m > 1e-3
    failed = [c for c in check(result) if not c.passed]
    assert any(c.name == "budget closes" and c.kind == "physics" for c in failed)


class _StrongerMotorTwin(MujocoSimulator):
    """The twin with 10% more motor constant: U k / (R B + k^2) rises by 6.3%."""

    def simulate_batch(self, scenarios):  # type: ignore[no-untyped-def]
        return super().simulate_batch([_stronger(s) for s in scenarios])

    def convergence(self, scenarios, trajectories):  # type: ignore[no-untyped-def]
        return super().convergence([_stronger(s) for s in scenarios], trajectories)


def _stronger(s: Scenario) -> Scenario:
    k = s.parameters.motor_constant_Nm_per_A
    return s.replace(parameters=s.parameters.replace(motor_constant_Nm_per_A=1.1 * k))


def test_a_wrong_motor_constant_in_the_twin_fails_physics_and_regression(tolerances) -> None:
    scenario = builtin_scenario("coulomb_10_15")
    result = run_suite([scenario], simulators=[ReferenceSimulator(), _StrongerMotorTwin()])
    failed = {(c.kind, c.name) for c in check(result, [tolerances]) if not c.passed}
    assert ("physics", "budget closes") in failed
    assert ("regression", "position_error_final_m") in failed


class _HeavyRotorReference(ReferenceSimulator):
    """The reference with a 50% heavier rotor than the parameters say."""

    def simulate(self, scenario: Scenario) -> Trajectory:
        p = scenario.parameters
        return simulate_reference(scenario.replace(parameters=p.replace(rotor_inertia_kg_m2=0.3)))


def test_a_wrong_inertia_in_the_reference_fails_the_budgets_prediction(tolerances) -> None:
    # The budget re-simulates the reference from the scenario's parameters; a reference that is
    # not that model shows up in the solver step, as a shift its own convergence did not predict.
    scenario = builtin_scenario("coulomb_10_10")
    result = run_suite([scenario], simulators=[_HeavyRotorReference(), MujocoSimulator()])
    failed = [c for c in check(result, [tolerances]) if not c.passed]
    assert any(c.name == "prediction: reference solver" for c in failed)
    assert any(c.kind == "regression" for c in failed)


def test_budget_runs_are_tight_and_the_aligned_reference_is_the_soft_law(
    suite: SuiteResult,
) -> None:
    # Inside the cone (mu = 0.6, no wheel near mu N) the cone steps are not re-simulated: the
    # aligned reference is the soft law up to contact inertia; a skid's runs every effect.
    aligned = suite.by_name()["coulomb_10_15"].budget.aligned
    assert aligned.simulator == "reference_aligned"
    assert aligned.info["contact_law"] == "soft" and aligned.info["rtol"] == BUDGET_RTOL
    inside = [e for e in SOFT_EFFECTS if e not in ("friction_cone", "normal_dynamics")]
    assert aligned.info["soft_effects"] == ", ".join(inside)
    skid = suite.by_name()["skid_low_mu"].budget.aligned
    assert skid.info["soft_effects"] == ", ".join(SOFT_EFFECTS)


def test_compute_budget_uses_the_runs_it_is_given(suite: SuiteResult) -> None:
    # Recomputing from the suite's own runs gives the same budget (no hidden state).
    item = suite.by_name()["coulomb_8_12"]
    runs = item.runs
    again = compute_budget(item.scenario, runs["reference"].trajectory,
                           runs["reference"].convergence, runs["mujoco"].trajectory,
                           runs["mujoco"].convergence)  # fmt: skip
    assert dataclasses.replace(again, aligned=item.budget.aligned) == item.budget


def test_the_twins_torsional_and_rolling_friction_are_budget_steps(suite: SuiteResult) -> None:
    # condim 4 and 6 on the 10/15 V turn: the torsional row saturates (the yaw rate, ~1 rad/s,
    # is above the 0.36 rad/s where its damper reaches mu_s N), so its step is the cone law's,
    # without a closed form; on the slow turn (yaw rate 0.1 rad/s, wheels at 14 rad/s, below
    # the rolling damper's 18 rad/s) both rows stay dampers and their steps are predicted.
    named = suite.by_name()
    for name, rows in (("condim4_10_15", ["torsional friction"]),
                       ("condim6_10_15", ["torsional friction", "rolling friction"])):  # fmt: skip
        steps = {s.name: s for s in named[name].budget.steps}
        assert [n for n in steps if n.endswith("friction")] == rows
        assert all(steps[n].predicted_shift_m is None for n in rows)
        assert steps["torsional friction"].modelled_m > 0.5  # the turn braked: 686 mm
    slow = {s.name: s for s in named["condim6_slow_turn"].budget.steps}
    for row in ("torsional friction", "rolling friction"):
        assert slow[row].prediction_checked and slow[row].prediction_holds, row
    assert slow["torsional friction"].modelled_m > 0.3  # the turn a quarter slower
    # In words: the torsional damper B/R_s = B (mu_s / mu)^2 / R_f = 105.26 x 6.94e-5 / 0.02165
    # = 0.338 N m s/rad (R_f as MuJoCo's efc_R reports it at rest), its cap mu_s m g / 2 =
    # 0.005 x 24.525 = 0.123 N m, its step's shift.
    sentences = findings(suite)
    (torsional,) = [s for s in sentences
                    if s.startswith("condim6_10_15: MuJoCo's torsional friction")]  # fmt: skip
    shift = {s.name: s for s in named["condim6_10_15"].budget.steps}["torsional friction"]
    assert "0.338 N m s/rad" in torsional and "mu_s N = 0.123 N m" in torsional
    assert torsional.endswith(f"final position by {format_length(shift.modelled_m)}.")
    assert "rad less by the end" in torsional  # it brakes the turn
    # on the cone the torques' share of the projection carries load: the wheels sink less
    assert any(s.startswith("condim6_10_15: on the cone") for s in sentences)
    assert any(s.startswith("condim6_slow_turn: MuJoCo's rolling friction") for s in sentences)
