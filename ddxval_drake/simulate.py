"""Run a scenario on the Drake twin and read it out as the common ``Trajectory``.

- The twin (``build_twin``) is built once per parameter set and options and settled for
  ``SETTLE_S`` at zero voltage from wheels just touching the floor, so every run starts at the
  contact's own equilibrium sink (not at a closed-form value put in by hand); time is then
  reset to 0 (``prepare``, cached).
- The voltages of step j (t_j = j dt -> t_j + dt) are U(t_j) of the scenario's profiles, a
  zero-order hold as in the MuJoCo twin, evaluated at once over the whole grid and handed to
  the ``TrajectorySource`` as one piecewise-constant trajectory (runs of equal values merged,
  so a constant voltage is one segment). Its segments switch half a step before each update
  time, so no rounding of the simulator's clock can pick the neighbour's value.
- Sample k (t_k = n_k dt) is the state after n_k plant updates: the simulator advances to
  (n_k - 1/2) dt, past update n_k - 1 and short of update n_k, again free of clock rounding.
  Every sample time must be a whole number of steps (ParameterError otherwise).
- Readout conventions are the suite's (``ddxval.trajectory``): x, y the chassis origin (the
  axle midpoint, the robot's centre of mass), theta the planar joint's yaw, v the forward speed,
  w the wheel joints' speeds, i the motor currents. F, N are the contact force on each wheel
  projected on the heading and on +z, and extras ``sink*_m`` (the point contact's penetration),
  ``rolling_radius*_m`` = r - sink/2 (Drake puts the contact point between the two witness
  points in the ratio of the stiffnesses, equal here: half-way), ``lateral*_N`` (the force
  along the chassis' left axis), ``lateral_velocity_m_s`` and ``z_m`` (chassis height above r).
  The forces are those of the step that produced the sample's state (Drake samples its
  output ports at each update).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import time

import numpy as np
from numpy.typing import NDArray
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context
from pydrake.trajectories import PiecewisePolynomial

from ddxval.errors import SimulationError
from ddxval.parameters import RobotParameters
from ddxval.scenario import Scenario
from ddxval.trajectory import Trajectory
from ddxval_drake.build import WHEELS, Twin, build_twin
from ddxval_drake.options import DrakeOptions

Array = NDArray[np.float64]
SIMULATOR = "drake"
SETTLE_S = 0.5
"""Zero-voltage settling before t = 0, s."""


@functools.lru_cache(maxsize=32)
def prepare(parameters: RobotParameters, options: DrakeOptions) -> tuple[Twin, Context]:
    """The twin and its settled context at t = 0 (cached: clone the context, never mutate it)."""
    twin = build_twin(parameters, options)
    context = twin.diagram.CreateDefaultContext()
    plant_context = twin.plant.GetMyContextFromRoot(context)
    twin.plant.GetJointByName("z").set_translation(plant_context, parameters.wheel_radius_m)
    simulator = Simulator(twin.diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(SETTLE_S - 0.5 * options.time_step_s)
    settled = simulator.get_context().Clone()
    settled.SetTime(0.0)
    return twin, settled


def drake_options(scenario: Scenario) -> DrakeOptions:
    """The scenario's Drake options (defaults if it has none)."""
    return scenario.options_for(SIMULATOR, DrakeOptions)


def voltage_trajectory(scenario: Scenario, time_step_s: float, n_steps: int) -> PiecewisePolynomial:
    """U(j dt) held from (j - 1/2) dt to (j + 1/2) dt, j = 0..n_steps, runs merged (docstring)."""
    t = np.arange(n_steps + 1) * time_step_s
    values = np.stack([scenario.left_voltage(t), scenario.right_voltage(t)])
    changes = np.flatnonzero(np.any(np.diff(values, axis=1) != 0.0, axis=0)) + 1
    starts = np.concatenate([[0], changes])
    breaks = np.append((starts - 0.5) * time_step_s, (n_steps + 0.5) * time_step_s)
    samples = np.concatenate([values[:, starts], values[:, -1:]], axis=1)
    return PiecewisePolynomial.ZeroOrderHold(breaks, samples)


def simulate(scenario: Scenario, *, time_step_s: float | None = None) -> Trajectory:
    """Simulate one scenario; ``time_step_s`` overrides its Drake options.

    Raises ``SimulationError`` if Drake fails or the state goes non-finite.
    """
    options = drake_options(scenario)
    if time_step_s is not None:
        options = dataclasses.replace(options, time_step_s=time_step_s)
    dt = options.time_step_s
    steps = scenario.sample_steps(dt, "time_step_s")
    twin, settled = prepare(scenario.parameters, options)
    start = time.perf_counter()
    twin.voltages.UpdateTrajectory(voltage_trajectory(scenario, dt, int(steps[-1])))
    context = settled.Clone()
    simulator = Simulator(twin.diagram, context)
    simulator.Initialize()
    plant, plant_context = twin.plant, twin.plant.GetMyContextFromRoot(context)
    motor_context = twin.motors.GetMyContextFromRoot(context)
    contacts = plant.get_contact_results_output_port()
    wheel_bodies = [plant.GetBodyByName(f"wheel_{side}").index() for side in WHEELS]
    n = len(steps)
    states = np.empty((n, plant.num_multibody_states()))
    currents = np.empty((n, 2))
    forces = np.zeros((n, 2, 3))
    depths = np.zeros((n, 2))
    for k in range(n):
        if k > 0:
            try:
                simulator.AdvanceTo((steps[k] - 0.5) * dt)
            except RuntimeError as error:
                t = float(context.get_time())
                raise SimulationError(SIMULATOR, t, f"{scenario.name}: {error}") from error
        states[k] = plant.GetPositionsAndVelocities(plant_context)
        currents[k] = motor_context.get_discrete_state_vector().value()
        _contact_rows(contacts.Eval(plant_context), wheel_bodies, forces[k], depths[k])
    wall = time.perf_counter() - start
    bad = ~(np.all(np.isfinite(states), axis=1) & np.all(np.isfinite(currents), axis=1))
    if bad.any():
        t = float(scenario.sample_times_s[int(np.argmax(bad))])
        raise SimulationError(SIMULATOR, t, f"{scenario.name}: non-finite state by this sample")
    info: dict[str, float | int | str] = {
        "contact_approximation": options.contact_approximation,
        "timestep_s": dt,
        "steps": int(steps[-1]),
        "wall_time_s": wall,
        "drake_version": importlib.metadata.version("drake"),
        "cm_ahead_of_axle_m": 0.0,
    }
    return readout(twin, scenario, states, currents, forces, depths, info)


def _contact_rows(results: object, wheel_bodies: list[object], force: Array, depth: Array) -> None:
    """The ground's force on each wheel (world frame, N) and its penetration (m), in place."""
    for index in range(results.num_point_pair_contacts()):  # type: ignore[attr-defined]
        info = results.point_pair_contact_info(index)  # type: ignore[attr-defined]
        # contact_force() is the force on body B; the floor is the world body.
        if info.bodyB_index() in wheel_bodies:
            wheel, sign = wheel_bodies.index(info.bodyB_index()), 1.0
        else:
            wheel, sign = wheel_bodies.index(info.bodyA_index()), -1.0
        force[wheel] = sign * np.asarray(info.contact_force())
        depth[wheel] = info.point_pair().depth


def readout(
    twin: Twin,
    scenario: Scenario,
    states: Array,
    currents: Array,
    forces: Array,
    depths: Array,
    info: dict[str, float | int | str],
) -> Trajectory:
    """The ``Trajectory`` of per-sample plant states, currents and contact rows."""
    plant, p = twin.plant, scenario.parameters
    nq = plant.num_positions()
    planar = plant.GetJointByName("planar")
    a, b = planar.position_start(), nq + planar.velocity_start()
    x, y, theta = states[:, a], states[:, a + 1], states[:, a + 2]
    xdot, ydot, theta_dot = states[:, b], states[:, b + 1], states[:, b + 2]
    z = states[:, plant.GetJointByName("z").position_start()]
    heading = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    left = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    v = xdot * heading[:, 0] + ydot * heading[:, 1]
    r, half_axle = p.wheel_radius_m, p.half_axle_m
    series: dict[str, Array] = {}
    extras: dict[str, Array] = {}
    for n, (side, sign) in enumerate(zip(WHEELS, (-1.0, 1.0), strict=True), start=1):
        w = states[:, nq + plant.GetJointByName(f"wheel_{side}").velocity_start()]
        force = forces[:, n - 1]
        series[f"w{n}"] = w
        series[f"i{n}"] = currents[:, n - 1]
        series[f"F{n}"] = np.sum(force[:, :2] * heading, axis=1)
        series[f"N{n}"] = force[:, 2]
        series[f"slip{n}"] = r * w - (v + sign * half_axle * theta_dot)
        extras[f"sink{n}_m"] = depths[:, n - 1]
        extras[f"rolling_radius{n}_m"] = r - 0.5 * depths[:, n - 1]
        extras[f"lateral{n}_N"] = np.sum(force[:, :2] * left, axis=1)
    extras["lateral_velocity_m_s"] = xdot * left[:, 0] + ydot * left[:, 1]
    extras["z_m"] = z - r
    return Trajectory(
        simulator=SIMULATOR,
        scenario=scenario.name,
        t=scenario.sample_times_s,
        x=x,
        y=y,
        theta=theta,
        v=v,
        theta_dot=theta_dot,
        extras=extras,
        info=info,
        **series,
    )
