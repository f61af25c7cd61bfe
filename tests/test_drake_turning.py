"""The Drake twin's turning budget (``ddxval_drake.turning``) against hand-derived numbers.

Skipped where pydrake is not importable. Paper parameters: L = 0.05 H, R = 0.5 ohm,
k = 0.1 N m/A, J = 0.2 kg m^2, B = 0.1 N m s/rad, r = 0.05 m, m = 5 kg, l = 0.15 m,
Iz = 1.5 kg m^2, mu = 0.6, N = m g / 2 = 24.525 N; Drake defaults k_c = 5e5 N/m,
v_s = 1e-4 m/s, dt = 1 ms; the reference's coulomb law at v_ref = 0.01 m/s.
"""

from __future__ import annotations

import math
import sys

import numpy as np
import pytest

if sys.version_info < (3, 12):
    pytest.skip("Drake needs Python >= 3.12 (no 3.11 wheel)", allow_module_level=True)
pytest.importorskip("pydrake", reason="pydrake is not installed: pip install -e '.[drake]'")

from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.scenario import paper_scenario
from ddxval.trajectory import Trajectory
from ddxval_drake import sap
from ddxval_drake.budget import straight_budget
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import simulate
from ddxval_drake.turning import TurningBudget, TurnModel, budget_scenario, turning_budget

MU_N = 0.6 * 24.525  # 14.715 N: each wheel's friction limit
C_REF, C_DRAKE = MU_N / 0.01, MU_N / 1.0e-4  # 1471.5 and 147150 N s/m: the creep slopes
SINK_M = 5.0 * 9.81 / (2.0 * 5.0e5)  # 4.905e-5 m
EPS = SINK_M / (2.0 * 0.05)  # 4.905e-4: the rolling radius' relative shortfall sink / (2 r)
# Steady free-running wheel speeds U k / (R B + k^2) at 10 and 15 V (no net traction in a
# steady turn): 16.667 and 25.0 rad/s, so v = r (w1 + w2) / 2 = 1.0417 m/s and
# w_z = r (w2 - w1) / (2 l) = 1.3889 rad/s.
MOTOR_GAIN_S = 0.5 / (0.5 * 0.1 + 0.1**2)  # R / (R B + k^2) = 8.333 s per kg m^2
V_SS, YAW_SS = 0.05 * (16.6667 + 25.0) / 2.0, 0.05 * (25.0 - 16.6667) / 0.3


def turn(duration_s: float, dt: float) -> Trajectory:
    scenario = paper_scenario("turn_10_15", 10.0, 15.0, duration_s=duration_s)
    return simulate(scenario.with_options("drake", DrakeOptions(time_step_s=dt)))


@pytest.fixture(scope="module")
def budget_20s() -> TurningBudget:
    return turning_budget(PAPER_PARAMETERS, DrakeOptions(), (10.0, 15.0), 20.0, 0.01)


@pytest.fixture(scope="module")
def turn_4s_1ms() -> Trajectory:
    return turn(4.0, 0.001)


@pytest.fixture(scope="module")
def turn_20s_1ms() -> Trajectory:
    return turn(20.0, 0.001)


def test_creep_step_is_the_traction_impulses_slip(budget_20s: TurningBudget) -> None:
    # Each wheel centre lags its rim by F_n / c while pushing, so a stiffer creep gains
    # (1/c_ref - 1/c) times each wheel's traction impulse. Their sum is m v (forward), their
    # difference Iz w_z / l (yaw), so the path gains (1/c_ref - 1/c) m v / 2 = 1.75 mm and the
    # heading (1/c_ref - 1/c) Iz w_z / (2 l^2) = 0.0311 rad.
    reference, creep = budget_20s.runs[0], budget_20s.runs[1]
    lag = 1.0 / C_REF - 1.0 / C_DRAKE
    assert creep.path_m - reference.path_m == pytest.approx(lag * 5.0 * V_SS / 2.0, rel=0.03)
    heading = lag * 1.5 * YAW_SS / (2.0 * 0.15**2)
    assert creep.theta_rad - reference.theta_rad == pytest.approx(heading, rel=0.015)


def test_rolling_radius_step_shortens_the_path_and_speeds_the_spin_up(
    budget_20s: TurningBudget,
) -> None:
    # Rolling on r (1 - eps) scales v and w_z by (1 - eps) at equal wheel speeds, and lowers
    # the inertia the wheels see: the yaw mode's time constant tau_d = (J + Iz r^2 / (2 l^2))
    # R / (R B + k^2) = 2.361 s falls by 2 eps (Iz r^2 / (2 l^2)) R / (R B + k^2) = 1.389 eps s,
    # so theta = w_z (T - tau_d) changes by -eps theta (1 - 1.389 s / (T - tau_d)), and the
    # path, mode (J + m r^2 / 2), by -eps s (1 - 0.104 s / (T - tau_c)).
    creep, radius = budget_20s.runs[1], budget_20s.runs[2]
    yaw_lag_s = creep.theta_rad / YAW_SS  # T - tau_d
    yaw_shift = 2.0 * (1.5 * 0.05**2 / (2.0 * 0.15**2)) * MOTOR_GAIN_S
    expected = -EPS * creep.theta_rad * (1.0 - yaw_shift / yaw_lag_s)
    assert radius.theta_rad - creep.theta_rad == pytest.approx(expected, rel=0.005)
    path_shift = 2.0 * (5.0 * 0.05**2 / 2.0) * MOTOR_GAIN_S
    expected = -EPS * creep.path_m * (1.0 - path_shift / (creep.path_m / V_SS))
    assert radius.path_m - creep.path_m == pytest.approx(expected, rel=0.005)


def test_side_slip_is_drakes_friction_across_the_wheel(budget_20s: TurningBudget) -> None:
    # Steady turn: 2 mu N |u| / sqrt(u^2 + v_s^2) = m v w_z, so u = -v_s q / sqrt(1 - q^2),
    # q = m v w_z / (2 mu N) = 0.2455: -2.5325e-5 m/s (the linear slope alone: -2.455e-5).
    drake = budget_20s.drake
    q = 5.0 * drake.v_m_s * drake.yaw_rate_rad_s / (2.0 * MU_N)
    assert drake.u_m_s == pytest.approx(-1.0e-4 * q / math.sqrt(1.0 - q * q), rel=1e-3)
    # The drift u n integrated around the circle, |u| / w_z |t_end - t_0| <= 2 |u| / w_z:
    # under 0.04 mm, nothing beside the other steps.
    assert np.linalg.norm(budget_20s.side_slip_m) < 2.0 * abs(drake.u_m_s) / YAW_SS


def test_drakes_lateral_velocity_is_the_side_slip_a_step_behind(turn_4s_1ms: Trajectory) -> None:
    # The readout projects the step's velocity, set by friction at the step's start heading,
    # on the heading after it (theta advanced by w_z dt): -v w_z dt on top of the side-slip u.
    run = turn_4s_1ms
    v, yaw = run.v[-1], run.theta_dot[-1]
    q = 5.0 * v * yaw / (2.0 * MU_N)
    side_slip = -1.0e-4 * q / math.sqrt(1.0 - q * q)  # -1.8175e-5 m/s (linear: -1.788e-5)
    lateral = run.extras["lateral_velocity_m_s"][-1]
    assert lateral + v * yaw * 0.001 == pytest.approx(side_slip, rel=0.005)


def test_a_turning_robot_never_freezes(budget_20s: TurningBudget) -> None:
    # At the steady turn the step's momentum change at the previous velocities is at least
    # its centripetal part, dt sqrt(m) v w_z = 1e-3 * 2.236 * 1.041 * 1.388 = 3.23e-3, against
    # eps_r |A^(1/2) v| = 1e-6 sqrt(5 * 1.084 + 1.5 * 1.926 + 0.2001 (16.667^2 + 25^2))
    # = 1.38e-5: SAP's test never passes at the warm start, so every step takes a Newton step.
    t = np.arange(budget_20s.stopping.iterations.shape[0]) * 0.001
    assert np.all(budget_20s.stopping.iterations[t > 0.5] >= 1)
    # Solved to round-off, every step takes at least two.
    assert np.all(budget_20s.exact.iterations[t > 0.5] >= 2)


def test_on_a_straight_run_saps_stopping_is_the_closed_form_freeze() -> None:
    # 10/10 V: the replica's SAP step is the freeze of ``budget.straight_budget`` (the robot
    # keeps its velocities from t_f on, once the deficit's rate delta / tau per step is eps_r
    # of the speed: delta_f = eps_r w tau / dt, tau = (J + m r^2 / 2) R / (R B + k^2)
    # = 1.719 s), which loses r_e delta_f ((T - t_f) - tau (1 - exp(-(T - t_f) / tau))).
    budget = turning_budget(PAPER_PARAMETERS, DrakeOptions(), (10.0, 10.0), 20.0, 0.01)
    straight = straight_budget(PAPER_PARAMETERS, DrakeOptions(), 10.0, 20.0, 0.01)
    tau, t_f = (0.2 + 5.0 * 0.05**2 / 2.0) * MOTOR_GAIN_S, straight.drake.freeze_s
    delta = 10.0 * 0.1 / (0.5 * 0.1 + 0.1**2) - straight.drake.w_rad_s
    lost = 0.05 * delta * ((20.0 - t_f) - tau * (1.0 - math.exp(-(20.0 - t_f) / tau)))
    assert budget.sap_stopping_m[0] == pytest.approx(-lost, rel=0.01)  # -10.40 mm
    assert budget.sap_stopping_m[0] == pytest.approx(straight.sap_tolerance_m, rel=1e-3)
    assert abs(budget.sap_stopping_m[1]) < 1e-12
    # The replica freezes there too: no Newton step from about t_f on.
    t = np.arange(budget.stopping.iterations.shape[0]) * 0.001
    frozen = t[budget.stopping.iterations == 0]
    assert frozen[1] == pytest.approx(t_f, abs=0.05)
    assert np.all(budget.stopping.iterations[t > 12.0] == 0)


def test_turning_budget_closes_on_drakes_time_step(
    budget_20s: TurningBudget, turn_20s_1ms: Trajectory
) -> None:
    # 20 s at 10/15 V, SAP's leftover included: the chain's end plus SAP's stopping step is
    # the replica solved to round-off, so what remains of Drake's run is its first-order
    # time-step error, twice as large at 2 ms.
    budget = budget_20s
    coulomb = ReferenceOptions(contact_law="coulomb", slip_scale_m_s=0.01, method="BDF")
    scenario = paper_scenario("turn_10_15", 10.0, 15.0, duration_s=20.0)
    reference = REFERENCE.simulate(scenario.with_options("reference", coulomb))
    end = np.array([reference.x[-1], reference.y[-1]])
    assert np.linalg.norm(budget.reference.position_m - end) < 5e-6
    drake = np.array([turn_20s_1ms.x[-1], turn_20s_1ms.y[-1]])
    divergence = drake - end  # 18.7 mm
    explained = budget.creep_m + budget.rolling_radius_m + budget.side_slip_m
    residual = divergence - explained - budget.sap_stopping_m
    # Without SAP's step the residual (25.9 mm) exceeds the divergence; with it, 0.9 mm.
    assert np.linalg.norm(divergence - explained) > np.linalg.norm(divergence)
    assert np.linalg.norm(residual) < 0.06 * np.linalg.norm(divergence)
    options = DrakeOptions(time_step_s=0.002)
    twin = budget_scenario(PAPER_PARAMETERS, options, (10.0, 15.0), 20.0)
    stopping = sap.replicate(twin, options).final_position_m
    exact = sap.replicate(twin, options, sap.ROUND_OFF_TOLERANCE).final_position_m
    residual_2ms = turn(20.0, 0.002).final_position_m - budget.drake.position_m - (stopping - exact)
    assert np.linalg.norm(residual_2ms) / np.linalg.norm(residual) == pytest.approx(2.0, rel=0.02)


def test_saps_leftover_grows_as_the_step_shrinks(budget_20s: TurningBudget) -> None:
    # What SAP keeps is up to eps_r of the momentum each step, a force of order eps_r / dt:
    # at 0.5 ms the leftover sets in earlier (9.7 s instead of 11.3 s, the first single Newton
    # step after the transients) and each step's is kept twice as often, so the shift grows.
    options = DrakeOptions(time_step_s=0.0005)
    twin = budget_scenario(PAPER_PARAMETERS, options, (10.0, 15.0), 20.0)
    stopping = sap.replicate(twin, options)
    exact = sap.replicate(twin, options, sap.ROUND_OFF_TOLERANCE)
    shift = np.linalg.norm(stopping.final_position_m - exact.final_position_m)
    assert shift > 2.0 * np.linalg.norm(budget_20s.sap_stopping_m)  # 66 mm against 25 mm
    for run, onset in ((budget_20s.stopping, 11.3), (stopping, 9.7)):
        t = np.arange(run.iterations.shape[0]) * run.time_step_s
        assert t[(t > 5.0) & (run.iterations == 1)][0] == pytest.approx(onset, abs=0.05)


def test_side_slip_needs_drakes_lateral_friction() -> None:
    # The coulomb law has no lateral row, so a lateral velocity would drift unresisted.
    with pytest.raises(ParameterError, match="side_slip"):
        TurnModel("coulomb", 0.01, 0.05, side_slip=True)
