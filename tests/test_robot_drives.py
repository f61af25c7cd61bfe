"""The reference's drives on the three test robots against hand derivations: each actuator
kind's steady wheel speed and its approach to it, a steady turn with the centre of mass off the
axle, the control range and the force range clamping as MuJoCo clamps them, a mirrored wheel.

Notation (each wheel, its forward sense): J the wheel's spin inertia with the armature, B the
joint's damping, G the gear, r the radius, l half the track, m the robot's mass, d its centre
of mass ahead of the axle. The actuator's torque at the wheel: a torque motor's tau = G g u, a
velocity servo's tau = G kv (s u - G w) (s = gain / kv, 1 for MuJoCo's ``velocity``), a DC
motor's tau = G k i with L di/dt = U - R i - k G w.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve

from ddxval.compare.inputs.scenario_file import scenario_from_table
from ddxval.reference.simulator import simulate_reference
from ddxval.scenario import Scenario
from ddxval.scenario_robot import ScenarioRobot

ROBOTS = Path(__file__).resolve().parent / "robots"
TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def robot_scenario(robot: str, left: float, right: float, duration_s: float,
                   law: str = "rigid") -> Scenario:  # fmt: skip
    """A scenario on a test robot, read as a scenario file's table, constant commands."""
    table = {
        "name": "drive", "duration_s": duration_s, "robot": f"{robot}.xml",
        "left_command": {"type": "constant", "value": left},
        "right_command": {"type": "constant", "value": right},
        "reference": {"contact_law": law, **TIGHT},
    }  # fmt: skip
    return scenario_from_table("test", table, ROBOTS)


def rolling_mass(scenario: Scenario) -> float:
    """sum I_b / r_b^2 over the robot's ball casters: a ball rolling without sliding spins at
    |v_c| / r_b, so its spin's kinetic energy I_b v_c^2 / (2 r_b^2) is that of a mass I_b / r_b^2
    moving with its centre (it carries no weight)."""
    robot = scenario.robot.robot  # type: ignore[union-attr]
    return sum(c.inertia_kg_m2 / c.radius_m**2 for c in robot.casters if c.kind == "ball")


def straight_inertia(scenario: Scenario) -> float:
    """J_eff = J + (m + m_r) r^2 / 2: driving straight without slip (the rigid law), each wheel
    also accelerates half the robot, (m + m_r) dv/dt = F1 + F2 and v = r w (the caster's mass
    is in m, its ball's rolling mass m_r: ``rolling_mass``)."""
    p = scenario.parameters
    return p.rotor_inertia_kg_m2 + (p.mass_kg + rolling_mass(scenario)) * p.wheel_radius_m**2 / 2.0


def test_a_torque_motor_drives_straight_to_G_g_u_over_B() -> None:
    # geared_spheres: torque motors behind 20:1, gain 1, B = 0.01 N m s. Straight, rigid:
    # J_eff dw/dt = G g u - B w, so w = (G g u / B)(1 - exp(-t B / J_eff)): w_ss = 8 rad/s at
    # u = 0.004 N m, the time constant J_eff / B = 5.24 s.
    scenario = robot_scenario("geared_spheres", 0.004, 0.004, 30.0)
    a = scenario.robot.robot.actuator  # type: ignore[union-attr]
    B = a.damping_Nm_s_per_rad
    steady = abs(a.gear) * a.gain * 0.004 / B
    assert steady == pytest.approx(8.0)
    tau = straight_inertia(scenario) / B
    run = simulate_reference(scenario)
    expected = steady * (1.0 - np.exp(-run.t / tau))
    np.testing.assert_allclose(run.w1, expected, rtol=1e-7, atol=1e-9)
    np.testing.assert_allclose(run.w2, expected, rtol=1e-7, atol=1e-9)
    assert np.all(np.isnan(run.i1))  # a torque motor has no current


def test_a_velocity_servo_drives_to_where_kv_balances_the_damping() -> None:
    # velocity_cylinders: kv = 2, G = 1, B = 0: J_eff dw/dt = G kv (u - G w) - B w, so
    # w_ss = G kv u / (B + G^2 kv) = u, approached with the time constant J_eff / (B + G^2 kv).
    scenario = robot_scenario("velocity_cylinders", 3.0, 3.0, 0.2)
    a = scenario.robot.robot.actuator  # type: ignore[union-attr]
    G, kv, B = abs(a.gear), a.damping_gain_Nm_s_per_rad, a.damping_Nm_s_per_rad
    steady = G * kv * 3.0 / (B + G * G * kv)
    tau = straight_inertia(scenario) / (B + G * G * kv)
    run = simulate_reference(scenario)
    np.testing.assert_allclose(run.w1, steady * (1.0 - np.exp(-run.t / tau)), rtol=1e-7,
                               atol=1e-9)  # fmt: skip
    assert run.w1[-1] == pytest.approx(3.0, rel=1e-6)


def test_a_geared_dc_motor_drives_to_U_k_over_R_B_plus_k_squared() -> None:
    # planar_dcmotors: R = 1.2, k = 0.05, G = 5, B = 0.02, its right axle mirrored (a positive
    # voltage drives it backward): with U = 6 V on the left and -6 V on the right both wheels
    # drive forward. Steady, L di/dt = 0 = U - R i - k G w and G k i = B w, so
    # w = U k G / (R B + (k G)^2) = 1.5 / 0.0865 = 17.341 rad/s and i = B w / (k G).
    scenario = robot_scenario("planar_dcmotors", 6.0, -6.0, 5.0)
    a = scenario.robot.robot.actuator  # type: ignore[union-attr]
    kG, R, B = a.motor_constant_Nm_per_A * abs(a.gear), a.resistance_ohm, a.damping_Nm_s_per_rad
    steady = 6.0 * kG / (R * B + kG * kG)
    assert steady == pytest.approx(1.5 / 0.0865)
    run = simulate_reference(scenario)
    assert run.w1[-1] == pytest.approx(steady, rel=1e-8)
    assert run.w2[-1] == pytest.approx(steady, rel=1e-8)
    assert run.theta_dot[-1] == pytest.approx(0.0, abs=1e-9)
    # the currents in each wheel's forward sense: the mirrored wheel's is the positive one
    assert run.i1[-1] == pytest.approx(B * steady / kG, rel=1e-8)
    assert run.i2[-1] == pytest.approx(B * steady / kG, rel=1e-8)


def _steady_turn(scenario: Scenario, torque: object) -> tuple[float, float]:
    """The steady turn's wheel speeds with the centre of mass d ahead of the axle, no slip.

    In the chassis frame the centre of mass accelerates by (dv/dt - d omega^2, v omega +
    d domega/dt) (the axle has no lateral speed); steady, m (-d omega^2) = F1 + F2 along the
    heading, and about the centre of mass the lateral ground force m v omega, which acts at the
    axle, d behind it, balances the wheels' l (F2 - F1): F2 - F1 = m d v omega / l. Each wheel:
    tau(w) = B w + r F. Solved for (w1, w2) with v = r (w1 + w2) / 2, omega = r (w2 - w1)/(2 l).
    A ball caster's rolling mass m_r (``rolling_mass``) at its centre x_b turns with the
    chassis too: m and d are then the inertial m + m_r and (m d + m_r x_b) / (m + m_r).
    """
    p = scenario.parameters
    robot = scenario.robot.robot  # type: ignore[union-attr]
    r, half, B = p.wheel_radius_m, p.half_axle_m, p.viscous_friction_Nm_s_per_rad
    balls = [c for c in robot.casters if c.kind == "ball"]
    rolled = [(c.inertia_kg_m2 / c.radius_m**2, c.position_m[0]) for c in balls]
    m = p.mass_kg + sum(mass for mass, _ in rolled)
    d = (p.mass_kg * float(robot.centre_of_mass_m[0]) + sum(mass * x for mass, x in rolled)) / m

    def balance(w: np.ndarray) -> list[float]:
        v, omega = r * (w[0] + w[1]) / 2.0, r * (w[1] - w[0]) / (2.0 * half)
        total, difference = -m * d * omega**2, m * d * v * omega / half
        forces = ((total - difference) / 2.0, (total + difference) / 2.0)
        return [torque(side, w[side]) - B * w[side] - r * forces[side]  # type: ignore[operator]
                for side in (0, 1)]  # fmt: skip

    w1, w2 = fsolve(balance, [1.0, 1.0], xtol=1e-14)
    return float(w1), float(w2)


CASES = {
    # robot: (left, right command, duration, torque(side, w) at the wheel in its forward sense)
    "geared_spheres": (0.004, 0.005, 120.0,
                       lambda a, u: lambda side, w: abs(a.gear) * a.gain * u[side]),
    "velocity_cylinders": (3.0, 4.0, 2.0,
                           lambda a, u: lambda side, w: abs(a.gear) * a.damping_gain_Nm_s_per_rad
                           * (u[side] - abs(a.gear) * w)),
    "planar_dcmotors": (6.0, -4.0, 5.0,
                        lambda a, u: lambda side, w: a.motor_constant_Nm_per_A * abs(a.gear)
                        * (u[side] - a.motor_constant_Nm_per_A * abs(a.gear) * w)
                        / a.resistance_ohm),
}  # fmt: skip


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_steady_turn_with_the_centre_of_mass_off_the_axle(name: str) -> None:
    left, right, duration, law = CASES[name]
    scenario = robot_scenario(name, left, right, duration)
    robot = scenario.robot.robot  # type: ignore[union-attr]
    forward = (left * robot.left_direction, right * robot.right_direction)
    w1, w2 = _steady_turn(scenario, law(robot.actuator, forward))
    run = simulate_reference(scenario)
    assert (run.w1[-1], run.w2[-1]) == pytest.approx((w1, w2), rel=1e-6)
    # the turning radius: the axle midpoint's v / omega, the centre of mass' on the circle
    # of radius sqrt((v / omega)^2 + d^2) about the same centre
    p = scenario.parameters
    v, omega = p.wheel_radius_m * (w1 + w2) / 2, p.wheel_radius_m * (w2 - w1) / (2 * p.half_axle_m)
    d = float(robot.centre_of_mass_m[0])
    speed = np.hypot(np.gradient(run.x, run.t), np.gradient(run.y, run.t))[-50:-1]
    np.testing.assert_allclose(speed / abs(run.theta_dot[-50:-1]),
                               math.hypot(v / omega, d), rtol=1e-4)  # fmt: skip


def test_the_command_is_clamped_to_the_control_range_first() -> None:
    # velocity_cylinders' ctrlrange is +-6 rad/s: a command of 8 drives as 6 (MuJoCo clamps
    # ctrl before the actuator sees it), so w_ss = 6; -7 drives as -6 (driving straight
    # backward: both wheels alike, no turn).
    for command, steady in ((8.0, 6.0), (-7.0, -6.0)):
        run = simulate_reference(robot_scenario("velocity_cylinders", command, command, 0.5))
        assert (run.w1[-1], run.w2[-1]) == pytest.approx((steady, steady), rel=1e-8)


def test_a_force_limited_velocity_servo_saturates_then_settles() -> None:
    # velocity_cylinders with forcerange +-0.05 N: kv (u - w) = 2 x 3 = 6 N > 0.05 N at rest,
    # so the servo pushes 0.05 N m (G = 1, B = 0): w = F t / J_eff, linear, until
    # kv (u - w) = F at w1 = u - F / kv, t1 = w1 J_eff / F; then the unsaturated servo's
    # exponential, w = u - (F / kv) exp(-(t - t1) kv / J_eff).
    scenario = robot_scenario("velocity_cylinders", 3.0, 3.0, 1.5)
    robot = scenario.robot  # type: ignore[union-attr]
    assert robot is not None
    actuator = dataclasses.replace(robot.robot.actuator, force_range=(-0.05, 0.05))
    limited = dataclasses.replace(robot.robot, actuator=actuator)
    scenario = scenario.replace(robot=ScenarioRobot(limited, robot.mjcf_xml, robot.source))
    J, F, kv, u = straight_inertia(scenario), 0.05, 2.0, 3.0
    w_exit = u - F / kv
    t_exit = w_exit * J / F
    run = simulate_reference(scenario)
    t = run.t
    expected = np.where(t < t_exit, F * t / J, u - F / kv * np.exp(-(t - t_exit) * kv / J))
    np.testing.assert_allclose(run.w1, expected, rtol=1e-6, atol=1e-6)
    assert 0.5 < t_exit < 1.0  # both pieces are in the run
