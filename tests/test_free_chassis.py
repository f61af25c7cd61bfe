"""The free chassis on casters: its rest and its roll load transfer, by hand and in MuJoCo."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from ddxval import paper_scenario
from ddxval.compare.analysis.budget import budget_stages
from ddxval.compare.analysis.predict import first_order_lag
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.compare.pipeline.suite import run_suite
from ddxval.errors import ParameterError
from ddxval.mjcf import build as mjcf_build
from ddxval.mjcf import simulate
from ddxval.mjcf.build import build_model
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import prepare
from ddxval.mjcf.support import resting_twin, roll_heave_1_N, roll_transfer, settled_start_m
from ddxval.parameters import PAPER_PARAMETERS as P
from ddxval.reference.options import ReferenceOptions
from ddxval.soft_contact import (
    SoftConstraint,
    WheelSupport,
    creep_load_coefficients,
    lever_load_coefficients,
    lever_load_cubic_coefficient,
    sink_lag_s,
)

TWO = MujocoOptions(variant="free", casters=2)
ONE = MujocoOptions(variant="free", casters=1)

# The paper's robot as the twin books it (mjcf/robot.xml's header): m = 5 kg, l = 0.15 m,
# Iz = 1.5 kg m^2, r = 0.05 m; each wheel 0.2 kg, a disc 0.02 m wide: spin inertia
# m_w r^2 / 2 = 2.5e-4, diameter inertia m_w (3 r^2 + w^2) / 12 = 1.31667e-4 kg m^2; chassis yaw
# inertia Iz - 2 (1.31667e-4 + m_w l^2) = 1.4907367, its roll and pitch 0.6 of that.
M, L, IZ, R = 5.0, 0.15, 1.5, 0.05
SPIN, DIAMETER = 0.2 * R**2 / 2, 0.2 * (3 * R**2 + 0.02**2) / 12
TILT = 0.6 * (IZ - 2 * (DIAMETER + 0.2 * L**2))
WEIGHT = M * 9.81
# Default contact: K = 1 / (dmax^2 tc^2 zeta^2); below the midpoint (0.5 mm) of the 1 mm width
# d(s) = 0.9 + 0.05 * 2 (s / 1 mm)^2 (solimp 0.9, 0.95, 0.001, 0.5, 2).
K = 1.0 / (0.95**2 * 0.02**2)


def _d(s: float) -> float:
    return 0.9 + 0.1 * (s / 1e-3) ** 2


def _force(s: float, a: float) -> float:
    """A resting contact's push, f = K d^2 s / ((1 - d) A) (aref / R at qacc = 0)."""
    return K * _d(s) ** 2 * s / ((1 - _d(s)) * a)


def _sink(load: float, a: float) -> float:
    """The sink carrying ``load``, by bisection on the hand formula (increasing in s)."""
    low, high = 0.0, 4e-4
    for _ in range(200):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if _force(mid, a) < load else (low, mid)
    return 0.5 * (low + high)


def test_two_casters_share_the_weight_by_their_contacts_inverse_inertia() -> None:
    # The casters are geoms of the chassis, whose centre of mass is the robot's: A_c = 1/m. A
    # wheel's centre is (0, +-l, 0) from it: A_w = 1/m + (l^2 / I_roll + l^2 / Iz) / 3 (the
    # translations along x (yaw, l) and z (roll, l)), I_roll = I_tilt + 2 (I_diam + m_w l^2).
    # Level chassis, every contact at one sink: loads in the ratio 1/A, so each wheel carries
    # (m g / 2) A_c / (A_c + A_w) = 11.868 N, not 24.525.
    roll = TILT + 2 * (DIAMETER + 0.2 * L**2)
    a_w, a_c = 1 / M + (L**2 / roll + L**2 / IZ) / 3, 1 / M
    load = WEIGHT / 2 * a_c / (a_c + a_w)
    rest = resting_twin(P, TWO)
    assert rest.wheel_inverse_inertia_1_kg == pytest.approx(a_w, rel=1e-12)
    assert rest.caster_inverse_inertia_1_kg == pytest.approx(a_c, rel=1e-12)
    assert rest.wheel_load_N == pytest.approx(load, rel=1e-9)
    assert rest.caster_loads_N == pytest.approx([WEIGHT / 2 - load] * 2, rel=1e-9)
    assert rest.wheel_sink_m == pytest.approx(_sink(load, a_w), rel=1e-9)
    assert rest.pitch_rad == pytest.approx(0.0, abs=1e-15)
    # MuJoCo's own body_invweight0 and its settled loads and sinks say the same
    model = build_model(P, TWO)
    assert model.body_invweight0[model.body("wheel_left").id, 0] == pytest.approx(a_w, rel=1e-9)
    assert model.body_invweight0[model.body("chassis").id, 0] == pytest.approx(a_c, rel=1e-9)
    run = simulate(paper_scenario("rest", 0.0, 0.0, duration_s=0.1).with_options("mujoco", TWO))
    np.testing.assert_allclose(run.N1, load, rtol=1e-4)
    np.testing.assert_allclose(run.extras["sink2_m"], _sink(load, a_w), rtol=1e-4)


def test_one_caster_carries_half_and_pitches_the_chassis_until_each_sink_holds_its_load() -> None:
    # CM 0.1 m ahead of the axle, caster at 0.2 m: moments about the axle give the caster
    # m g / 2 and each wheel m g / 4 whatever the contacts' A. Each sinks by its own load; the
    # caster's contact point sits x_k sin(phi) + z_k (1 - cos(phi)) deeper than the wheels'
    # (x_k = 0.2 m, z_k = r_c - r = -0.03 m): to second order in phi = D / x_k (1 - z_k D /
    # (2 x_k^2)), D = s_c - s_w (the z_k term is 3.4e-5 of it, the next 1e-8).
    rest = resting_twin(P, ONE)
    model = build_model(P, ONE)
    a_w = float(model.body_invweight0[model.body("wheel_left").id, 0])
    a_c = float(model.body_invweight0[model.body("chassis").id, 0])
    assert rest.wheel_inverse_inertia_1_kg == pytest.approx(a_w, rel=1e-9)
    assert rest.caster_inverse_inertia_1_kg == pytest.approx(a_c, rel=1e-9)
    assert rest.wheel_load_N == pytest.approx(WEIGHT / 4, rel=1e-9)
    assert rest.caster_loads_N == pytest.approx([WEIGHT / 2], rel=1e-9)
    s_w, s_c = _sink(WEIGHT / 4, a_w), _sink(WEIGHT / 2, a_c)
    assert rest.wheel_sink_m == pytest.approx(s_w, rel=1e-9)
    depth = s_c - s_w
    assert rest.pitch_rad == pytest.approx(depth / 0.2 * (1 + 0.03 * depth / 0.08), rel=1e-7)
    # MuJoCo's settled chassis pitches by as much (nose down: R[2, 0] = -sin(phi))
    _, state = prepare(P, ONE)
    free = model.joint("free").qposadr[0]
    matrix = np.zeros(9)
    mujoco.mju_quat2Mat(matrix, state[1 + free + 3 : 1 + free + 7])
    assert -math.asin(matrix[6]) == pytest.approx(rest.pitch_rad, rel=2e-3)


def test_the_lever_follows_the_load_by_the_implicit_derivative_of_the_sink() -> None:
    # N = G(s) / A, G = K d^2 s / (1 - d), d = 0.9 + 0.1 (s / w)^2: s'(N) = A / G'(s), with
    # G' = K [(2 d d' s + d^2)(1 - d) + d^2 s d'] / (1 - d)^2 and d' = 0.2 s / w^2; the lever
    # r - s/2 moves by rho_N = -s'/2 per newton. Its curvature: rho_NN (the second-order
    # coefficient) against a difference of the first derivative over +-1 N.
    a, load = 0.21, 12.0
    constraint = SoftConstraint()

    def slope(n: float) -> float:
        s = _sink(n, a)
        d, dd = _d(s), 0.2 * s / 1e-6
        g_prime = K * ((2 * d * dd * s + d * d) * (1 - d) + d * d * s * dd) / (1 - d) ** 2
        return -0.5 * a / g_prime

    rho_n, rho_nn = lever_load_coefficients(constraint, WheelSupport(load, a), R,
                                            P.friction_coefficient)
    assert rho_n == pytest.approx(slope(load), rel=1e-6)
    assert rho_nn == pytest.approx((slope(load + 1) - slope(load - 1)) / 2 / 2, rel=1e-3)


def test_turning_moves_load_to_the_outer_wheel_by_the_roll_moment_balance() -> None:
    # Steady left turn (10/15 V): the centripetal force m v omega acts at the wheels' contact
    # points, h = r - s/2 below the CM, and the spinning wheels' angular momentum I_spin w about
    # +y turns at omega: l (N2 - N1) = m h v omega + I_spin (w1 + w2) omega (the casters on the
    # centre line take no roll). v omega = 1.44 m/s^2 here: about 2.5 N, a fifth of each load.
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=8.0).with_options("mujoco", TWO)
    run = simulate(scenario)
    h, spin = roll_transfer(P, TWO)
    assert h == pytest.approx(R - resting_twin(P, TWO).wheel_sink_m / 2, rel=1e-12)
    assert spin == pytest.approx(SPIN, rel=1e-12)
    late = run.t > 6.0
    omega = run.theta_dot[late]
    expected = (M * h * run.v[late] * omega + SPIN * (run.w1[late] + run.w2[late]) * omega) / L
    np.testing.assert_allclose((run.N2 - run.N1)[late], expected, rtol=2e-3)
    np.testing.assert_allclose(run.N1[late] + run.N2[late], 2 * resting_twin(P, TWO).wheel_load_N,
                               rtol=2e-3)  # fmt: skip


def test_the_wheel_support_options_are_checked_in_one_line() -> None:
    with pytest.raises(ParameterError, match="wheel_inverse_inertia_1_kg"):
        ReferenceOptions(contact_law="soft", soft_effects=("rolling_radius",), wheel_load_N=12.0)
    with pytest.raises(ParameterError, match="cone law models the planar chassis"):
        ReferenceOptions(contact_law="soft", wheel_load_N=12.0, wheel_inverse_inertia_1_kg=0.2)
    with pytest.raises(ParameterError, match="roll_lever_m"):
        ReferenceOptions(contact_law="soft", soft_effects=("rolling_radius",), roll_lever_m=0.05)
    with pytest.raises(ParameterError, match="wheel_load_N"):
        ReferenceOptions(wheel_load_N=True, wheel_inverse_inertia_1_kg=0.2)
    with pytest.raises(ParameterError, match="sink_lag_s"):
        ReferenceOptions(contact_law="soft", sink_lag_s=0.04)
    with pytest.raises(ParameterError, match="lever_rate"):
        ReferenceOptions(contact_law="soft", lever_rate=False)
    with pytest.raises(ParameterError, match="load_following_creep"):
        ReferenceOptions(contact_law="soft", load_following_creep=True)
    with pytest.raises(ParameterError, match="pitch_arm_m"):
        ReferenceOptions(contact_law="soft", pitch_arm_m=0.2)
    with pytest.raises(ParameterError, match="roll_lateral_force"):
        ReferenceOptions(contact_law="soft", roll_lateral_force=True)
    with pytest.raises(ParameterError, match="roll_heave_1_N"):
        ReferenceOptions(contact_law="soft", roll_heave_1_N=5e-4)


def test_a_free_twin_budget_aligns_its_support_and_no_cone_steps() -> None:
    names = [name for name, _ in budget_stages(builtin_scenario("free_two_casters_10_15"))]
    free = ["chassis load split", "roll load transfer", "sink lag", "lever rate",
            "load-following creep"]  # fmt: skip
    assert names[-6:] == [*free, "roll heave"]
    assert "friction cone" not in names and "normal dynamics" not in names
    one = [name for name, _ in budget_stages(builtin_scenario("free_one_caster_10_15"))]
    assert one[-8:] == [*free[:2], "centre of mass offset", *free[2:], "pitch load transfer",
                        "offset lateral force"]  # fmt: skip
    planar = [name for name, _ in budget_stages(builtin_scenario("coulomb_10_15"))]
    assert "chassis load split" not in planar and "friction cone" in planar


def test_casters_changed_behind_the_budgets_back_leave_it_open(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # Casters twice as stiff in the MJCF only (solref 0.01: K four times larger) carry more of
    # the weight than the options say: the wheels' loads and sinks drop, so the support the
    # budget derives from the options is wrong and the free chassis' budget, which closes to
    # tens of micrometres on the twin as built, stays open by millimetres.
    scenario = dataclasses.replace(builtin_scenario("free_two_casters_10_15"), duration_s=6.0)
    honest = run_suite([scenario]).scenarios[0].budget
    original = mjcf_build._make_free

    def stiffer(spec, chassis, parameters, options):  # type: ignore[no-untyped-def]
        original(spec, chassis, parameters, options)
        for index in range(options.casters):
            spec.geom(f"caster{index + 1}").solref = [0.01, 1.0]

    monkeypatch.setattr(mjcf_build, "_make_free", stiffer)
    prepare.cache_clear()
    try:
        changed = run_suite([scenario]).scenarios[0].budget
    finally:
        prepare.cache_clear()
    assert honest.residual_m < 5e-5
    assert changed.residual_m > 1e-3 > 20 * honest.residual_m


def _steady_circle(offset_m: float) -> tuple[float, float]:
    """(v, omega) of the steady 10/15 V circle without slip, CM ``offset_m`` ahead of the axle.

    Each motor: i = (U - k w) / R, so the ground force on its wheel is
    F_j = (k U_j / R - (k^2 / R + B) w_j) / r. Rolling: v = r (w1 + w2) / 2,
    omega = r (w2 - w1) / (2 l). The CM d ahead moves on a circle: forward, the centripetal
    force's share m d omega^2 points back to the axle, F1 + F2 = -m d omega^2; about the axle,
    l (F2 - F1) = m d v omega (the CM's centripetal force m v omega, d ahead). With d = 0 the
    wheels free-run at w = k U / (R B + k^2).
    """
    from scipy.optimize import fsolve

    k, resistance, b = 0.1, 0.5, 0.1
    c0 = k * k / resistance + b

    def residual(w: np.ndarray) -> list[float]:
        forces = [(k * u / resistance - c0 * wj) / R for u, wj in zip((10.0, 15.0), w, strict=True)]
        v, omega = R * (w[0] + w[1]) / 2, R * (w[1] - w[0]) / (2 * L)
        return [forces[0] + forces[1] + M * offset_m * omega**2,
                L * (forces[1] - forces[0]) - M * offset_m * v * omega]  # fmt: skip

    w = fsolve(residual, [16.0, 25.0], xtol=1e-13)
    return R * (w[0] + w[1]) / 2, R * (w[1] - w[0]) / (2 * L)


def test_a_centre_of_mass_ahead_of_the_axle_slows_the_turn_as_the_moment_balance_says() -> None:
    # The rigid (no-slip) reference with the CM 0.1 m ahead settles on the hand's steady circle:
    # omega drops from 1.389 to about 1.12 rad/s (the CM's centripetal force, d ahead of the
    # axle, is a yaw moment against the turn); MuJoCo's one-caster twin turns as slowly (it
    # creeps and rolls on r - s/2, a few per mille from the rigid law).
    from ddxval.reference.simulator import simulate_reference

    _, omega0 = _steady_circle(0.0)
    assert omega0 == pytest.approx(R * (25.0 - 50.0 / 3.0) / (2 * L), rel=1e-9)
    v, omega = _steady_circle(0.1)
    turn = paper_scenario("turn", 10.0, 15.0, duration_s=20.0)
    rigid = ReferenceOptions(contact_law="rigid", cm_ahead_of_axle_m=0.1, rtol=1e-10, atol=1e-12)
    reference = simulate_reference(turn.with_options("reference", rigid))
    # (settled to about e^(-20 s / 1.7 s) ~ 1e-5: J / (k^2 / R + B) = 1.7 s, the wheels' lag)
    assert reference.theta_dot[-1] == pytest.approx(omega, rel=2e-5)
    assert reference.v[-1] == pytest.approx(v, rel=2e-5)
    # x, y are the CM's: d ahead of the axle along the heading, starting at (d, 0)
    assert (reference.x[0], reference.y[0]) == pytest.approx((0.1, 0.0), abs=1e-12)
    twin = simulate(turn.with_options("mujoco", ONE))
    assert twin.theta_dot[-1] == pytest.approx(omega, rel=5e-3)
    assert abs(twin.theta_dot[-1] - omega) < 0.05 * abs(omega0 - omega)


def test_a_sink_follows_its_load_through_the_normal_rows_damping() -> None:
    # The normal row: N = (aref - J qacc) / R_n, aref = B ds/dt + K d(s) s, so beside the static
    # G(s) / A it carries (B / R_n) ds/dt, R_n = (1 - d)/d A: a load change reaches the sink
    # through a lag tau_n = (B / R_n) / (dN/ds), dN/ds = G'(s) / A (G as in the lever's test
    # above; A cancels): tau_n = B d (1 - d) / (K [(2 d d' s + d^2)(1 - d) + d^2 s d']),
    # B = 2 / (dmax tc) = 105.3 1/s: about 41 ms at the two-caster wheel's 11.87 N.
    rest = resting_twin(P, TWO)
    s, a = rest.wheel_sink_m, rest.wheel_inverse_inertia_1_kg
    d, dd = _d(s), 0.2 * s / 1e-6
    b = 2.0 / (0.95 * 0.02)
    g_prime = K * ((2 * d * dd * s + d * d) * (1 - d) + d * d * s * dd) / (1 - d) ** 2
    expected = b * d / ((1 - d) * g_prime)
    lag = sink_lag_s(P, SoftConstraint(), WheelSupport(rest.wheel_load_N, a))
    assert lag == pytest.approx(expected, rel=1e-6)
    assert 0.040 < lag < 0.042


def test_the_predictors_lag_is_exact_for_a_ramp() -> None:
    # tau y' = x - y, y(0) = 0, x = t: y = t - tau (1 - exp(-t / tau)), whatever the grid.
    t = np.concatenate([np.linspace(0.0, 0.1, 7), np.linspace(0.13, 1.0, 5)])
    tau = 0.04
    y = first_order_lag(np.column_stack([t, -2 * t]), t, tau)
    exact = t - tau * (1 - np.exp(-t / tau))
    np.testing.assert_allclose(y[:, 0], exact, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(y[:, 1], -2 * exact, rtol=1e-12, atol=1e-15)
    ramp = np.column_stack([t, t])
    np.testing.assert_array_equal(first_order_lag(ramp, t, 0.0), ramp)  # no lag: the load itself


def test_the_one_caster_twin_settles_rolled_forward_by_its_pitch() -> None:
    # Settling, the chassis pitches nose down by phi = 0.447 mrad (the test above) and the
    # wheels, held by their motors' damping, turn with it: rolling, they move the axle forward
    # by (r - s_w/2) phi = 22.3 um, less what the wheels' hinges give back while it settles
    # (MuJoCo's: 21.8 um, 2.4% less). Two casters: level, no offset.
    rest = resting_twin(P, ONE)
    ahead = (R - rest.wheel_sink_m / 2) * rest.pitch_rad
    assert settled_start_m(P, ONE) == pytest.approx(ahead, rel=1e-12)
    assert settled_start_m(P, TWO) == 0.0
    model, state = prepare(P, ONE)
    free = model.joint("free").qposadr[0]
    assert state[1 + free] == pytest.approx(ahead, rel=0.03)


def test_the_free_budgets_close() -> None:
    # Measured (benchmarks/study_free_chassis.py): without the sink lag, the lever rate and the
    # settled start the residuals were 28.2 um (two casters) and 32.1 um (one caster); with
    # them 2.9 and 9.9 um. The sink lag and the lever rate each turn the lever's response to
    # the growing load transfer by a lag (tau_n 41 ms and the contact inertia's 1 / B =
    # 9.5 ms): about 20 and 5 um on two casters; the one caster's settled start is its 21.8 um
    # along x. The creep following each wheel's load moves 5 um (two casters) and 11 um (one);
    # the roll heave, 3 mN more on each wheel, 3.7 um; the pitch load transfer 27 um and the
    # offset CM's lateral force 15 um the other way (the ~20 um that opposed the pitch). What
    # is left is ~0.5 um of each, below 10 x the comparison's uncertainty (~0.2-0.3 um) and
    # the 1 um floor's double: both budgets close, with their every step predicted.
    two, one = (run_suite([builtin_scenario(name)]).scenarios[0].budget
                for name in ("free_two_casters_10_15", "free_one_caster_10_15"))  # fmt: skip
    for budget, new in ((two, ("roll heave",)),
                        (one, ("pitch load transfer", "offset lateral force"))):  # fmt: skip
        steps = {step.name: step for step in budget.steps}
        for name in ("sink lag", "lever rate", "load-following creep", *new):
            assert steps[name].prediction_error < 0.02, name
        assert budget.closed and budget.residual_m < 2e-6
    steps = {step.name: step for step in two.steps}
    assert 15e-6 < steps["sink lag"].modelled_m < 25e-6
    assert 3e-6 < steps["load-following creep"].modelled_m < 8e-6
    assert 2e-6 < steps["roll heave"].modelled_m < 6e-6
    steps = {step.name: step for step in one.steps}
    assert steps["settled start"].prediction_error < 0.03
    assert 20e-6 < steps["pitch load transfer"].modelled_m < 35e-6
    assert 10e-6 < steps["offset lateral force"].modelled_m < 20e-6


def _stiffness(s: float) -> float:
    """G'(s) = d/ds [K d^2 s / (1 - d)] for d = 0.9 + 0.1 (s / w)^2, d' = 0.2 s / w^2."""
    d, dd = _d(s), 0.2 * s / 1e-6
    return K * ((2 * d * dd * s + d * d) * (1 - d) + d * d * s * dd) / (1 - d) ** 2


def test_the_creep_follows_the_load_by_the_impedance_at_the_wheels_sink() -> None:
    # MuJoCo's R = (1 - d)/d A takes d at the contact's current sink, so a wheel's creep B/R_f
    # and contact mass 1/R_f scale by g(N) = R(s_0)/R(s(N)) = [d/(1-d)](s) / [d/(1-d)](s_0).
    # The root's slope: d sqrt(g)/dN = g' / (2 sqrt(g)), g' = d'(s) (1 - d_0) / ((1 - d)^2 d_0)
    # * s'(N) (d/ds [d/(1-d)] = d'/(1-d)^2), s'(N) = A / G'(s). At N_0 sqrt(g) = 1; the
    # curvature f_NN (the second-order coefficient) is half the slope's derivative, against a
    # difference of the hand's slope over +-1 N. Near 12 N: f_N ~ 1.1e-3 per N, so 1.25 N more
    # carry 0.28% more creep.
    a, load = 0.21, 12.0
    d0 = _d(_sink(load, a))

    def root_slope(n: float) -> float:
        s = _sink(n, a)
        d, dd = _d(s), 0.2 * s / 1e-6
        g = d * (1 - d0) / ((1 - d) * d0)
        return dd * (1 - d0) / ((1 - d) ** 2 * d0) * a / _stiffness(s) / (2 * math.sqrt(g))

    f_n, f_nn = creep_load_coefficients(SoftConstraint(), WheelSupport(load, a), R,
                                        P.friction_coefficient)
    assert f_n == pytest.approx(root_slope(load), rel=1e-6)
    assert 1.0e-3 < f_n < 1.3e-3
    assert f_nn == pytest.approx((root_slope(load + 1) - root_slope(load - 1)) / 2 / 2, rel=2e-3)


def test_the_levers_third_order_term_is_the_sinks_third_derivative() -> None:
    # rho(N) = r - s(N)/2: rho_NNN = -s'''/12 = (the lever slope -s'/2)'' / 6, against a second
    # difference of the hand's slope (-A / (2 G'(s))) over +-0.5 N. The roll transfer moves the
    # loads by -+dN/2: the even terms cancel in the levers' difference, so the cubic expansion
    # must follow the exact lever at 12 -+ 1.25 N at least 20x closer than the quadratic one.
    a, load = 0.21, 12.0
    support = WheelSupport(load, a)

    def slope(n: float) -> float:
        return -0.5 * a / _stiffness(_sink(n, a))

    cubic = lever_load_cubic_coefficient(SoftConstraint(), support, R, P.friction_coefficient)
    h = 0.5
    assert cubic == pytest.approx((slope(load + h) - 2 * slope(load) + slope(load - h))
                                  / (6 * h * h), rel=1e-2)  # fmt: skip
    rho_n, rho_nn = lever_load_coefficients(SoftConstraint(), support, R, P.friction_coefficient)
    for dn in (-1.25, 1.25):
        exact = (_sink(load, a) - _sink(load + dn, a)) / 2
        quadratic = rho_n * dn + rho_nn * dn * dn
        assert abs(exact - quadratic - cubic * dn**3) < abs(exact - quadratic) / 20


def test_the_casters_hand_load_back_to_the_turning_wheels() -> None:
    # Four contacts (two casters on the centre line): the wheels' loads N_0 + delta -+ dN/2
    # sink them by s(N), whose mean s_0 + s' delta + s'' dN^2 / 8 is the chassis' height at the
    # casters, which then carry 2 G_c' (s' delta + s'' dN^2 / 8) more (G_c' = G'(s_c) / A_c);
    # the weight is constant, so 2 delta = -2 G_c' (s' delta + s'' dN^2 / 8):
    # k_h = delta / dN^2 = -2 G_c' s'' / (8 (2 + 2 G_c' s')), with s' = A_w / G'(s_w) and s''
    # by a difference of s' over +-1 N. s'' < 0: the mean sink drops, the chassis rises and
    # each wheel takes ~3 mN back at 10/15 V's 2.5 N; MuJoCo's steady turn (the roll test's)
    # carries as much on the wheels together, 2 k_h dN^2.
    rest = resting_twin(P, TWO)
    a_w, a_c = rest.wheel_inverse_inertia_1_kg, rest.caster_inverse_inertia_1_kg
    n0 = rest.wheel_load_N

    def first(n: float) -> float:
        return a_w / _stiffness(_sink(n, a_w))

    second = (first(n0 + 1) - first(n0 - 1)) / 2
    caster = _stiffness(rest.caster_sinks_m[0]) / a_c
    expected = -2 * caster * second / (8 * (2 + 2 * caster * first(n0)))
    assert roll_heave_1_N(P, TWO) == pytest.approx(expected, rel=1e-3)
    assert roll_heave_1_N(P, ONE) == 0.0
    run = simulate(paper_scenario("turn", 10.0, 15.0, duration_s=8.0).with_options("mujoco", TWO))
    late = run.t > 6.0
    transfer = (run.N2 - run.N1)[late]
    np.testing.assert_allclose((run.N1 + run.N2)[late] - 2 * n0, 2 * expected * transfer**2,
                               rtol=1e-2)  # fmt: skip


def test_one_caster_moves_load_by_the_pitch_and_roll_balances_of_its_lowered_centre() -> None:
    # One caster, x_k = 0.2 m ahead of the wheels: the moments about the wheels' contact line
    # give the caster (m g d - m h a_x - I_spin (dw1/dt + dw2/dt)) / x_k (the inertial force at
    # the CM, h above the floor; the wheels' spin angular momentum's rate), so the wheels
    # together carry (h (F1 + F2) + I_spin (dw1/dt + dw2/dt)) / x_k more than at rest
    # (F1 + F2 = m a_x, the ground's whole longitudinal force; the caster has no friction):
    # within 2% while the turn builds up (0.3 to 3 s; without the spin term 11% off). The CM
    # sits d = 0.1 m ahead on the chassis' axle line, which rests pitched nose down by phi:
    # h = r - s_w/2 - d sin(phi), 45 um lower than the axle's. The roll balance,
    # l (N2 - N1) = h F_lat + I_spin (w1 + w2) omega (F_lat the wheels' lateral forces), then
    # holds in the steady turn to 2e-4 (with the axle's height it would be 9e-4 off).
    rest = resting_twin(P, ONE)
    h, spin = roll_transfer(P, ONE)
    assert h == pytest.approx(R - rest.wheel_sink_m / 2 - 0.1 * math.sin(rest.pitch_rad),
                              rel=1e-12)  # fmt: skip
    run = simulate(paper_scenario("turn", 10.0, 15.0, duration_s=8.0).with_options("mujoco", ONE))
    build, late = (run.t > 0.3) & (run.t < 3.0), run.t > 6.0
    pitch = (h * (run.F1 + run.F2) + spin * np.gradient(run.w1 + run.w2, run.t)) / 0.2
    np.testing.assert_allclose((run.N1 + run.N2 - 2 * rest.wheel_load_N)[build], pitch[build],
                               rtol=2e-2)  # fmt: skip
    lateral = run.extras["lateral1_N"] + run.extras["lateral2_N"]
    roll = (h * lateral + spin * (run.w1 + run.w2) * run.theta_dot) / L
    np.testing.assert_allclose((run.N2 - run.N1)[late], roll[late], rtol=2e-4)
