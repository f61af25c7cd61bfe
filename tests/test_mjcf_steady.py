"""Steady states of the paper's two experiments (Figs. 4 and 5), derived by hand.

At steady state the wheels neither accelerate nor push (no losses act on the chassis), so each
motor is free-running: k i = B w and U = R i + k w give w = U k / (R B + k^2) and i = B w / k.
Paper numbers: R B + k^2 = 0.05 + 0.01 = 0.06, so w = U / 0.6: 10 V -> 16.667 rad/s, i =
16.667 A; 15 V -> 25 rad/s. The slowest time constant is the wheel's J / (B + k^2 / R) = 0.2 /
0.12 = 1.67 s, so 0.1% needs ln(1000) * 1.67 = 11.5 s; 15 s are simulated.
"""

from __future__ import annotations

import numpy as np
import pytest

from ddxval import paper_scenario
from ddxval.mjcf import simulate
from ddxval.mjcf.options import MujocoOptions

W_10V = 10.0 * 0.1 / (0.5 * 0.1 + 0.1**2)  # 16.667 rad/s
W_15V = 15.0 * 0.1 / (0.5 * 0.1 + 0.1**2)  # 25 rad/s


@pytest.mark.parametrize("variant", ["planar", "free"])
def test_equal_voltages_drive_straight_at_the_free_running_speed(variant: str) -> None:
    scenario = paper_scenario("straight", 10.0, 10.0, duration_s=15.0)
    trajectory = simulate(scenario.with_options("mujoco", MujocoOptions(variant=variant)))
    assert W_10V == pytest.approx(16.6667, rel=1e-4)
    for w, i in ((trajectory.w1, trajectory.i1), (trajectory.w2, trajectory.i2)):
        assert w[-1] == pytest.approx(W_10V, rel=1e-3)
        assert i[-1] == pytest.approx(0.1 * W_10V / 0.1, rel=1e-3)  # i = B w / k
    # Mirror symmetry about the x axis: no lateral drift, no turning.
    lateral = 1e-9 if variant == "planar" else 1e-6
    assert np.max(np.abs(trajectory.y)) < lateral
    assert np.max(np.abs(trajectory.theta)) < lateral
    assert trajectory.x[-1] > 0.0


def test_ten_and_fifteen_volts_turn_anticlockwise_on_a_075_m_circle() -> None:
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=15.0)
    trajectory = simulate(scenario)
    # Yaw rate r (w2 - w1) / (2 l) = 0.05 * 8.333 / 0.3 = 1.389 rad/s; speed r (w1 + w2) / 2 =
    # 1.0417 m/s; radius v / theta_dot = l (w1 + w2) / (w2 - w1) = 0.15 * 41.667 / 8.333 = 0.75 m.
    yaw_rate = 0.05 * (W_15V - W_10V) / (2 * 0.15)
    assert yaw_rate == pytest.approx(1.3889, rel=1e-4)
    assert trajectory.theta_dot[-1] == pytest.approx(yaw_rate, rel=0.01)
    assert trajectory.v[-1] / trajectory.theta_dot[-1] == pytest.approx(0.75, rel=0.01)
    assert np.all(np.diff(trajectory.theta) > 0)  # anticlockwise throughout
