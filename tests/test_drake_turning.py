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
from ddxval_drake import contact
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import simulate
from ddxval_drake.turning import (
    TurningBudget,
    TurnModel,
    leftover_onset_s,
    turning_budget,
    turning_run,
)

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


def test_a_turning_robot_never_passes_saps_freeze_test(budget_20s: TurningBudget) -> None:
    # At the steady turn the step's momentum change is at least its centripetal part,
    # dt sqrt(m) v w_z = 1e-3 * 2.236 * 1.041 * 1.388 = 3.23e-3, against eps_r |A^(1/2) v| =
    # 1e-6 sqrt(5 * 1.084 + 1.5 * 1.926 + 0.2001 (16.667^2 + 25^2)) = 1.38e-5: no freeze.
    assert budget_20s.drake.freeze_s == 20.0
    np.testing.assert_array_equal(budget_20s.sap_tolerance_m, [0.0, 0.0])


def test_the_freeze_test_is_the_straight_runs_on_a_straight_run() -> None:
    # 10/10 V: with w_z = 0 the test is budget.straight_run's, so the freeze sets in where the
    # deficit's rate delta / tau per step is eps_r of the speed, delta_f = eps_r w tau / dt,
    # tau = (J + m r^2 / 2) R / (R B + k^2) = 1.719 s (0.0286 rad/s), and loses
    # r_e delta_f ((T - t_f) - tau (1 - exp(-(T - t_f) / tau))) of distance.
    r_e = contact.rolling_radius_m(PAPER_PARAMETERS, DrakeOptions())
    model = TurnModel("drake", 1.0e-4, r_e, side_slip=True)
    free = turning_run(PAPER_PARAMETERS, (10.0, 10.0), 20.0, model)
    frozen = turning_run(PAPER_PARAMETERS, (10.0, 10.0), 20.0, TurnModel(
        "drake", 1.0e-4, r_e, side_slip=True, freeze_time_step_s=0.001))  # fmt: skip
    tau, t_f = (0.2 + 5.0 * 0.05**2 / 2.0) * MOTOR_GAIN_S, frozen.freeze_s
    delta = 10.0 * 0.1 / (0.5 * 0.1 + 0.1**2) - frozen.wheel_rad_s[0]
    assert delta == pytest.approx(1e-6 * frozen.wheel_rad_s[0] * tau / 0.001, rel=0.02)
    lost = r_e * delta * ((20.0 - t_f) - tau * (1.0 - math.exp(-(20.0 - t_f) / tau)))
    assert frozen.position_m[0] - free.position_m[0] == pytest.approx(-lost, rel=0.01)
    assert abs(frozen.position_m[1]) < 1e-12


def test_turning_budget_closes_on_drakes_time_step(turn_4s_1ms: Trajectory) -> None:
    # 4 s at 10/15 V, before SAP's leftover sets in (11.6 s at 1 ms, 13.0 s at 2 ms): the
    # chain's end is Drake's equations, so what remains is Drake's first-order time-step
    # error, twice as large at 2 ms.
    budget = turning_budget(PAPER_PARAMETERS, DrakeOptions(), (10.0, 15.0), 4.0, 0.01)
    coulomb = ReferenceOptions(contact_law="coulomb", slip_scale_m_s=0.01, method="BDF")
    scenario = paper_scenario("turn_10_15", 10.0, 15.0, duration_s=4.0)
    reference = REFERENCE.simulate(scenario.with_options("reference", coulomb))
    end = np.array([reference.x[-1], reference.y[-1]])
    assert np.linalg.norm(budget.reference.position_m - end) < 5e-6
    drake = np.array([turn_4s_1ms.x[-1], turn_4s_1ms.y[-1]])
    divergence = drake - end  # 26.7 mm
    explained = budget.creep_m + budget.rolling_radius_m + budget.side_slip_m
    residual = divergence - explained
    assert np.linalg.norm(residual) < 0.05 * np.linalg.norm(divergence)
    run_2ms = turn(4.0, 0.002)
    residual_2ms = np.array([run_2ms.x[-1], run_2ms.y[-1]]) - budget.drake.position_m
    assert np.linalg.norm(residual_2ms) / np.linalg.norm(residual) == pytest.approx(2.0, rel=0.1)


def test_saps_leftover_sets_in_with_the_non_centripetal_change() -> None:
    # At 2 ms the momentum change without its centripetal part meets SAP's tolerance near
    # 13 s (at 1 ms near 11.6 s: like the straight run's freeze, earlier as dt shrinks). Before
    # it Drake's yaw rate follows its equations to within its first-order error (7e-5 rad/s
    # at 6 s and 1 ms, decaying with the yaw transient); after it the chassis lags: a leftover
    # no closed form gives (``ddxval_drake.turning``), here only seen to be 5x larger.
    options = DrakeOptions(time_step_s=0.002)
    onset = leftover_onset_s(PAPER_PARAMETERS, options, (10.0, 15.0), 20.0)
    assert 12.5 < onset < 13.5
    run = turn(17.0, 0.002)
    model = TurnModel("drake", 1.0e-4, contact.rolling_radius_m(PAPER_PARAMETERS, options), True)
    before = turning_run(PAPER_PARAMETERS, (10.0, 15.0), 12.0, model)
    after = turning_run(PAPER_PARAMETERS, (10.0, 15.0), 17.0, model)
    k = int(np.searchsorted(run.t, 12.0 - 1e-9))
    assert abs(run.theta_dot[k] - before.yaw_rate_rad_s) < 1.0e-4
    assert after.yaw_rate_rad_s - run.theta_dot[-1] > 5.0e-4


def test_side_slip_needs_drakes_lateral_friction() -> None:
    # The coulomb law has no lateral row, so a lateral velocity would drift unresisted.
    with pytest.raises(ParameterError, match="side_slip"):
        TurnModel("coulomb", 0.01, 0.05, side_slip=True)
