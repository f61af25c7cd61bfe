"""The replica of Drake's SAP step (``ddxval_drake.sap``) against Drake's own steps and against
steps solved by hand.

Skipped where pydrake is not importable. Paper parameters: L = 0.05 H, R = 0.5 ohm,
k = 0.1 N m/A, J = 0.2 kg m^2, B = 0.1 N m s/rad, r = 0.05 m, m = 5 kg, l = 0.15 m,
Iz = 1.5 kg m^2, g = 9.81 m/s^2; Drake's defaults k_c = 5e5 N/m, d = 50 s/m, v_s = 1e-4 m/s,
dt = 1 ms.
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

from ddxval.parameters import PAPER_PARAMETERS
from ddxval.scenario import Scenario, paper_scenario
from ddxval.trajectory import Trajectory
from ddxval_drake import sap
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import prepare, simulate, voltage_trajectory

DT, M, G, K_C, D_HC, MU, RHO_J = 1e-3, 5.0, 9.81, 5.0e5, 50.0, 0.6, 0.2 + 1e-3 * 0.1
SINK_M = M * G / (2.0 * K_C)  # each wheel's static penetration m g / (2 k_c) = 4.905e-5 m


def drake_window(scenario: Scenario, options: DrakeOptions, start: int, steps: int
                 ) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Drake's plant states (q, v) and motor currents after start, start + 1, ...,
    start + steps updates of ``scenario``: consecutive states of a real run."""
    twin, settled = prepare(scenario.parameters, options)
    total = start + steps
    twin.voltages.UpdateTrajectory(voltage_trajectory(scenario, options.time_step_s, total))
    context = settled.Clone()
    simulator = Simulator(twin.diagram, context)
    simulator.Initialize()
    plant_context = twin.plant.GetMyContextFromRoot(context)
    motors = twin.motors.GetMyContextFromRoot(context)
    states, currents = [], []
    for n in range(start, total + 1):
        if n > 0:
            simulator.AdvanceTo((n - 0.5) * options.time_step_s)
        states.append(twin.plant.GetPositionsAndVelocities(plant_context).copy())
        currents.append(motors.get_discrete_state_vector().value().copy())
    return np.array(states), np.array(currents)


def drake_step(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """Drake's velocities after one update of the twin from (q, v), with no current and no
    voltage."""
    twin, settled = prepare(PAPER_PARAMETERS, DrakeOptions())
    twin.voltages.UpdateTrajectory(PiecewisePolynomial(np.zeros((2, 1))))
    context = settled.Clone()
    plant_context = twin.plant.GetMyContextFromRoot(context)
    twin.plant.SetPositionsAndVelocities(plant_context, np.concatenate([positions, velocities]))
    twin.motors.GetMyContextFromRoot(context).SetDiscreteState(np.zeros(2))
    simulator = Simulator(twin.diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(0.5 * DT)
    return twin.plant.GetVelocities(plant_context).copy()


def turn(duration_s: float) -> Scenario:
    return paper_scenario("turn_10_15", 10.0, 15.0, duration_s=duration_s)


@pytest.mark.parametrize(
    ("scenario", "approximation", "start_s", "newton_steps"),
    [
        # A steady turn after SAP's leftover set in: one Newton step each.
        (turn(20.0), "lagged", 15.0, {1}),
        # The same turn while the yaw transient lasts: two Newton steps each.
        (turn(20.0), "lagged", 5.0, {2}),
        # A straight run after its freeze: SAP returns the previous velocities.
        (paper_scenario("straight", 10.0, 10.0, duration_s=20.0), "lagged", 11.5, {0}),
        # Skidding at mu = 0.1 (the wheels slide: friction saturated at mu N).
        (paper_scenario("skid", -10.0, 15.0, duration_s=4.0).replace(
            parameters=PAPER_PARAMETERS.replace(friction_coefficient=0.1)), "lagged", 1.0, None),
        # The similar approximation couples the normal impulse to the sliding speed.
        (turn(20.0), "similar", 12.0, None),
    ],
)  # fmt: skip
def test_each_step_is_drakes_to_round_off(
    scenario: Scenario, approximation: str, start_s: float, newton_steps: set[int] | None
) -> None:
    options = DrakeOptions(contact_approximation=approximation)
    states, currents = drake_window(scenario, options, round(start_s / DT), 40)
    taken = set()
    for n in range(len(states) - 1):
        replica = sap.step(scenario.parameters, options, states[n][:6], states[n][6:], currents[n])
        # Round-off: a few units in the last place of the largest velocity (16 rad/s).
        np.testing.assert_allclose(replica.velocities, states[n + 1][6:], rtol=0, atol=1e-13)
        np.testing.assert_allclose(replica.positions[:4], states[n + 1][:4], rtol=0, atol=1e-15)
        taken.add(replica.iterations)
    if newton_steps is not None:
        assert taken == newton_steps


@pytest.fixture(scope="module")
def turn_20s() -> tuple[Trajectory, sap.ReplicaRun]:
    scenario = turn(20.0)
    return simulate(scenario), sap.replicate(scenario, DrakeOptions())


def test_a_whole_turn_is_drakes_run_to_round_off(turn_20s: tuple[Trajectory, sap.ReplicaRun]
                                                 ) -> None:  # fmt: skip
    # 20 000 steps from the twin's settled state: the replica decides SAP's stops as Drake
    # does at every step (a different decision would move a velocity by up to the tolerance,
    # 1e-6 of the momentum, and the path by micrometres), so it ends where Drake ends.
    drake, replica = turn_20s
    twin = sap.trajectory(turn(20.0), DrakeOptions(), replica)
    assert np.max(np.hypot(twin.x - drake.x, twin.y - drake.y)) < 1e-10
    np.testing.assert_allclose(twin.w2, drake.w2, rtol=0, atol=1e-10)
    np.testing.assert_allclose(twin.i1, drake.i1, rtol=0, atol=1e-10)
    # The forces are those of the step that produced each sample (at t = 0 Drake shows its
    # settling's last step, the replica its first: the same equilibrium to 1e-5 N).
    np.testing.assert_allclose(twin.F1[1:], drake.F1[1:], rtol=0, atol=1e-8)
    np.testing.assert_allclose(twin.N2, drake.N2, rtol=0, atol=1e-5)
    np.testing.assert_allclose(twin.extras["lateral1_N"][1:], drake.extras["lateral1_N"][1:],
                               rtol=0, atol=1e-8)  # fmt: skip


def test_the_leftover_is_below_the_residual_and_sets_in_with_single_newton_steps(
    turn_20s: tuple[Trajectory, sap.ReplicaRun],
) -> None:
    # The cost's Hessian is at least A, so the A-distance of an iterate from the minimiser is
    # at most its gradient in the A^-1 norm: leftover <= residual <= eps_r * scale.
    _, replica = turn_20s
    assert np.all(replica.leftover <= replica.residual * (1.0 + 1e-9) + 1e-15)
    assert np.all(replica.residual <= sap.ABS_TOLERANCE + sap.DRAKE_TOLERANCE * replica.scale)
    # While the turn settles SAP takes two Newton steps, the second landing within 1e-8 of
    # the tolerance; once one step suffices (about 11 s at 1 ms) what it keeps is up to the
    # tolerance itself: a thousand times more.
    t = np.arange(replica.iterations.shape[0]) * DT
    early, late = (t > 4.0) & (t < 9.0), t > 14.0
    assert set(replica.iterations[early]) == {2} and set(replica.iterations[late]) == {1}
    ratio = np.median(replica.leftover[late] / replica.scale[late])
    assert np.median(replica.leftover[early] / replica.scale[early]) < 1e-3 * ratio
    assert 1e-7 < ratio < sap.DRAKE_TOLERANCE


def test_a_wheel_pushed_into_the_floor_rises_as_hunt_and_crossley_says() -> None:
    # At rest, no current, both wheels sunk x0 = 2 x the static sink: only z' moves (no
    # slip, no friction), m (v + g dt) = 2 n(v), n(v) = dt k (x0 - dt v)(1 - d v), i.e.
    # a v^2 + b v + c = 0 with a = 2 dt^2 k d, b = -(2 dt k (x0 d + dt) + m),
    # c = 2 dt k x0 - m g dt: v = 4.594 mm/s, the root with x0 - dt v > 0 and 1 - d v > 0.
    x0 = 2.0 * SINK_M
    a = 2.0 * DT**2 * K_C * D_HC
    b = -(2.0 * DT * K_C * (x0 * D_HC + DT) + M)
    c = 2.0 * DT * K_C * x0 - M * G * DT
    rise = (-b - math.sqrt(b * b - 4.0 * a * c)) / (2.0 * a)
    q, v, i = np.array([0.05 - x0, 0.0, 0.0, 0.0, 0.0, 0.0]), np.zeros(6), np.zeros(2)
    exact = sap.step(PAPER_PARAMETERS, DrakeOptions(), q, v, i, sap.ROUND_OFF_TOLERANCE)
    assert exact.velocities[0] == pytest.approx(rise, rel=1e-12)
    np.testing.assert_array_equal(exact.velocities[1:], 0.0)
    # At Drake's tolerance the iterate returned lies within it: |sqrt(m) (v - v_exact)|
    # <= 1e-6 of the momentum scale (here the contact impulse's, 2 dt k x0 / sqrt(m)).
    drake = sap.step(PAPER_PARAMETERS, DrakeOptions(), q, v, i)
    scale = 2.0 * DT * K_C * x0 / math.sqrt(M)
    assert abs(drake.velocities[0] - rise) * math.sqrt(M) <= 1e-6 * scale * 1.01
    # And so does Drake's own step from that state, to round-off.
    np.testing.assert_allclose(drake_step(q, v), drake.velocities, rtol=0, atol=1e-15)


def test_spinning_wheels_on_a_resting_robot_slide_at_mu_n() -> None:
    # The robot at rest on its static sink, both wheels spinning at 10 rad/s, no current:
    # the contact points slide backwards at rho w = 0.5 m/s >> v_s, so friction is saturated,
    # mu n0 per wheel (n0 = dt k x0 = dt m g / 2) up to the soft norm's factor
    # |v_t| / sqrt(|v_t|^2 + v_s^2) at the step's end, 1 - 2e-8: the chassis gains
    # 2 mu n0 c / m, each wheel loses rho mu n0 c / (J + dt B) beside its damping
    # (w* = w0 J / (J + dt B)), and nothing rises or turns (the load is still m g / 2).
    rho = 0.05 - SINK_M / 2.0
    n0 = DT * K_C * SINK_M
    w_star = 10.0 * 0.2 / RHO_J
    factor = 1.0
    for _ in range(5):  # the soft norm's factor at the step's end velocities, by fixed point
        forward = 2.0 * MU * n0 * factor / M
        wheel = w_star - rho * MU * n0 * factor / RHO_J
        slip = forward - rho * wheel
        factor = abs(slip) / math.sqrt(slip * slip + 1e-8)
    q = np.array([0.05 - SINK_M, 0.0, 0.0, 0.0, 0.0, 0.0])
    v = np.array([0.0, 0.0, 0.0, 0.0, 10.0, 10.0])
    exact = sap.step(PAPER_PARAMETERS, DrakeOptions(), q, v, np.zeros(2), sap.ROUND_OFF_TOLERANCE)
    assert exact.velocities[1] == pytest.approx(forward, rel=1e-10)
    assert exact.velocities[4] == pytest.approx(wheel, rel=1e-12)
    assert exact.velocities[5] == pytest.approx(wheel, rel=1e-12)
    assert abs(exact.velocities[0]) < 1e-12 and abs(exact.velocities[3]) < 1e-15
    np.testing.assert_array_equal(exact.velocities[2], 0.0)
    drake = sap.step(PAPER_PARAMETERS, DrakeOptions(), q, v, np.zeros(2))
    np.testing.assert_allclose(drake_step(q, v), drake.velocities, rtol=0, atol=1e-13)
    # Drake's tolerance leaves the iterate within 1e-6 of the momentum scale (the wheels'
    # sqrt(2 A_w) 10 rad/s): a relative 1e-6 at most on each velocity here.
    np.testing.assert_allclose(drake.velocities, exact.velocities, rtol=0, atol=1e-5)


def test_a_robot_at_rest_passes_the_stopping_test_at_once() -> None:
    # At the static sink with no current the warm start v0 = 0 already balances momentum:
    # A (0 - v*) = m g dt e_z against the two normal impulses dt k x0 = dt m g / 2: SAP takes
    # no Newton step and returns v0 (the freeze, in its simplest case).
    q = np.array([0.05 - SINK_M, 0.0, 0.0, 0.0, 0.0, 0.0])
    rest = sap.step(PAPER_PARAMETERS, DrakeOptions(), q, np.zeros(6), np.zeros(2))
    assert rest.iterations == 0
    np.testing.assert_array_equal(rest.velocities, np.zeros(6))
    assert rest.residual < 1e-15
