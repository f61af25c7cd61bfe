"""The paper's robot, built with the engine, against numbers derived by hand."""

from __future__ import annotations

import numpy as np
import pytest

from bgmodel.simulate import simulate
from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.errors import ParameterError
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.robot import GraphStructure, build_robot_graph, parameter_values, robot_model
from ddxval.reference.simulator import simulate_reference

P = PAPER_PARAMETERS
# Free-running steady wheel speed U k / (R B + k^2): 10 V -> 10*0.1/(0.05 + 0.01) = 16.667 rad/s.
W10 = 10 * 0.1 / (0.5 * 0.1 + 0.1**2)
W15 = 15 * 0.1 / (0.5 * 0.1 + 0.1**2)
LAWS = ("paper", "coulomb", "rigid")


def run(law: str, left: float, right: float, duration: float = 20.0, mu: float = 0.6):
    scenario = paper_scenario("test", left, right, mu=mu, duration_s=duration)
    return simulate_reference(scenario.with_options("reference", ReferenceOptions(contact_law=law)))


@pytest.mark.parametrize("law", LAWS)
def test_equal_voltages_drive_straight_at_the_steady_wheel_speed(law: str) -> None:
    # At steady state no net force acts on the chassis (no rolling resistance), so each wheel
    # runs free: w = U k / (R B + k^2) = 16.667 rad/s, i = B w / k = 16.667 A, v = r w.
    # Symmetry: equal voltages give identical wheels, so y = 0 and theta = 0 for all t.
    traj = run(law, 10, 10, duration=40.0)
    assert traj.w1[-1] == pytest.approx(W10, rel=1e-5)
    assert traj.w2[-1] == pytest.approx(W10, rel=1e-5)
    assert traj.i1[-1] == pytest.approx(0.1 * W10 / 0.1, rel=1e-5)
    assert traj.v[-1] == pytest.approx(0.05 * W10, rel=1e-5)
    assert np.max(np.abs(traj.y)) < 1e-12
    assert np.max(np.abs(traj.theta)) < 1e-12


def test_the_solvers_own_jacobian_reaches_the_same_steady_speed_straight_to_its_tolerance() -> None:
    # The same straight 10 V run on LSODA's finite-difference Jacobian (what the budget's
    # re-simulations use): w = U k / (R B + k^2) as before; the identical wheels' Jacobian rows
    # are now estimated one state at a time, so the run stays straight only to the solver's
    # tolerance (rtol 1e-8 of the 40 s run's ~33 m: far below a micrometre), not to round-off.
    scenario = paper_scenario("test", 10, 10, mu=0.6, duration_s=40.0)
    options = ReferenceOptions(contact_law="coulomb", jacobian="estimated")
    traj = simulate_reference(scenario.with_options("reference", options))
    assert (traj.w1[-1], traj.w2[-1]) == pytest.approx((W10, W10), rel=1e-5)
    assert np.max(np.abs(traj.y)) < 1e-7 and np.max(np.abs(traj.theta)) < 1e-8
    assert traj.info["jacobian"] == "estimated"


def test_an_unknown_jacobian_is_refused_naming_the_field_and_the_choices() -> None:
    with pytest.raises(ParameterError, match=r"jacobian.*analytic.*estimated"):
        ReferenceOptions(jacobian="numeric")


@pytest.mark.parametrize("law", LAWS)
def test_10_15_volts_turns_anticlockwise_on_a_075_m_circle(law: str) -> None:
    # Steady wheels w1 = 16.667, w2 = 25 rad/s. Yaw rate r (w2 - w1) / (2 l) = 0.05*8.333/0.3
    # = 1.3889 rad/s; speed r (w1 + w2) / 2 = 1.0417 m/s; radius v / yaw rate
    # = l (w1 + w2) / (w2 - w1) = 0.15 * 41.667 / 8.333 = 0.75 m. The paper law's soft yaw mode
    # settles slowly (time constant ~ Iz / (2 l^2 S) plus the rotor), hence 80 s.
    traj = run(law, 10, 15, duration=80.0)
    yaw_rate = 0.05 * (W15 - W10) / (2 * 0.15)
    assert np.all(traj.theta_dot[1:] > 0)  # anticlockwise from the first step on
    assert traj.theta_dot[-1] == pytest.approx(yaw_rate, rel=1e-3)
    assert traj.v[-1] / traj.theta_dot[-1] == pytest.approx(0.75, rel=1e-3)
    # the CM circles: its distance from the circle's centre settles at 0.75 m
    centre_x = traj.x[-1] - 0.75 * np.sin(traj.theta[-1])
    centre_y = traj.y[-1] + 0.75 * np.cos(traj.theta[-1])
    late = traj.t > 60
    radius = np.hypot(traj.x[late] - centre_x, traj.y[late] - centre_y)
    assert np.ptp(radius) < 1e-3


def hand_written_rhs(law: str, x: np.ndarray, u1: float, u2: float) -> np.ndarray:
    """The paper's equations written out by hand, in the engine's co-energy states (flows).

    Paper / Coulomb, states (v, w_z, i1, w1, i2, w2, theta, x, y):
        slip1 = r w1 - (v - l w_z), slip2 = r w2 - (v + l w_z), F_k = contact(slip_k)
        L di_k = U_k - R i_k - k w_k;  J dw_k = k i_k - B w_k - r F_k
        m dv = F1 + F2;  Iz dw_z = l (F2 - F1);  dtheta = w_z;  dx = v cos; dy = v sin
    Rigid, states (v, w_z, i1, i2, theta, x, y); the wheels are dependent, w1 = (v - l w_z)/r,
    w2 = (v + l w_z)/r; with tau_k = k i_k - B w_k and J dw_k/dt = tau_k - r F_k,
        (m + 2 J / r^2) dv/dt = (tau1 + tau2) / r
        (Iz + 2 J l^2 / r^2) dw_z/dt = l (tau2 - tau1) / r
    """
    m, Iz, L, Rw, k, J, B, r, l_ = 5.0, 1.5, 0.05, 0.5, 0.1, 0.2, 0.1, 0.05, 0.15
    normal = 5.0 * 9.81 / 2
    if law == "rigid":
        v, wz, i1, i2, theta = x[:5]
        w1, w2 = (v - l_ * wz) / r, (v + l_ * wz) / r
        tau1, tau2 = k * i1 - B * w1, k * i2 - B * w2
        dv = (tau1 + tau2) / r / (m + 2 * J / r**2)
        dwz = l_ * (tau2 - tau1) / r / (Iz + 2 * J * l_**2 / r**2)
        return np.array([dv, dwz, (u1 - Rw * i1 - k * w1) / L, (u2 - Rw * i2 - k * w2) / L, wz,
                         v * np.cos(theta), v * np.sin(theta)])  # fmt: skip
    v, wz, i1, w1, i2, w2, theta = x[:7]
    slip1, slip2 = r * w1 - (v - l_ * wz), r * w2 - (v + l_ * wz)
    if law == "paper":
        F1, F2 = 0.6 * normal * slip1, 0.6 * normal * slip2
    else:
        F1, F2 = 0.6 * normal * np.tanh(slip1 / 0.01), 0.6 * normal * np.tanh(slip2 / 0.01)
    return np.array([(F1 + F2) / m, l_ * (F2 - F1) / Iz, (u1 - Rw * i1 - k * w1) / L,
                     (k * i1 - B * w1 - r * F1) / J, (u2 - Rw * i2 - k * w2) / L,
                     (k * i2 - B * w2 - r * F2) / J, wz, v * np.cos(theta),
                     v * np.sin(theta)])  # fmt: skip


@pytest.mark.parametrize("law", LAWS)
def test_derived_equations_equal_the_hand_written_ones(law: str) -> None:
    model = robot_model(GraphStructure(law))
    values = parameter_values(P, ReferenceOptions())
    p = [values[name] for name in model.parameter_names]
    rng = np.random.default_rng(7)
    for _ in range(20):
        x = rng.normal(scale=[1, 1, 10, 15, 10, 15, 2, 1, 1][: len(model.state_names)])
        if law == "rigid":
            x = rng.normal(scale=[1, 1, 10, 10, 2, 1, 1])
        u1, u2 = rng.uniform(-15, 15, size=2)
        derived = np.array(model.rhs(0.0, x, p, [u1, u2]), dtype=float)
        np.testing.assert_allclose(derived, hand_written_rhs(law, x, u1, u2), rtol=1e-10,
                                   atol=1e-10)  # fmt: skip


def test_rigid_contact_makes_the_wheel_inertias_dependent() -> None:
    eq = robot_model(GraphStructure("rigid")).equations
    assert eq.dependent == ["left.J", "right.J"]
    assert [s.name for s in eq.states] == ["f_chassis.m", "f_chassis.Iz", "f_left.L",
                                           "f_right.L", "chassis.theta", "chassis.x",
                                           "chassis.y"]  # fmt: skip


@pytest.mark.parametrize("law", LAWS)
def test_energy_balance_closes(law: str) -> None:
    # Electrical energy in = stored (inductors, rotors, chassis) + dissipated (R, B, contact).
    model = robot_model(GraphStructure(law))
    t = np.linspace(0, 20, 201)
    result = simulate(model, (0, 20), parameters=parameter_values(P, ReferenceOptions()),
                      inputs={"left.U": 10.0, "right.U": 15.0}, t_eval=t, method="LSODA",
                      rtol=1e-10, atol=1e-10, energy=True)  # fmt: skip
    energy_in = result.energy_in["left.U"] + result.energy_in["right.U"]
    assert energy_in[-1] > 5000  # ~ 2 motors * ~170 W * 20 s
    assert np.max(np.abs(result.energy_balance_error())) < 1e-6 * energy_in[-1]


def test_the_graph_is_two_motor_and_wheel_parts_and_a_chassis_part() -> None:
    g = build_robot_graph()
    junctions = {n for n, e in g.elements.items() if e.kind in ("0", "1")}
    # the paper's junctions: per side 1_i, 1_w (in the parts), 1_v and 0_F; the chassis' 1_v,
    # 1_theta and its inertial-frame outputs 1_x, 1_y
    assert junctions == {"left.1_i", "left.1_w", "right.1_i", "right.1_w", "1_v1", "1_v2",
                         "0_F1", "0_F2", "chassis.1_v", "chassis.1_theta", "chassis.1_x",
                         "chassis.1_y"}  # fmt: skip
    kinds = sorted(e.kind for e in g.elements.values() if e.kind in ("GY", "TF", "MTF"))
    assert kinds == ["GY", "GY", "MTF", "MTF", "TF", "TF", "TF", "TF"]
    # both motors share one parameter each: the parts were bound to the robot's parameters
    assert {"L", "R", "k", "J", "B", "r"} <= set(g.parameters)
    assert not any(name.startswith(("left.", "right.")) for name in g.parameters)


def hand_written_soft_rhs(x: np.ndarray, u1: float, u2: float, lever: float, creep: float,
                          contact_mass: float) -> np.ndarray:  # fmt: skip
    """MuJoCo's soft contact written out by hand, all effects on (``ddxval.reference.robot``).

    States (v, w_z, u, i1, w1, i2, w2, theta, x, y) (co-energy: the flows). Each wheel's
    longitudinal contact velocity is c_k = v -+ l w_z - rho w_k (left: -), its lateral one u.
    MuJoCo's friction on a row: f = -(creep * (row velocity) + m_c * (J qacc of the row)), with
    J qacc = dc_k/dt - u w_z along the heading and du/dt + v w_z sideways (chassis axes turn at
    w_z). Newton in the turning axes, with tau_k = k i_k - B w_k:
        m (dv/dt - u w_z) = f1 + f2,        m (du/dt + v w_z) = g1 + g2,
        Iz dw_z/dt = l (f2 - f1),            J dw_k/dt = tau_k - rho f_k,
    f_k = -creep c_k - m_c (dc_k/dt - u w_z),  g_k = -creep u - m_c (du/dt + v w_z).
    Substituting dc_k/dt = dv/dt -+ l dw_z/dt - rho dw_k/dt gives a 5 x 5 linear system in the
    accelerations, solved here with numpy.
    """
    m, Iz, L, Rw, k, J, B, l_ = 5.0, 1.5, 0.05, 0.5, 0.1, 0.2, 0.1, 0.15
    v, wz, u, i1, w1, i2, w2, theta = x[:8]
    c = [v - l_ * wz - lever * w1, v + l_ * wz - lever * w2]
    dc = [np.array([1.0, -l_, -lever, 0.0, 0.0]), np.array([1.0, l_, 0.0, -lever, 0.0])]
    # Unknowns a = (dv, dwz, dw1, dw2, du); each equation written as A a = b.
    a = np.zeros((5, 5))
    b = np.zeros(5)
    # m dv - m u wz = sum_k [-creep c_k - m_c (dc_k . a - u wz)]
    a[0] = m * np.eye(5)[0] + contact_mass * (dc[0] + dc[1])
    b[0] = m * u * wz - creep * (c[0] + c[1]) + 2 * contact_mass * u * wz
    # Iz dwz = l (f2 - f1)
    a[1] = Iz * np.eye(5)[1] + l_ * contact_mass * (dc[1] - dc[0])
    b[1] = l_ * (-creep * c[1] + creep * c[0])
    for row, (tau, ck, dck) in enumerate(((k * i1 - B * w1, c[0], dc[0]),
                                          (k * i2 - B * w2, c[1], dc[1])), start=2):  # fmt: skip
        # J dw_k = tau_k - rho f_k = tau_k + rho (creep c_k + m_c (dc_k . a - u wz))
        a[row] = J * np.eye(5)[row] - lever * contact_mass * dck
        b[row] = tau + lever * (creep * ck - contact_mass * u * wz)
    # m du + m v wz = 2 [-creep u - m_c (du + v wz)]
    a[4] = (m + 2 * contact_mass) * np.eye(5)[4]
    b[4] = -(m + 2 * contact_mass) * v * wz - 2 * creep * u
    dv, dwz, dw1, dw2, du = np.linalg.solve(a, b)
    return np.array([dv, dwz, du, (u1 - Rw * i1 - k * w1) / L, dw1, (u2 - Rw * i2 - k * w2) / L,
                     dw2, wz, v * np.cos(theta) - u * np.sin(theta),
                     v * np.sin(theta) + u * np.cos(theta)])  # fmt: skip


def test_soft_law_derived_equations_equal_the_hand_written_ones() -> None:
    model = robot_model(GraphStructure("soft"))
    values = parameter_values(P, ReferenceOptions(contact_law="soft"))
    assert [s.name for s in model.equations.states] == [
        "f_chassis.m", "f_chassis.Iz", "f_chassis.m_u", "f_left.L", "f_left.J", "f_right.L",
        "f_right.J", "chassis.theta", "chassis.x", "chassis.y"]  # fmt: skip
    assert sorted(model.equations.dependent) == ["M_c1", "M_c2", "M_lat1", "M_lat2"]
    p = [values[name] for name in model.parameter_names]
    rng = np.random.default_rng(11)
    for _ in range(20):
        x = rng.normal(scale=[1, 1, 0.05, 10, 15, 10, 15, 2, 1, 1])
        u1, u2 = rng.uniform(-15, 15, size=2)
        derived = np.array(model.rhs(0.0, x, p, [u1, u2]), dtype=float)
        expected = hand_written_soft_rhs(x, u1, u2, values["rho"], values["c"], values["m_c"])
        np.testing.assert_allclose(derived, expected, rtol=1e-9, atol=1e-9)


def test_soft_law_steady_turn_creeps_outwards_at_the_closed_form_rate() -> None:
    # In the steady 10/15 V turn, the lateral balance (m + 2 m_c)(du/dt + v w_z) = -2 c u with
    # du/dt = 0 gives u = -v w_z (m + 2 m_c) / (2 c) = -v w_z (1 + m R_f / 2) / B
    # (c = B / R_f, m_c = 1 / R_f): outwards (u < 0 for an anticlockwise turn).
    from ddxval.soft_contact import SoftConstraint, soft_contact

    traj = run("soft", 10, 15, duration=30.0)
    contact = soft_contact(P, SoftConstraint())
    u = traj.extras["lateral_velocity_m_s"][-1]
    expected = -traj.v[-1] * traj.theta_dot[-1] * (
        1 + P.mass_kg * contact.friction_regulariser_1_kg / 2) / contact.damping_1_s  # fmt: skip
    assert u < 0
    assert u == pytest.approx(expected, rel=1e-4)


def test_soft_law_without_side_slip_has_no_lateral_state() -> None:
    model = robot_model(GraphStructure("soft", ("rolling_radius",)))
    assert [s.name for s in model.equations.states] == [
        "f_chassis.m", "f_chassis.Iz", "f_left.L", "f_left.J", "f_right.L", "f_right.J",
        "chassis.theta", "chassis.x", "chassis.y"]  # fmt: skip
    assert model.equations.dependent == []
