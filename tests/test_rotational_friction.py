"""MuJoCo's torsional and rolling friction (condim 4 and 6) on the planar twin's wheels: MuJoCo's
own constraint quantities against the hand derivation of ``ddxval.rotational_friction``, and the
reference's rows (graph, cone law, closed-form prediction) against them."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from ddxval.compare.analysis.budget import budget_stages, unexplained_settings
from ddxval.compare.analysis.predict import contact_model, predicted_path
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.mjcf.build import build_model
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.cone import CONTACT, ConeLaw, ConeModel, run_cone_law
from ddxval.reference.cone_solver import BOTTOM, MIDDLE
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot_cone_solver import RobotConeProblem, rotational_contact_state
from ddxval.reference.simulator import simulate_reference
from ddxval.rotational_friction import MIN_FRICTION, contact_frictions_m, rotational_row
from ddxval.scenario import Scenario
from ddxval.soft_contact import SoftConstraint, soft_contact
from ddxval.voltage import Constant, Step

P = PAPER_PARAMETERS
B = 2.0 / (0.95 * 0.02)
"""solref's damping of every row, 2 / (dmax timeconst) = 105.26 1/s (MuJoCo's defaults)."""
YAW, LEFT = 3, 4
"""The planar twin's dofs: slides x, y, z, the yaw hinge, the left and right wheel hinges."""


def _twin(condim: int, schedule: list[tuple[float, float, int]],
          **friction: float) -> mujoco.MjData:  # fmt: skip
    """The planar twin settled at 0 V for 0.5 s, then driven through ``schedule`` ((U1, U2,
    steps of 1 ms) each), and its constraint quantities computed at the end (``mj_forward``)."""
    model = build_model(P, MujocoOptions(condim=condim, **friction))
    data = mujoco.MjData(model)
    for left, right, steps in [(0.0, 0.0, 500), *schedule]:
        data.ctrl[:] = (left, right)
        for _ in range(steps):
            mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    return data


def _rows(data: mujoco.MjData, wheel: int) -> slice:
    contact = data.contact[wheel]
    return slice(contact.efc_address, contact.efc_address + contact.dim)


def _jar(data: mujoco.MjData, rows: slice) -> np.ndarray:
    """J qacc - aref of the rows (MuJoCo's own quantities after ``mj_forward``)."""
    return data.efc_J.reshape(data.nefc, -1)[rows] @ data.qacc - data.efc_aref[rows]


def _inside(data: mujoco.MjData, rows: slice) -> bool:
    """Whether MuJoCo's forces on a contact's rows are the bottom zone's, every row its own
    damper f = -D jar (``efc_state`` after the solve is the dual state, not the cone's zone)."""
    return bool(np.allclose(data.efc_force[rows], -_jar(data, rows) / data.efc_R[rows],
                            rtol=1e-9, atol=0.0))  # fmt: skip


def test_a_contact_takes_the_frictions_its_condim_has_each_at_least_mjminmu() -> None:
    # mj_contactParam unpacks the wheel's (mu, torsional, rolling) to (mu, mu, mu_s, mu_r, mu_r)
    # and mj_assignFriction raises each to mjMINMU = 1e-5: a condim-6 wheel of torsional and
    # rolling friction 0 still has rows of 1e-5 m; a condim-4 contact has no rolling rows.
    assert contact_frictions_m(3, 0.005, 1e-4) == (0.0, 0.0)
    assert contact_frictions_m(4, 0.005, 1e-4) == (0.005, 0.0)
    assert contact_frictions_m(6, 0.005, 1e-4) == (0.005, 1e-4)
    assert contact_frictions_m(6, 0.0, 0.0) == (MIN_FRICTION, MIN_FRICTION) == (1e-5, 1e-5)
    data = _twin(6, [], torsional_friction_m=0.0, rolling_friction_m=0.0)
    assert data.contact[0].dim == 6
    assert list(data.contact[0].friction) == [0.6, 0.6, 1e-5, 1e-5, 1e-5]
    data = _twin(4, [])
    assert data.contact[0].dim == 4 and data.contact[0].friction[2] == 0.005


def test_the_torsional_row_damps_the_yaw_rate_inside_the_cone() -> None:
    # A slow turn (10 / 10.5 V: the wheels' steady speeds differ by 0.5 V (k/R) / (k^2/R + B)
    # = 0.83 rad/s, so omega -> r 0.83 / (2 l) = 0.14 rad/s, 0.07 rad/s after 2 s): the
    # torsional damper takes B/R_s omega = B m_c (mu_s/mu)^2 omega = 105 x 46.2 x 6.9e-5 x 0.07
    # = 0.024 N m per wheel, a fifth of its cap mu_s f_n = 0.005 x 24.5 = 0.12 N m, so the
    # contact is inside the cone, every row its own damper: f_s = -(J qacc - aref) / R_s =
    # -(omega' + B omega) / R_s, nearly all of it the damper's B/R_s omega (omega' is small).
    data = _twin(4, [(10.0, 10.5, 2000)])
    for wheel in (0, 1):
        rows = _rows(data, wheel)
        jacobian = data.efc_J.reshape(data.nefc, -1)[rows]
        r, force = data.efc_R[rows], data.efc_force[rows]
        # the row's Jacobian is the yaw hinge alone: the wheel turns about the floor's normal
        # with the chassis, its spin axis being horizontal
        assert np.array_equal(np.abs(jacobian[3]), np.eye(6)[YAW])
        # R_s = R_1 mu^2 / mu_s^2 (mj_makeImpedance), 14400 R_1: not the ratio of the bodies'
        # rotational and translational invweight0 (1.889 / 0.205 = 9.2), which it overwrites
        assert r[3] / r[1] == pytest.approx((0.6 / 0.005) ** 2, rel=1e-12)
        assert _inside(data, rows)
        omega, omega_rate = data.qvel[YAW], data.qacc[YAW]
        sign = jacobian[3, YAW]
        assert sign * force[3] == pytest.approx(-(omega_rate + B * omega) / r[3], rel=1e-9)
        assert sign * force[3] == pytest.approx(-B / r[3] * omega, rel=0.01)
        assert 0.04 < omega < 0.14 and abs(force[3]) < 0.3 * 0.005 * force[0]


def test_a_saturated_torsional_row_leaves_the_wheel_little_sliding_friction() -> None:
    # The paper's 10/15 V turn (omega ~ 0.9 rad/s): the damper alone would take
    # B/R_s omega ~ 0.3 N m, above mu_s f_n = 0.12 N m: the contact sits on the cone's surface,
    # where MuJoCo's forces are f_j = -f_n mu_j^2 jar_j / T, T = |(mu_j jar_j)| (its U space:
    # U_j = mu_j jar_j, f_j = -(f_n / T) U_j mu_j), so sum (f_j / mu_j)^2 = f_n^2: the torque
    # f_s leaves the wheel sliding friction mu sqrt(f_n^2 - (f_s / mu_s)^2) only.
    data = _twin(4, [(10.0, 15.0, 3000)])
    frictions = np.array([0.6, 0.6, 0.005])
    for wheel in (0, 1):
        rows = _rows(data, wheel)
        force, jar = data.efc_force[rows], _jar(data, rows)
        assert not _inside(data, rows)
        normal, friction = force[0], force[1:]
        assert np.hypot.reduce(friction / frictions) == pytest.approx(normal, rel=1e-9)
        spread = np.hypot.reduce(frictions * jar[1:])  # T
        assert friction == pytest.approx(-normal * frictions**2 * jar[1:] / spread, rel=1e-9)
        sliding = math.hypot(*friction[:2])
        assert sliding == pytest.approx(0.6 * math.sqrt(normal**2 - (friction[2] / 0.005) ** 2),
                                        rel=1e-9)  # fmt: skip
        # the torque takes most of the cone: under a fifth of mu f_n is left to slide on
        assert abs(friction[2]) > 0.95 * 0.005 * normal and sliding < 0.2 * 0.6 * normal


def test_the_cone_shares_itself_between_the_torque_and_the_sliding_friction() -> None:
    # One contact with D_n = D_t = 1, mu = 0.5 (impratio 1), mu_s = 0.01 m (l_s = mu_s / mu =
    # 0.02 m) and jar = (jar_n, jar_f, jar_l, jar_s) = (-1, 1.2, 0, 80 rad/s^2), by hand in
    # MuJoCo's U space: U = (mu jar_n, mu jar_f, mu_s jar_s) = (-0.5, 0.6, 0.8), N = -0.5,
    # T = |(0.6, 0.8)| = 1, N < mu T and mu N + T = 0.75 > 0: the middle zone, with
    # Dm = D_n / (mu^2 (1 + mu^2)) = 3.2: f_n = -Dm (N - mu T) mu = 1.6 N,
    # f_f = -(f_n / T) U_f mu = -0.48 N, f_s = -(f_n / T) U_s mu_s = -0.0128 N m. Check:
    # (0.48 / 0.5)^2 + (0.0128 / 0.01)^2 = 0.9216 + 1.6384 = 2.56 = f_n^2, the sliding force
    # mu sqrt(f_n^2 - (f_s / mu_s)^2) = 0.48 N. Without the torsional jar T = 0.6, f_n = 3.2 x
    # (0.5 + 0.3) x 0.5 = 1.28 N and the wheel slides with all of mu f_n = 0.64 N.
    problem = RobotConeProblem(a0=[0.0] * 6, mass=[1.0] * 6, arm_m=0.15, rho_m=0.05,
                               normal_rows=True, aref_normal=0.0, aref_forward=(0.0, 0.0),
                               aref_lateral=0.0, d_normal=1.0, d_tangent=1.0, mu_f=0.5, mu=0.5,
                               spin_lever_m=0.02, roll_lever_m=1e-4)  # fmt: skip
    lever = problem.spin_lever_m
    state = rotational_contact_state((-1.0, 1.2, 0.0, lever * 80.0, 0.0), problem)
    assert state.zone == MIDDLE
    normal, forward, lateral, spin, roll = state.force
    assert (normal, forward, lateral, lever * spin, roll) == pytest.approx(
        (1.6, -0.48, 0.0, -0.0128, 0.0), abs=1e-12)  # fmt: skip
    without = rotational_contact_state((-1.0, 1.2, 0.0, 0.0, 0.0), problem)
    assert (without.force[0], without.force[1]) == pytest.approx((1.28, -0.64), abs=1e-12)
    # inside the cone (mu^2 jar_n + mu |jar_t| <= 0) each row is its own damper: the torque is
    # -D_t l_s^2 jar_s = -4e-4 x 5 = -2e-3 N m for jar_s = 5 rad/s^2
    inside = rotational_contact_state((-1.0, 0.1, 0.0, lever * 5.0, 0.0), problem)
    assert inside.zone == BOTTOM
    assert (inside.force[0], lever * inside.force[3]) == pytest.approx((1.0, -2e-3), abs=1e-15)


@pytest.mark.parametrize(("condim", "voltages", "steps", "inside"), [
    (4, (10.0, 15.0), 3000, False), (6, (10.0, 15.0), 3000, False),
    (6, (10.0, 10.5), 2000, True), (6, (10.0, 15.0), 50, True),
])  # fmt: skip
def test_the_cone_law_solves_mujocos_constraint_problem(condim: int, voltages: tuple[float, float],
                                                        steps: int, inside: bool) -> None:
    # At one state of the twin, the cone law's accelerations (its primal problem with the
    # rotational rows as sliding rows of levers mu_j / mu, or inside the cone its closed form)
    # are MuJoCo's qacc: the same problem, solved to round-off by both.
    data = _twin(condim, [(*voltages, steps)], tolerance=0.0)
    theta = data.qpos[YAW]
    cos, sin = math.cos(theta), math.sin(theta)

    def chassis_axes(q: np.ndarray) -> list[float]:
        return [q[0] * cos + q[1] * sin, -q[0] * sin + q[1] * cos, *q[2:]]

    v, u, vz, omega, w1, w2 = chassis_axes(data.qvel)
    frictions = contact_frictions_m(condim, 0.005, 1e-4)
    law = ConeLaw(P, SoftConstraint(), normal_dynamics=True, bounce_speed_m_s=1e-4,
                  torsional_friction_m=frictions[0], rolling_friction_m=frictions[1])  # fmt: skip
    cone = ConeModel(law, lambda t: voltages[0], lambda t: voltages[1])
    a0 = chassis_axes(data.qacc_smooth)  # the motors' and the wheels' damping torques, gravity
    acceleration, _ = cone.solve(a0, -data.contact[0].dist, v, u, omega, w1, w2, vz)
    assert np.allclose(acceleration, chassis_axes(data.qacc), rtol=0, atol=1e-11)
    assert [_inside(data, _rows(data, wheel)) for wheel in (0, 1)] == [inside] * 2


COAST_S = 5.0
"""The straight runs below drive for this long, then coast."""


def _coast(from_V: float) -> Scenario:
    """A straight run at ``from_V`` for ``COAST_S``, then the motors at 0 V for 1.5 s: the
    wheels coast, braked by their motors' back EMF (k^2 / R = 0.02 N m s) and viscous friction
    (0.1 N m s)."""
    base = builtin_scenario("condim6_10_15")
    step = Step(before_V=from_V, after_V=0.0, time_s=COAST_S)
    return dataclasses.replace(base, name="coast", duration_s=COAST_S + 1.5, left_voltage=step,
                               right_voltage=step)  # fmt: skip


@pytest.mark.parametrize("from_V", [10.0, 15.0])
def test_a_coasting_wheel_is_braked_by_its_rolling_row(from_V: float) -> None:
    # A straight run (no yaw: the torsional row carries nothing) at U tends to w = (k U / R) /
    # (k^2 / R + B) = 16.7 rad/s at 10 V, 25 rad/s at 15 V, with the time constant
    # (J + m r^2 / 2) / (k^2 / R + B) = 1.72 s: 15.8 and 23.6 rad/s after 5 s. The rolling row
    # alone is a damper c_r = c (mu_r / mu)^2 = B m_c (1e-4 / 0.6)^2 = 1.35e-4 N m s/rad
    # (m_c = 1/R_f = 46.2 kg), capped at mu_r N = 1e-4 x 24.5 = 2.45e-3 N m, which it reaches
    # above w* = 18.2 rad/s. From 10 V the coasting wheel's c_r w <= 2.1e-3 N m stays inside
    # (beside a braking force F ~ m r w' / 2 ~ 1 N, 7% of mu N): the damper applies,
    # tau = -c_r w - m_r w'. From 15 V the damper would take 3.2e-3 N m: the torque stays on the
    # cone, |tau| = mu_r sqrt(N^2 - (F / mu)^2 - (F_lat / mu)^2) < c_r w, until the wheel slows
    # below w* (after 1.72 ln(23.6 / 18.2) = 0.45 s; 1.5 s of coasting ends at 9.9 rad/s).
    p = P
    contact = soft_contact(p, SoftConstraint())
    row = rotational_row(contact, 1e-4, p.friction_coefficient, p.wheel_normal_load_N)
    assert row.saturation_rate_rad_s == pytest.approx(18.2, rel=0.01)
    law = ConeLaw(p, SoftConstraint(), normal_dynamics=True, bounce_speed_m_s=1e-4,
                  torsional_friction_m=0.005, rolling_friction_m=1e-4)  # fmt: skip
    scenario = _coast(from_V)
    left, right = (lambda t: float(scenario.left_voltage(t))), (
        lambda t: float(scenario.right_voltage(t)))  # fmt: skip
    run = run_cone_law(law, left, right, scenario.sample_times_s, [COAST_S], "LSODA", 1e-10,
                       1e-12)  # fmt: skip
    model = ConeModel(law, left, right)
    after = run.t > COAST_S
    saturated = []
    for k in np.flatnonzero(after)[::10]:
        a, forces, _ = model.accelerations(run.states[k].tolist(), CONTACT)
        i1, w1 = run.states[k][0], run.states[k][2]
        normal, forward, lateral, torsion, rolling = forces[0]
        sink = -run.states[k][10]
        rho = p.wheel_radius_m - 0.5 * sink  # the contact point's lever, r - x/2
        # the row's weight 1/R_r = (mu_r / mu)^2 / R_1 at the wheel's current sink (it rises
        # from the rest sink while the cone's projection carries the load): R_1 = (1 - d)/d A,
        # A = 1/m + l^2 / (3 Iz) = 0.205 1/kg
        d = SoftConstraint().impedance(sink)
        weight = (1e-4 / 0.6) ** 2 * d / ((1.0 - d) * 0.205)
        # the wheel's own balance: J w' = k i - B w - rho F + tau_r
        assert p.rotor_inertia_kg_m2 * a[4] == pytest.approx(
            p.motor_constant_Nm_per_A * i1 - p.viscous_friction_Nm_s_per_rad * w1
            - rho * forward + rolling, rel=1e-9)  # fmt: skip
        damper = -weight * (B * w1 + a[4])
        cone = 1e-4 * math.sqrt(normal**2 - (forward / 0.6) ** 2 - (lateral / 0.6) ** 2)
        if rolling == pytest.approx(damper, rel=1e-9):
            assert abs(rolling) < cone
        else:  # on the cone: what is left of it after the sliding force
            assert abs(rolling) == pytest.approx(cone, rel=1e-9) and abs(rolling) < abs(damper)
            saturated.append(w1)
        assert abs(torsion) < 1e-12
    if from_V == 10.0:
        assert saturated == []
    else:
        assert saturated and min(saturated) > 0.95 * row.saturation_rate_rad_s
        assert run.states[-1][2] < row.saturation_rate_rad_s  # and back inside by the end


def test_mujocos_coasting_wheel_has_the_rolling_damper() -> None:
    # The twin's coast of the test above, from 10 V, half a second after the cut (w = 15.8
    # e^(-0.5 / 1.72) = 11.8 rad/s): the rolling rows (about the floor's two tangents) carry the
    # wheel's spin w along its axle; inside the cone their torque on the wheel is
    # -(w' + B w) / R_r, R_r = R_1 (mu / mu_r)^2: c_r w = 1.35e-4 x 11.8 = 1.6e-3 N m.
    data = _twin(6, [(10.0, 10.0, int(COAST_S * 1000)), (0.0, 0.0, 500)])
    rows = _rows(data, 0)
    jacobian = data.efc_J.reshape(data.nefc, -1)[rows]
    r, force = data.efc_R[rows], data.efc_force[rows]
    assert _inside(data, rows)
    assert r[4] / r[1] == pytest.approx(r[5] / r[1]) == pytest.approx((0.6 / 1e-4) ** 2)
    spin, rate = data.qvel[LEFT], data.qacc[LEFT]
    torque = jacobian[4:, LEFT] @ force[4:]  # the rolling rows' torque on the wheel's hinge
    assert np.hypot(*jacobian[4:, LEFT]) == pytest.approx(1.0, abs=1e-12)
    assert torque == pytest.approx(-(rate + B * spin) / r[4], rel=1e-9)
    assert 10.0 < spin < 14.0 and 1.3e-3 < -torque < 1.9e-3


def _turn(left_V: float, right_V: float, effects: tuple[str, ...], duration_s: float = 2.0,
          **rows: float) -> Scenario:  # fmt: skip
    base = builtin_scenario("condim6_10_15")
    scenario = dataclasses.replace(base, duration_s=duration_s, left_voltage=Constant(left_V),
                                   right_voltage=Constant(right_V))  # fmt: skip
    options = ReferenceOptions(contact_law="soft", soft_effects=effects, rtol=1e-10, atol=1e-12,
                               **rows)  # fmt: skip
    return scenario.with_options("reference", options)


def test_inside_the_cone_the_cone_law_with_rows_is_the_graphs_soft_law() -> None:
    # The slow turn of the torsional test: both rows inside the cone all along, where the
    # cone law's closed form is the graph's linear law (each row a sliding row of lever l_j =
    # mu_j / mu: torque -l_j^2 (c J nu + m_c J qacc)): the same trajectory and torques.
    rows = {"torsional_friction_m": 0.005, "rolling_friction_m": 1e-4}
    cone = simulate_reference(_turn(10.0, 10.5, SOFT_EFFECTS, **rows))
    graph = simulate_reference(_turn(10.0, 10.5, SOFT_EFFECTS[:3], **rows))
    assert np.max(np.hypot(cone.x - graph.x, cone.y - graph.y)) < 1e-8
    for key in ("torsion1_N_m", "torsion2_N_m", "rolling1_N_m", "rolling2_N_m"):
        assert np.allclose(cone.extras[key], graph.extras[key], rtol=1e-6, atol=1e-10), key
    # the torsional damper on the yaw rate, B m_c (mu_s / mu)^2 = 0.34 N m s/rad per wheel
    assert graph.extras["torsion1_N_m"][-1] == pytest.approx(-0.34 * graph.theta_dot[-1], rel=0.01)


def test_the_prediction_solves_the_rows_linear_law() -> None:
    # The 10/15 V turn on the linear law with both rows as unbounded dampers (its torsional
    # torque 0.35 N m per wheel, three times the cap the cone would put on it): the closed-form
    # prediction (the rows as more rows of predict's linear system) is the graph's solution.
    effects = SOFT_EFFECTS[:3]
    rows = {"torsional_friction_m": 0.005, "rolling_friction_m": 1e-4}
    without, with_rows = _turn(10.0, 15.0, effects, 10.0), _turn(10.0, 15.0, effects, 10.0, **rows)
    shift = (simulate_reference(with_rows).final_position_m
             - simulate_reference(without).final_position_m)  # fmt: skip
    predicted = [predicted_path(s, contact_model(s.parameters, s.options["reference"]))
                 for s in (without, with_rows)]  # type: ignore[arg-type]  # fmt: skip
    predicted_shift = predicted[1].final_position_m - predicted[0].final_position_m
    assert np.linalg.norm(shift) > 1.0  # the unbounded torsional damper brakes the turn hard
    assert np.linalg.norm(predicted_shift - shift) < 1e-6 * np.linalg.norm(shift)


def test_the_budget_takes_the_rows_the_twins_condim_has() -> None:
    # planar sphere wheels in the elliptic cone: condim 6 adds a torsional and a rolling step
    # after the condim-3 contact's, condim 4 a torsional one; the free chassis, the pyramidal
    # cone and other wheel shapes keep condim unexplained.
    base = builtin_scenario("condim6_10_15")
    names = [name for name, _ in budget_stages(base)]
    assert names[-3:] == ["normal dynamics", "torsional friction", "rolling friction"]
    assert unexplained_settings(base) == ()
    four = base.with_options("mujoco", MujocoOptions(condim=4))
    assert [name for name, _ in budget_stages(four)][-1] == "torsional friction"
    _, stage = budget_stages(base)[-1]
    options = stage.options["reference"]
    assert (options.torsional_friction_m, options.rolling_friction_m) == (0.005, 1e-4)
    for other in (MujocoOptions(variant="free", condim=4), MujocoOptions(cone="pyramidal",
                                                                         condim=6),
                  MujocoOptions(wheel_geometry="cylinder", condim=4)):  # fmt: skip
        elsewhere = base.with_options("mujoco", other)
        assert any(s.startswith("mujoco.condim") for s in unexplained_settings(elsewhere))
        assert "torsional friction" not in {name for name, _ in budget_stages(elsewhere)}
    # a reference that already has the twin's rows takes no step for them
    taken = base.with_options("reference", ReferenceOptions(
        contact_law="soft", torsional_friction_m=0.005, rolling_friction_m=1e-4))  # fmt: skip
    assert not {"torsional friction", "rolling friction"} & {n for n, _ in budget_stages(taken)}
