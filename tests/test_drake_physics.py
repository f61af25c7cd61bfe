"""The Drake twin against hand-derived numbers: sink, rolling radius, wheel speeds, symmetry.

Skipped where pydrake is not importable (Python 3.11, or the ``drake`` extra not installed).
Paper parameters throughout: L = 0.05 H, R = 0.5 ohm, k = 0.1 N m/A, J = 0.2 kg m^2,
B = 0.1 N m s/rad, r = 0.05 m, m = 5 kg, l = 0.15 m, g = 9.81 m/s^2; Drake defaults
k_c = 5e5 N/m (contact stiffness), v_s = 1e-4 m/s, dt = 1 ms.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

if sys.version_info < (3, 12):
    pytest.skip("Drake needs Python >= 3.12 (no 3.11 wheel)", allow_module_level=True)
pytest.importorskip("pydrake", reason="pydrake is not installed: pip install -e '.[drake]'")

from pydrake.systems.analysis import Simulator
from pydrake.trajectories import PiecewisePolynomial

from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.scenario import Scenario, paper_scenario
from ddxval.trajectory import Trajectory
from ddxval.voltage import Constant, Sine
from ddxval_drake import contact
from ddxval_drake.budget import straight_budget
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import prepare, simulate
from ddxval_drake.simulator import SIMULATOR

# Free-running wheel speed U k / (R B + k^2) = 10 * 0.1 / (0.05 + 0.01) = 16.6667 rad/s at 10 V.
FREE_SPEED_10V = 10.0 * 0.1 / (0.5 * 0.1 + 0.1**2)
# Static sink per wheel: m g / (2 k_c) = 5 * 9.81 / (2 * 5e5) = 4.905e-5 m.
SINK_M = 5.0 * 9.81 / (2.0 * 5.0e5)


def sap_damping(dt: float) -> float:
    """SAP's stopping tolerance as a wheel damping (``ddxval_drake.contact`` item 4), by hand:
    eps_r (2 (J + dt B) + m r_e^2) / (2 dt), r_e = r - sink/2 = 0.0499755 m, eps_r = 1e-6."""
    r_e = 0.05 - SINK_M / 2.0
    return 1e-6 * (2.0 * (0.2 + dt * 0.1) + 5.0 * r_e**2) / (2.0 * dt)


def floor_speed(dt: float) -> float:
    """Steady straight-line wheel speed at 10 V: torque balance k (U - k w)/R = (B + B_sap) w."""
    return (0.1 * 10.0 / 0.5) / (0.1**2 / 0.5 + 0.1 + sap_damping(dt))


def straight(dt: float) -> Trajectory:
    scenario = paper_scenario("straight_10_10", 10.0, 10.0)
    return simulate(scenario.with_options("drake", DrakeOptions(time_step_s=dt)))


@pytest.fixture(scope="module")
def straight_1ms() -> Trajectory:
    return straight(0.001)


@pytest.fixture(scope="module")
def straight_2ms() -> Trajectory:
    return straight(0.002)


def test_sink_is_the_load_over_the_stiffness() -> None:
    # Hunt & Crossley at rest: k_c x = m g / 2 per wheel, whatever the dissipation and dt.
    for stiffness, dissipation, approximation in ((5.0e5, 50.0, "lagged"), (2.0e5, 0.0, "similar")):
        options = DrakeOptions(
            point_contact_stiffness_N_m=stiffness,
            hunt_crossley_dissipation_s_m=dissipation,
            contact_approximation=approximation,
        )
        rest = Scenario("rest", 0.05, Constant(0.0), Constant(0.0), options={"drake": options})
        run = simulate(rest)
        expected = 5.0 * 9.81 / (2.0 * stiffness)
        assert run.extras["sink1_m"][0] == pytest.approx(expected, rel=1e-6)
        assert run.extras["sink2_m"][-1] == pytest.approx(expected, rel=1e-6)
        assert run.extras["z_m"][-1] == pytest.approx(-expected, rel=1e-6)
        # Each wheel carries half the weight, m g / 2 = 24.525 N.
        assert run.N1[-1] == pytest.approx(24.525, rel=1e-6)
        assert run.N2[-1] == pytest.approx(24.525, rel=1e-6)
        assert contact.sink_m(PAPER_PARAMETERS, options) == pytest.approx(expected, rel=1e-12)


def test_wheels_in_the_air_reach_the_free_running_speed() -> None:
    # No contact constraint, so SAP returns the free motion and nothing but B resists: the
    # motor's steady state k (U - k w) / R = B w, i.e. w = U k / (R B + k^2). After 20 s the
    # slow mode (J R / (R B + k^2) = 1.67 s) has decayed by exp(-12) = 6e-6.
    twin, settled = prepare(PAPER_PARAMETERS, DrakeOptions())
    twin.voltages.UpdateTrajectory(PiecewisePolynomial(np.full((2, 1), 10.0)))
    context = settled.Clone()
    plant_context = twin.plant.GetMyContextFromRoot(context)
    twin.plant.GetJointByName("z").set_translation(plant_context, 1.0e4)
    simulator = Simulator(twin.diagram, context)
    simulator.AdvanceTo(20.0)
    for side in ("left", "right"):
        joint = twin.plant.GetJointByName(f"wheel_{side}")
        assert joint.get_angular_rate(plant_context) == pytest.approx(FREE_SPEED_10V, rel=2e-5)


def test_straight_run_settles_where_saps_tolerance_freezes_it(straight_1ms: Trajectory) -> None:
    run = straight_1ms
    expected = floor_speed(0.001)  # 16.6381 rad/s: 0.17% under 16.6667
    deficit = FREE_SPEED_10V - expected
    assert deficit / FREE_SPEED_10V == pytest.approx(0.0017, abs=0.0001)
    for w in (run.w1[-1], run.w2[-1]):
        assert abs(w - expected) < 0.04 * deficit
    assert contact.steady_wheel_speed_rad_s(PAPER_PARAMETERS, DrakeOptions(), 10.0) == (
        pytest.approx(expected, rel=1e-12)
    )


def test_the_loss_halves_when_the_time_step_doubles(straight_2ms: Trajectory) -> None:
    # B_sap ~ 1/dt: at 2 ms the wheels freeze half as far from 16.6667 rad/s (16.6523).
    run = straight_2ms
    expected = floor_speed(0.002)
    deficit = FREE_SPEED_10V - expected
    assert abs(run.w1[-1] - expected) < 0.04 * deficit


def test_straight_run_rolls_on_the_mid_penetration_radius(straight_1ms: Trajectory) -> None:
    run = straight_1ms
    # The contact point sits half-way into the sink: v = w (r - sink/2) with no slip.
    rolling_radius = 0.05 - SINK_M / 2.0
    assert run.v[-1] / run.w1[-1] == pytest.approx(rolling_radius, rel=1e-6)
    assert run.extras["rolling_radius1_m"][-1] == pytest.approx(rolling_radius, rel=1e-6)
    # Nominal-r slip is then w sink / 2 > 0 without sliding.
    assert run.slip1[-1] == pytest.approx(run.w1[-1] * SINK_M / 2.0, rel=1e-3)
    # Distance: x(20) = integral of v; v is within 1% of r_e w_steady after 10 s, so x lies
    # between the never-accelerating bound and r_e w_steady * 20 s.
    assert 0.5 * rolling_radius * floor_speed(0.001) * 20.0 < run.x[-1]
    assert run.x[-1] < rolling_radius * floor_speed(0.001) * 20.0


def test_symmetric_voltages_drive_straight(straight_1ms: Trajectory) -> None:
    run = straight_1ms
    # Mirror symmetry about the x axis: no yaw, no lateral motion, equal wheels.
    assert np.max(np.abs(run.theta)) < 1e-12
    assert np.max(np.abs(run.theta_dot)) < 1e-12
    assert np.max(np.abs(run.y)) < 1e-12
    np.testing.assert_allclose(run.w1, run.w2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(run.i1, run.i2, rtol=1e-12, atol=1e-12)


def test_currents_sit_at_the_motors_fixed_point(straight_1ms: Trajectory) -> None:
    run = straight_1ms
    # i+ = a i + (1 - a)(U - k w)/R has the fixed point i = (U - k w)/R for w held.
    assert run.i1[-1] == pytest.approx((10.0 - 0.1 * run.w1[-1]) / 0.5, rel=1e-6)
    # At rest the current is 0; straight and steady, the wheels push no net force.
    assert run.i1[0] == pytest.approx(0.0, abs=1e-9)
    assert abs(run.F1[-1]) < 0.01


def test_opposite_voltages_spin_in_place_anticlockwise() -> None:
    # U1 = -U2: the centre of mass stays put by symmetry; U2 > U1 turns anticlockwise, and the
    # rolling kinematics with creep give theta_dot = (v2 - v1) / (2 l), each wheel centre
    # moving at v_n = r_e w_n - F_n / c (the traction F_n needs a sliding speed F_n / c,
    # c = mu N / v_s = 147150 N s/m).
    spin = paper_scenario("spin", -5.0, 5.0, duration_s=1.0)
    run = simulate(spin)
    assert np.max(np.hypot(run.x, run.y)) < 1e-9
    assert run.theta[-1] > 0.0
    rolling_radius = 0.05 - SINK_M / 2.0
    creep = 147150.0
    v1 = rolling_radius * run.w1[-1] - run.F1[-1] / creep
    v2 = rolling_radius * run.w2[-1] - run.F2[-1] / creep
    assert run.theta_dot[-1] == pytest.approx((v2 - v1) / (2.0 * 0.15), rel=1e-5)


def test_creep_is_a_linear_damper_of_slope_mu_n_over_vs() -> None:
    # gamma_t/dt ~ mu N v_t / v_s for v_t << v_s: 0.6 * 24.525 / 1e-4 = 147150 N s/m.
    assert contact.creep_damping_N_s_per_m(PAPER_PARAMETERS, DrakeOptions()) == pytest.approx(
        147150.0, rel=1e-12
    )
    # Accelerating from rest, each wheel's traction F and its sliding speed at the contact
    # point, r_e w - v, follow that slope (after the first motor time constant, when v_t is
    # steady over a step; the forces are those of the step that produced the sample).
    run = simulate(paper_scenario("launch", 10.0, 10.0, duration_s=0.5))
    rolling_radius = run.extras["rolling_radius1_m"]
    sliding = rolling_radius * run.w1 - run.v
    k = np.searchsorted(run.t, 0.3)
    assert run.F1[k] == pytest.approx(147150.0 * sliding[k], rel=0.02)


def test_time_step_must_divide_the_sample_times() -> None:
    scenario = paper_scenario("odd", 1.0, 1.0, duration_s=0.1)
    with pytest.raises(ParameterError, match="time_step_s"):
        simulate(scenario.with_options("drake", DrakeOptions(time_step_s=0.003)))


def test_convergence_reports_the_order_and_an_estimate() -> None:
    scenario = paper_scenario("short", 8.0, 12.0, duration_s=1.0)
    nominal = SIMULATOR.simulate(scenario)
    (estimate,) = SIMULATOR.convergence([scenario], [nominal])
    assert not isinstance(estimate, Exception)
    assert estimate.converged.t.shape == nominal.t.shape
    assert math.isfinite(float(estimate.info["observed_order"]))
    assert math.isfinite(estimate.uncertainty_m)
    # While accelerating the 1/dt freeze has not set in: first order, C dt with C fixed, so
    # the estimate lies about one dt-step correction from the run (|y(dt) - y(dt/2)| ~ C dt/2).
    gap = np.linalg.norm(estimate.converged.final_position_m - nominal.final_position_m)
    assert gap < 0.01


@pytest.fixture(scope="module")
def reference_10_10() -> Trajectory:
    from ddxval.reference.options import ReferenceOptions
    from ddxval.reference.simulator import SIMULATOR as REFERENCE

    coulomb = ReferenceOptions(contact_law="coulomb", slip_scale_m_s=0.01, method="BDF")
    return REFERENCE.simulate(
        paper_scenario("straight_10_10", 10.0, 10.0).with_options("reference", coulomb)
    )


def test_straight_budget_steps_match_their_hand_derivations() -> None:
    budget = straight_budget(PAPER_PARAMETERS, DrakeOptions(), 10.0, 20.0, 0.01)
    x, v = budget.reference.x_m, budget.reference.v_m_s
    # Creep: each wheel's traction impulse over the run is m v / 2, and it slips F / c while
    # pushing, so a stiffer creep gains (m v / 2)(1/c_ref - 1/c_drake) of distance:
    # 2.5 * 0.8333 * (1/1471.5 - 1/147150) = 1.40 mm.
    creep = 2.5 * v * (1.0 / 1471.5 - 1.0 / 147150.0)
    assert budget.creep_m == pytest.approx(creep, rel=0.01)
    # Rolling radius: every metre is rolled on r - sink/2, 0.049% short: -x sink / (2 r).
    assert budget.rolling_radius_m == pytest.approx(-x * SINK_M / (2.0 * 0.05), rel=0.01)
    # SAP's freeze at t_f: the unfrozen run would still close its deficit
    # delta_f = w_free - w_f as delta_f exp(-(t - t_f)/tau), tau = (J + m r^2/2) R / (R B + k^2)
    # = 1.719 s, so freezing loses r_e delta_f ((T - t_f) - tau (1 - exp(-(T - t_f)/tau))).
    t_f, tau, r_e = budget.drake.freeze_s, (0.2 + 5.0 * 0.05**2 / 2.0) * 0.5 / 0.06, 0.05
    delta = FREE_SPEED_10V - budget.drake.w_rad_s
    lost = r_e * delta * ((20.0 - t_f) - tau * (1.0 - math.exp(-(20.0 - t_f) / tau)))
    assert budget.sap_tolerance_m == pytest.approx(-lost, rel=0.01)
    # ... and the freeze sets in where the deficit's own rate delta / tau per step dt is
    # eps_r of the speed: delta_f = eps_r w tau / dt = 0.0286 rad/s.
    assert delta == pytest.approx(1e-6 * budget.drake.w_rad_s * tau / 0.001, rel=0.02)


def test_straight_budget_closes_on_drakes_time_step(
    straight_1ms: Trajectory, straight_2ms: Trajectory, reference_10_10: Trajectory
) -> None:
    budget = straight_budget(PAPER_PARAMETERS, DrakeOptions(), 10.0, 20.0, 0.01)
    # The linearised reference is the reference (slips stay far below v_ref = 1 cm/s).
    assert budget.reference.x_m == pytest.approx(reference_10_10.x[-1], abs=5e-6)
    divergence = straight_1ms.x[-1] - reference_10_10.x[-1]  # -16.7 mm
    explained = budget.creep_m + budget.rolling_radius_m + budget.sap_tolerance_m
    residual = divergence - explained
    assert abs(residual) < 0.05 * abs(divergence)
    # What remains is Drake's time discretisation, first order: twice as large at 2 ms.
    budget_2ms = straight_budget(
        PAPER_PARAMETERS, DrakeOptions(time_step_s=0.002), 10.0, 20.0, 0.01
    )
    residual_2ms = straight_2ms.x[-1] - budget_2ms.drake.x_m
    assert residual_2ms / (straight_1ms.x[-1] - budget.drake.x_m) == pytest.approx(2.0, rel=0.25)


def test_a_sine_voltage_reaches_the_motors_held_at_each_step() -> None:
    # U(t) = 4 sin(2 pi t) V on both motors for 0.05 s: the robot barely moves, so the current
    # obeys L di/dt = U - R i - k w with k w < 0.01 V (w < 0.1 rad/s) beside U of up to 4 V;
    # held at U(j dt) over each step, the exact update i+ = a i + (1 - a) U_j / R
    # (a = exp(-R dt / L)) sums to the currents below.
    profile = Sine(0.0, 4.0, 1.0)
    run = simulate(Scenario("sine", 0.05, profile, profile, sample_period_s=0.01))
    a = math.exp(-0.5 * 0.001 / 0.05)
    current, expected = 0.0, []
    for j in range(50):
        current = a * current + (1.0 - a) * float(profile(j * 0.001)) / 0.5
        if (j + 1) % 10 == 0:
            expected.append(current)
    np.testing.assert_allclose(run.i1[1:], expected, rtol=2e-3)
    np.testing.assert_allclose(run.i1, run.i2, rtol=1e-12, atol=1e-12)
    assert np.max(np.abs(run.y)) < 1e-12
