"""Run scenarios on the MuJoCo twin: a step loop and a batched path on ``mujoco.rollout``.

Both paths share everything but the loop, and give identical numbers:
- the model and its initial state (:func:`prepare`): the robot at rest on the floor, settled
  for ``SETTLE_S`` at zero voltage so the wheels start at their equilibrium sink, time reset
  to 0, velocities zeroed (a robot whose wheels nothing holds at zero command, torque motors,
  rolls on after its chassis has settled: a neutral mode that its joints' damping b stops only
  over M r^2 / b, seconds), solver warm-start zero (rollout's default);
- the controls: for step j (t_j -> t_j + dt) the terminal voltages U(t_j) = U(j dt) of the
  scenario's profiles (zero-order hold), shape (n_steps, 2), volts;
- the recording: for every output sample at t = k dt, the full physics state at that instant
  and the sensors evaluated at that state (MuJoCo computes sensors at the start of a step, so
  they are read after the following step; one extra step past the end provides the last);
- the readout (``ddxval.mjcf.readout.trajectory_from_rows``).

Every sample time must be a whole number of timesteps (ParameterError otherwise): there is no
interpolation. The batch runs one rollout call per scenario, on a pool of threads, so no
scenario steps past its end (but one padding step).

A MuJoCo warning (bad qacc, NaN, full contact buffer...) or a non-finite state is a failure
with the simulated time at the start of the failing step: the step loop raises
``SimulationError``, after replaying the sample interval in which the warning counters rose one
step at a time; the batch sees rows whose time stops increasing (rollout freezes them after a
warning), replays that scenario with the step loop and records its ``Failure`` in place of the
trajectory, so both paths report the same warning and time and one failure loses nothing else.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import time
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from ddxval.errors import ParameterError, SimulationError
from ddxval.mjcf.build import build_model
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.parts import TwinParts, builtin_parts
from ddxval.mjcf.readout import (
    SIMULATOR,
    contact_counts,
    off_contact_shares,
    trajectory_from_rows,
)
from ddxval.mjcf.user_model import user_model
from ddxval.parameters import RobotParameters
from ddxval.scenario import Scenario
from ddxval.scenario_robot import ScenarioRobot
from ddxval.simulator import THREADS_VARIABLE, Failure
from ddxval.trajectory import Trajectory

Array = NDArray[np.float64]
SETTLE_S = 0.5
"""Zero-voltage settling before t = 0, s, or 25 contact time constants solref[0] if longer."""
_FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CHECKPOINT = _FULL | mujoco.mjtState.mjSTATE_WARMSTART.value


def quiet_mujoco_warnings() -> None:
    """Stop MuJoCo printing each warning and appending it to MUJOCO_LOG.TXT in the working
    directory: the twin reports every warning itself, as its scenario's failure with the
    warning's name and the failing step's time. A process-wide setting, so the ``ddxval``
    command and its sweep workers make it, not the library on import."""
    mujoco.set_mju_user_warning(_ignore_warning)


def _ignore_warning(text: str) -> None:
    """MuJoCo's warning text, dropped (``quiet_mujoco_warnings``)."""


@functools.lru_cache(maxsize=64)
def prepare(parameters: RobotParameters, options: MujocoOptions) -> tuple[mujoco.MjModel, Array]:
    """The compiled twin and its settled initial ``mjSTATE_FULLPHYSICS`` state, shape (nstate,).

    Cached: models are shared between calls and must not be modified.
    """
    model = build_model(parameters, options)
    return model, _settled(model, options)


@functools.lru_cache(maxsize=64)
def prepare_robot(robot: ScenarioRobot,
                  options: MujocoOptions) -> tuple[mujoco.MjModel, Array, TwinParts]:  # fmt: skip
    """A user's robot's twin (``ddxval.mjcf.user_model``), its settled initial state and where
    its readout finds its parts. Cached like ``prepare``."""
    model, parts = user_model(robot, options)
    return model, _settled(model, options), parts


def _settled(model: mujoco.MjModel, options: MujocoOptions) -> Array:
    """The model's ``mjSTATE_FULLPHYSICS`` state after settling at rest, time reset to 0."""
    data = mujoco.MjData(model)
    settle_s = max(SETTLE_S, 25.0 * options.solref[0])
    mujoco.mj_step(model, data, nstep=round(settle_s / options.timestep_s))
    if data.warning.number.any():
        raise SimulationError(SIMULATOR, -settle_s, "MuJoCo warning while settling at rest")
    data.time = 0.0
    data.qvel[:] = 0.0  # at rest (module docstring)
    state = np.empty(mujoco.mj_stateSize(model, _FULL))
    mujoco.mj_getState(model, data, state, _FULL)
    return state


@dataclass(frozen=True)
class Plan:
    """One scenario made ready to run: model, initial state, the step index of each sample and
    where the readout finds the robot's parts."""

    scenario: Scenario
    options: MujocoOptions
    model: mujoco.MjModel
    initial_state: Array
    sample_steps: NDArray[np.int64]
    parts: TwinParts

    @property
    def n_steps(self) -> int:
        """Steps simulated: to the last sample, plus one whose sensors describe it."""
        return int(self.sample_steps[-1]) + 1

    def controls(self) -> Array:
        """Voltages (U1, U2) held over each step, U(j dt), shape (n_steps, 2), V."""
        t = np.arange(self.n_steps) * self.options.timestep_s
        return np.stack([self.scenario.left_voltage(t), self.scenario.right_voltage(t)], axis=1)


def mujoco_options(scenario: Scenario) -> MujocoOptions:
    """The scenario's MuJoCo options (defaults if it has none)."""
    return scenario.options_for(SIMULATOR, MujocoOptions)


def plan_scenario(scenario: Scenario, timestep_s: float | None = None) -> Plan:
    """The model, initial state and sample steps of a scenario (``timestep_s`` overrides)."""
    options = mujoco_options(scenario)
    if timestep_s is not None:
        options = dataclasses.replace(options, timestep_s=timestep_s)
    steps = scenario.sample_steps(options.timestep_s, "timestep_s")
    if scenario.robot is not None:
        model, initial_state, parts = prepare_robot(scenario.robot, options)
        return Plan(scenario, options, model, initial_state, steps, parts)
    model, initial_state = prepare(scenario.parameters, options)
    return Plan(scenario, options, model, initial_state, steps, builtin_parts(model))


def _info(plan: Plan, path: str, wall_s: float) -> dict[str, float | int | str]:
    o = plan.options
    return {
        "path": path,
        "variant": o.variant,
        "casters": (len(plan.scenario.robot.robot.casters) if plan.scenario.robot is not None
                    else o.casters if o.variant == "free" else 0),
        "wheel_geometry": o.wheel_geometry,
        "cone": o.cone,
        "condim": o.condim,
        "solver": o.solver,
        "iterations": o.iterations,
        "noslip_iterations": o.noslip_iterations,
        "noslip_tolerance": o.noslip_tolerance,
        "integrator": o.integrator,
        "timestep_s": o.timestep_s,
        "steps": plan.n_steps,
        "wall_time_s": wall_s,
        "mujoco_version": mujoco.__version__,
    }


def _finish(
    plan: Plan, states: Array, sensors: Array, counts: Array, path: str, wall_s: float
) -> Trajectory:
    """The trajectory of recorded rows; ``counts``: every step's wheel contacts (n_steps, 2)."""
    bad = ~np.all(np.isfinite(states), axis=1)
    if bad.any():
        first = int(np.argmax(bad))
        t = float(plan.scenario.sample_times_s[first])
        raise SimulationError(
            SIMULATOR, t, f"{plan.scenario.name}: non-finite state by this sample"
        )
    return trajectory_from_rows(
        plan.model,
        plan.scenario.parameters,
        plan.scenario.name,
        plan.scenario.sample_times_s,
        states,
        sensors,
        off_contact_shares(counts, plan.sample_steps),
        _info(plan, path, wall_s),
        plan.parts,
    )


def simulate(scenario: Scenario, *, timestep_s: float | None = None) -> Trajectory:
    """Simulate one scenario with a step loop; ``timestep_s`` overrides its MuJoCo options.

    Returns the trajectory on ``scenario.sample_times_s`` (t = 0 included). Raises
    ``SimulationError`` if MuJoCo warns or the state goes non-finite.
    """
    plan = plan_scenario(scenario, timestep_s)
    start = time.perf_counter()
    model, controls, steps = plan.model, plan.controls(), plan.sample_steps
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, plan.initial_state, _FULL)
    n = len(steps)
    states = np.empty((n, len(plan.initial_state)))
    sensors = np.empty((n, model.nsensordata))
    states[0] = plan.initial_state
    counts = np.empty((plan.n_steps, 2))
    found = list(plan.parts.force_sensors)
    checkpoint = np.empty(mujoco.mj_stateSize(model, _CHECKPOINT))
    ctrl = data.ctrl
    step = mujoco.mj_step
    for i in range(n):
        first = steps[i]
        last = steps[i + 1] if i + 1 < n else first + 1
        mujoco.mj_getState(model, data, checkpoint, _CHECKPOINT)
        ctrl[:] = controls[first]
        step(model, data)  # sensordata then holds the sensors of the step's start state
        sensors[i] = data.sensordata
        counts[first] = data.sensordata[found]
        for j in range(first + 1, last):
            ctrl[:] = controls[j]
            step(model, data)
            counts[j] = data.sensordata[found]
        if data.warning.number.any():
            _raise_at_failing_step(model, data, checkpoint, controls, first, last, scenario.name)
        if i + 1 < n:
            mujoco.mj_getState(model, data, states[i + 1], _FULL)
    return _finish(plan, states, sensors, counts, "step", time.perf_counter() - start)


def _raise_at_failing_step(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    checkpoint: Array,
    controls: Array,
    first: int,
    last: int,
    name: str,
) -> None:
    """Replay steps first..last-1 from the checkpoint to find the step MuJoCo warned in."""
    data.warning.number[:] = 0
    mujoco.mj_setState(model, data, checkpoint, _CHECKPOINT)
    for j in range(first, last):
        t = data.time
        data.ctrl[:] = controls[j]
        mujoco.mj_step(model, data)
        if data.warning.number.any():
            names = [w.name for w in mujoco.mjtWarning.__members__.values()]
            raised = ", ".join(names[k] for k in np.flatnonzero(data.warning.number))
            raise SimulationError(SIMULATOR, float(t), f"{name}: MuJoCo warning {raised}")
    raise SimulationError(SIMULATOR, float(data.time), f"{name}: MuJoCo warning, not on replay")


def simulate_batch(
    scenarios: Sequence[Scenario], *, nthread: int | None = None
) -> list[Trajectory | Failure]:
    """Simulate many scenarios on ``nthread`` threads; same numbers as :func:`simulate`.

    Scenarios may differ in everything (parameters, mu, timestep, variant, duration...). Each is
    one single-threaded ``mujoco.rollout`` call (rollout releases the GIL), run on a pool of
    ``nthread`` Python threads, longest first, so that threads stay busy whatever the mix of
    model sizes and step counts (one rollout call must share both; rollout's own thread pool
    left a core idle behind every short group). ``nthread`` defaults to
    ``$DDXVAL_MUJOCO_THREADS``, else the CPU count. If a rollout diverges, that scenario is
    replayed with the step loop, and its ``Failure`` (warning name, failing step's time) takes
    its place in the returned list; the others are unaffected. Scenarios the twin cannot tell
    apart (``_rollout_key``: the same robot, options, voltages and samples, e.g. one case under
    two reference contact laws) share one rollout: MuJoCo is deterministic, so the numbers are
    those of separate rollouts.
    """
    plans = [plan_scenario(s) for s in scenarios]
    if nthread is None:
        given = os.environ.get(THREADS_VARIABLE, "").strip()
        if given and not (given.isdigit() and int(given) >= 1):
            raise ParameterError(THREADS_VARIABLE, given, "an integer >= 1", "the environment")
        nthread = int(given) if given else (os.cpu_count() or 1)
    if isinstance(nthread, bool) or not isinstance(nthread, int) or nthread < 1:
        raise ParameterError("nthread", nthread, "an integer >= 1")
    keys = [_rollout_key(plan) for plan in plans]
    first_of: dict[tuple[object, ...], int] = {}
    for i, key in enumerate(keys):
        first_of.setdefault(key, i)
    unique = sorted(first_of.values(), key=lambda i: plans[i].n_steps, reverse=True)
    ordered = [plans[i] for i in unique]
    if nthread == 1 or len(ordered) <= 1:
        outcomes = [_rollout_one(plan) for plan in ordered]
    else:
        with ThreadPoolExecutor(min(nthread, len(ordered))) as threads:
            outcomes = list(threads.map(_rollout_one, ordered))
    results = dict(zip(unique, outcomes, strict=True))
    return [results[i] if first_of[key] == i else _shared(results[first_of[key]], plans[i])
            for i, key in enumerate(keys)]  # fmt: skip


def _rollout_key(plan: Plan) -> tuple[object, ...]:
    """Everything a rollout's numbers depend on: the model's inputs (parameters, options), the
    voltages held over each step and the steps recorded. Scenarios that differ only in what
    the twin does not see (their names, the reference's options) have the same key."""
    return (plan.scenario.parameters, plan.scenario.robot, plan.options,
            plan.controls().tobytes(), plan.sample_steps.tobytes())  # fmt: skip


def _shared(outcome: Trajectory | Failure, plan: Plan) -> Trajectory | Failure:
    """``plan``'s result from the rollout of another scenario with the same key: the same
    numbers under its own name (its info says whose rollout it is); a failure is run again, so
    that its message names this scenario."""
    if isinstance(outcome, Failure):
        return _rollout_one(plan)
    copied = {f.name: getattr(outcome, f.name).copy() for f in dataclasses.fields(outcome)
              if isinstance(getattr(outcome, f.name), np.ndarray)}  # fmt: skip
    extras = {name: series.copy() for name, series in outcome.extras.items()}
    info = {**outcome.info, "wall_time_s": 0.0, "rollout_of": outcome.scenario}
    return dataclasses.replace(outcome, scenario=plan.scenario.name, extras=extras, info=info,
                               **copied)  # fmt: skip


def _rollout_one(plan: Plan) -> Trajectory | Failure:
    """One scenario in one rollout call on the calling thread, rows mapped to samples as in
    :func:`simulate`."""
    start = time.perf_counter()
    name = plan.scenario.name
    controls = plan.controls()
    # One padding step, so that a warning in the last step shows as a stalled final row.
    controls = np.concatenate([controls, controls[-1:]])
    with rollout.Rollout(nthread=0) as pool:
        state, sensordata = pool.rollout(
            plan.model, mujoco.MjData(plan.model), plan.initial_state[None], controls[None]
        )
    state, sensordata = state[0], sensordata[0]
    wall = time.perf_counter() - start
    times = np.concatenate([[plan.initial_state[0]], state[:, 0]])
    try:
        if np.any(np.diff(times) <= 0.0):
            # Rollout froze the rows after a warning; the step loop replays it and raises
            # with the warning's name and the start time of the failing step.
            simulate(plan.scenario, timestep_s=plan.options.timestep_s)
            raise SimulationError(
                SIMULATOR, float(times[-1]), f"{name}: rollout stopped; replay did not"
            )
        # Row j holds the state after step j + 1 and the sensors of the state before it.
        steps = plan.sample_steps
        states = np.concatenate([plan.initial_state[None, :], state[steps[1:] - 1]])
        counts = contact_counts(plan.model, sensordata[: plan.n_steps], plan.parts)
        return _finish(plan, states, sensordata[steps], counts, "rollout", wall)
    except SimulationError as error:
        return Failure.from_error(SIMULATOR, name, error)
