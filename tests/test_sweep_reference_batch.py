"""The reference's batched path (one vectorised solve for many scenarios), used by sweeps."""

from __future__ import annotations

import numpy as np
import pytest

from ddxval.errors import ParameterError, SimulationError
from ddxval.mjcf.simulate import simulate_batch as mujoco_batch
from ddxval.reference import simulator as reference_simulator
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import SIMULATOR, simulate_reference
from ddxval.scenario import paper_scenario
from ddxval.simulator import THREADS_VARIABLE
from ddxval.trajectory import Trajectory

BDF = ReferenceOptions(contact_law="coulomb", method="BDF")
VOLTAGES = ((10.0, 15.0, 0.6), (-12.0, 4.0, 0.3), (15.0, 15.0, 1.0), (3.0, -9.0, 0.05))
"""(U1 V, U2 V, mu); the last skids (its friction force saturates), the others grip."""


def _batch(duration_s: float, options: ReferenceOptions = BDF, cases=VOLTAGES) -> list:
    return [
        paper_scenario(f"s{i}", u1, u2, mu=mu, duration_s=duration_s).with_options(
            "reference", options
        )
        for i, (u1, u2, mu) in enumerate(cases)
    ]


def test_a_batch_reaches_the_steady_wheel_speeds_of_the_motor_equations() -> None:
    # Steady state: L di/dt = U - R i - k w = 0 and J dw/dt = k i - B w - r F = 0, and in a
    # steady straight line or circle the chassis needs no forward force nor yaw moment, so
    # F = 0 on each wheel: w = U k / (R B + k^2) = U * 0.1 / (0.5 * 0.1 + 0.01) = U / 0.6 rad/s.
    # The slowest mode is the turning one (w2 = -w1): the yaw inertia adds Iz r^2 / (2 l^2) =
    # 0.083 kg m^2 to each wheel's J = 0.2, and s^2 + (R/L + B/J') s + (R B + k^2)/(L J') = 0
    # has its slow root at -0.427 1/s (tau = 2.34 s): after 30 s e^-12.8 = 2.7e-6 of the
    # step remains, under 7e-5 rad/s for steps up to 25 rad/s. (Not the skidding case: its
    # friction force saturates at mu N = 1.2 N, and the yaw spins up far more slowly.)
    gripping = VOLTAGES[:3]
    trajectories = SIMULATOR.simulate_batch(_batch(30.0, cases=gripping))
    for (u1, u2, _mu), trajectory in zip(gripping, trajectories, strict=True):
        assert isinstance(trajectory, Trajectory)
        assert trajectory.info["batch_size"] == len(gripping)
        assert trajectory.w1[-1] == pytest.approx(u1 / 0.6, abs=2e-4)
        assert trajectory.w2[-1] == pytest.approx(u2 / 0.6, abs=2e-4)


def test_each_member_of_a_batch_is_as_accurate_as_solved_alone() -> None:
    # Solved alone at rtol 1e-8, a 4 s path of a few metres is accurate to ~1e-8 m (the
    # reference's own convergence estimate); the batch runs at rtol 1e-8 / sqrt(4), so the two
    # differ by about the single solve's error, far below 1e-6 m.
    scenarios = _batch(4.0)
    batch = SIMULATOR.simulate_batch(scenarios)
    for scenario, together in zip(scenarios, batch, strict=True):
        alone = simulate_reference(scenario)
        assert "batch_size" not in alone.info
        assert together.info["batch_rtol"] == pytest.approx(BDF.rtol / 2.0)
        gap = np.hypot(together.x - alone.x, together.y - alone.y)
        assert np.max(gap) < 1e-6
        np.testing.assert_allclose(together.w1, alone.w1, rtol=1e-6, atol=1e-6)


def test_lsoda_scenarios_are_solved_one_by_one() -> None:
    scenarios = _batch(1.0, ReferenceOptions(contact_law="coulomb", method="LSODA"))
    for scenario, trajectory in zip(scenarios, SIMULATOR.simulate_batch(scenarios), strict=True):
        assert "batch_size" not in trajectory.info
        np.testing.assert_array_equal(trajectory.x, simulate_reference(scenario).x)


def test_a_failed_batch_is_solved_again_one_by_one(monkeypatch: pytest.MonkeyPatch) -> None:
    def fail(_scenarios: object) -> None:
        raise SimulationError("bgmodel", 0.5, "step size too small")

    monkeypatch.setattr(reference_simulator, "simulate_together", fail)
    scenarios = _batch(1.0)
    for scenario, trajectory in zip(scenarios, SIMULATOR.simulate_batch(scenarios), strict=True):
        assert isinstance(trajectory, Trajectory) and "batch_size" not in trajectory.info
        np.testing.assert_array_equal(trajectory.x, simulate_reference(scenario).x)


def test_the_mujoco_thread_variable_is_checked(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(THREADS_VARIABLE, "two")
    with pytest.raises(ParameterError, match=r"DDXVAL_MUJOCO_THREADS.*an integer >= 1"):
        mujoco_batch([paper_scenario("s", 1.0, 1.0, duration_s=0.1)])
