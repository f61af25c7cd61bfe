"""The twin's estimate of its own dt -> 0 limit where friction gives out: every level
solved exactly, refined while uncertain, and the share of steps each wheel spends off the floor."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ddxval import ParameterError, Trajectory, paper_scenario
from ddxval.mjcf import build_model, simulate
from ddxval.mjcf import simulator as twin
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.readout import off_contact_shares
from ddxval.voltage import Constant

P = paper_scenario("p", 10.0, 10.0).parameters


def test_off_contact_shares_count_the_steps_of_each_sample_interval() -> None:
    # Samples at steps 0, 4, 6 of 7 steps: intervals {0..3}, {4, 5}, {6}. Wheel 1 is off the
    # floor (0 contacts) at steps 1 and 5, wheel 2 at steps 4, 5 and 6: shares 1/4, 1/2, 0 and
    # 0, 1, 1.
    counts = np.array([[1, 1], [0, 1], [1, 1], [1, 1], [1, 0], [0, 0], [1, 0]], dtype=float)
    shares = off_contact_shares(counts, np.array([0, 4, 6]))
    np.testing.assert_array_equal(shares, [[0.25, 0.0], [0.5, 1.0], [0.0, 1.0]])


def test_a_rolling_robot_never_leaves_the_floor() -> None:
    # Inside the friction cone the normal rows hold each wheel at its sink: contact throughout.
    rolling = simulate(paper_scenario("roll", 10.0, 15.0, duration_s=1.0))
    assert np.all(rolling.extras["off_contact1"] == 0.0)
    assert np.all(rolling.extras["off_contact2"] == 0.0)


def test_the_solver_tolerance_is_an_option_applied_to_the_model() -> None:
    assert build_model(P, MujocoOptions(tolerance=0.0)).opt.tolerance == 0.0
    assert build_model(P, MujocoOptions()).opt.tolerance == 1e-8  # MuJoCo's own default
    for bad in (-1e-9, float("nan"), True):
        with pytest.raises(ParameterError, match="tolerance"):
            MujocoOptions(tolerance=bad)


def _levels(errors_m: list[float]) -> list[Trajectory]:
    """Runs at dt / 2^j whose final x is off by errors_m[j]."""
    exact = simulate(paper_scenario("s", 10.0, 10.0, duration_s=0.1))
    runs = []
    for j, error in enumerate(errors_m):
        x = exact.x.copy()
        x[-1] += error
        runs.append(dataclasses.replace(exact, x=x, info={"timestep_s": 1e-3 / 2**j}))
    return runs


def test_the_refined_estimate_uses_the_finest_three_levels_and_reports_every_order() -> None:
    # Errors C h with C h0 = 8, 4, 2, 1 mm (order exactly 1) at dt ... dt/8: the finest three
    # extrapolate exactly to 0 error; both successive orders are log2(2) = 1.
    levels = _levels([8e-3, 4e-3, 2e-3, 1e-3])
    twin_run = dataclasses.replace(levels[0], x=levels[0].x + 1e-7)  # the twin at its tolerance
    estimate = twin.refined_estimate(levels, twin_run)
    assert estimate.converged.x[-1] == pytest.approx(levels[0].x[-1] - 8e-3, abs=1e-15)
    assert estimate.info["observed_orders"] == "1.000, 1.000"
    assert estimate.info["solver_shift_x_m"] == pytest.approx(1e-7, rel=1e-6)
    assert "dt/8" in estimate.method
    # the leading error stays the one of the run at dt: 2 (y(dt) - y(dt/2)) = 8 mm
    assert estimate.info["leading_error_x_m"] == pytest.approx(8e-3, rel=1e-9)


def test_convergence_refines_only_the_scenarios_above_target(monkeypatch) -> None:
    # With a target of 0 m every scenario is refined to dt / MAX_REFINEMENT; with an infinite
    # one, none past dt/4. Every level runs solved to round-off (EXACT_TOLERANCE).
    seen: list[tuple[float, float]] = []
    real_batch = twin.simulate_batch

    def recording_batch(scenarios):
        for s in scenarios:
            o = s.options_for("mujoco", MujocoOptions)
            seen.append((o.timestep_s, o.tolerance))
        return real_batch(scenarios)

    monkeypatch.setattr(twin, "simulate_batch", recording_batch)
    scenario = paper_scenario("short", 10.0, 15.0, duration_s=0.2).with_options(
        "mujoco", MujocoOptions(timestep_s=0.002)
    )
    run = simulate(scenario)
    monkeypatch.setattr(twin, "TARGET_UNCERTAINTY_M", float("inf"))
    (estimate,) = twin.SIMULATOR.convergence([scenario], [run])
    exact = twin.EXACT_TOLERANCE
    assert sorted(seen) == [(0.0005, exact), (0.001, exact), (0.002, exact)]
    assert estimate.info["timesteps_s"] == "0.002, 0.001, 0.0005"
    seen.clear()
    monkeypatch.setattr(twin, "TARGET_UNCERTAINTY_M", 0.0)
    monkeypatch.setattr(twin, "MAX_REFINEMENT", 8)
    (estimate,) = twin.SIMULATOR.convergence([scenario], [run])
    assert sorted(dt for dt, _ in seen) == [0.00025, 0.0005, 0.001, 0.002]
    assert {tol for _, tol in seen} == {exact}
    assert estimate.info["observed_orders"].count(",") == 1  # two orders from four levels


def test_a_skid_lifts_the_wheels_off_the_floor_for_a_fifth_of_the_time() -> None:
    # -10/15 V at mu = 0.1: both wheels slide from the start (the start-up torque alone needs
    # more than mu m g / 2 = 2.45 N per wheel), so both chatter on and off the floor; a
    # wheel that rolls never leaves it. Loose bound: the share is a fraction
    # of the time, neither 0 nor 1, and the wheels, on one z slide, share it.
    skid = paper_scenario("skid", 0.0, 0.0, duration_s=2.0).replace(
        left_voltage=Constant(-10.0), right_voltage=Constant(15.0),
        parameters=P.replace(friction_coefficient=0.1),
    )  # fmt: skip
    run = simulate(skid)
    share = float(np.mean(run.extras["off_contact1"][:-1]))
    assert 0.05 < share < 0.6
    np.testing.assert_array_equal(run.extras["off_contact1"], run.extras["off_contact2"])


def test_past_three_levels_the_uncertainty_covers_the_drift_between_triples() -> None:
    # Errors E h^p with a non-integer order p = 0.9 (a chattering run), E = 8 mm at dt: the
    # weights (1/3, -2, 8/3) of y(h), y(h/2), y(h/4) leave R_0 = E f, f = 1/3 - 2 2^-p +
    # (8/3) 4^-p, from dt ... dt/4, and R_1 = 2^-p R_0 from dt/2 ... dt/8. The estimate is the
    # finer one; its drift from the coarser is |R_0 - R_1| = E |f| (1 - 2^-p), here larger than
    # the second-order size |R_1 - (2 e_3 - e_2)| = E 2^-p |f - (2 4^-p - 2^-p)|.
    p, error = 0.9, 8e-3
    levels = _levels([error * 2 ** (-p * j) for j in range(4)])
    f = 1 / 3 - 2 * 2**-p + 8 / 3 * 4**-p
    estimate = twin.refined_estimate(levels, levels[0])
    exact_x = levels[0].x[-1] - error
    assert estimate.converged.x[-1] - exact_x == pytest.approx(error * f * 2**-p, rel=1e-9)
    drift = error * abs(f) * (1 - 2**-p)
    size = error * 2**-p * abs(f - (2 * 4**-p - 2**-p))
    assert drift > size
    assert estimate.info["estimate_drift_m"] == pytest.approx(drift, rel=1e-9)
    assert estimate.uncertainty_m == pytest.approx(drift, rel=1e-9)
    # three levels only: no drift, the size of the second-order term as before
    assert "estimate_drift_m" not in twin.refined_estimate(levels[:3], levels[0]).info


def test_a_run_that_leaves_the_floor_is_estimated_from_four_levels(monkeypatch) -> None:
    # The skid of the test below leaves the floor within its first half second; a rolling run
    # never does (test_a_rolling_robot_never_leaves_the_floor): only the skid gets dt/8.
    seen: list[tuple[str, float]] = []
    real_batch = twin.simulate_batch

    def recording_batch(scenarios):
        seen.extend((s.name, s.options_for("mujoco", MujocoOptions).timestep_s) for s in scenarios)
        return real_batch(scenarios)

    skid = paper_scenario("skid", 0.0, 0.0, duration_s=0.5).replace(
        left_voltage=Constant(-10.0), right_voltage=Constant(15.0),
        parameters=P.replace(friction_coefficient=0.1),
    )  # fmt: skip
    rolling = paper_scenario("roll", 10.0, 15.0, duration_s=0.5)
    runs = [simulate(skid), simulate(rolling)]
    assert np.any(runs[0].extras["off_contact1"] > 0)
    assert np.all(runs[1].extras["off_contact1"] == 0)
    monkeypatch.setattr(twin, "simulate_batch", recording_batch)
    monkeypatch.setattr(twin, "TARGET_UNCERTAINTY_M", float("inf"))
    estimates = twin.SIMULATOR.convergence([skid, rolling], runs)
    assert sorted(dt for name, dt in seen if name == "skid") == [1.25e-4, 2.5e-4, 5e-4, 1e-3]
    assert sorted(dt for name, dt in seen if name == "roll") == [2.5e-4, 5e-4, 1e-3]
    assert "estimate_drift_m" in estimates[0].info and "estimate_drift_m" not in estimates[1].info
    assert estimates[0].uncertainty_m >= estimates[0].info["estimate_drift_m"]
