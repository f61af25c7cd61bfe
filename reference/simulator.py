"""The bond-graph reference as a simulator of the suite: scenario in, ``Trajectory`` out.

``simulate_reference`` integrates the robot's derived state equations (``robot``) with
``solve_ivp`` at the scenario's reference options; its numerical uncertainty
(``ReferenceSimulator.convergence``) is a second solve at tolerances ``TIGHTENING`` times tighter,
the error of a tolerance-controlled solve scaling with its tolerance. ``simulate_batch`` solves
scenarios that share a model, a batch-capable method and a time grid in one vectorised solve
(``simulate_together``), the rest one by one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Hashable, Sequence
from dataclasses import replace

import numpy as np

from bgmodel.errors import SimulationFailedError
from bgmodel.expr import Expr
from bgmodel.simulate import Model, SimulationResult, simulate
from ddxval.errors import SimulationError
from ddxval.reference.actuators import command_input, command_source, drive_of, drive_values
from ddxval.reference.cone import STATES, ConeLaw, run_cone_law
from ddxval.reference.noslip_rows import LATERAL_BOND
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.robot import (
    ROTATIONAL_ROWS,
    SIDES,
    GraphStructure,
    parameter_values,
    point_labels,
    robot_model,
    uses_cone_law,
)
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.soft_contact import soft_contact
from ddxval.trajectory import Array, Trajectory
from ddxval.voltage import Constant, VoltageProfile

NAME = "reference"
TRAJECTORY_SIGNALS: dict[str, str] = {
    "v": "chassis.v",
    "theta_dot": "chassis.theta_dot",
    "w1": "left.w",
    "w2": "right.w",
    "i1": "left.i",
    "i2": "right.i",
    "F1": "F1",
    "F2": "F2",
}
"""Trajectory series -> the robot graph's detector signal (``ddxval.reference.robot``)."""
ROTATIONAL_TORQUES = {"torsion": 3, "rolling": 4}
"""A wheel's rotational rows' torques on the robot, N m (trajectory extras ``torsion1_N_m``,
``rolling2_N_m``, ...), and where the cone law's forces hold them."""
INPUTS = {"left_voltage": "left.U", "right_voltage": "right.U"}
"""Scenario voltage profile -> the robot graph's input (the motor parts' effort sources)."""
TIGHTENING = 100.0
"""The convergence solve runs at rtol / TIGHTENING and atol / TIGHTENING."""
TIGHTEST_RTOL = 1e-13
"""solve_ivp cannot go much below 100 machine epsilons; tighter requests stop here."""
BATCH_METHODS = ("RK45", "RK23", "DOP853", "Radau", "BDF")
"""Methods whose scenarios ``simulate_batch`` solves together (LSODA takes dense Jacobians
only, too large for a batch: its scenarios are solved one by one)."""


def reference_options(scenario: Scenario) -> ReferenceOptions:
    """The scenario's reference options (defaults if it has none)."""
    return scenario.options_for(NAME, ReferenceOptions)


def structure_of(scenario: Scenario) -> GraphStructure:
    """The reference graph's structure for a scenario: its options' and its robot's drive."""
    robot = None if scenario.robot is None else scenario.robot.robot
    return GraphStructure.of(reference_options(scenario), drive_of(robot))


def scenario_values(scenario: Scenario) -> dict[str, float]:
    """The graph's parameter values for a scenario (its robot's drive's included)."""
    values = parameter_values(scenario.parameters, reference_options(scenario))
    if scenario.robot is not None:
        values |= drive_values(scenario.robot.robot)
    return values


def scenario_inputs(scenario: Scenario) -> dict[str, object]:
    """The graph's inputs: the scenario's two profiles, as the paper's motors' voltages or as
    a robot's commands clamped and in each wheel's forward sense (``command_input``)."""
    if scenario.robot is None:
        return {name: _engine_input(getattr(scenario, profile))
                for profile, name in INPUTS.items()}  # fmt: skip
    robot = scenario.robot.robot
    source = command_source(robot.actuator.kind)
    sides = (("left", scenario.left_voltage, robot.left_direction),
             ("right", scenario.right_voltage, robot.right_direction))  # fmt: skip
    return {f"{part}.{source}": command_input(profile, robot.actuator, direction)
            for part, profile, direction in sides}  # fmt: skip


def simulate_reference(scenario: Scenario) -> Trajectory:
    """Simulate a scenario with the bond-graph reference; raises SimulationError on failure."""
    options = reference_options(scenario)
    if uses_cone_law(options):
        return _simulate_cone(scenario, options)
    model = robot_model(structure_of(scenario))
    inputs = scenario_inputs(scenario)
    result = _solve(
        model,
        (0.0, scenario.duration_s),
        parameters=scenario_values(scenario),
        inputs=inputs,
        t_eval=scenario.sample_times_s,
        method=options.method,
        rtol=options.rtol,
        atol=options.atol,
        breakpoints=_breakpoints([scenario]),
        jacobian=options.jacobian,  # type: ignore[arg-type]
    )
    outputs = _outputs(model.equations.signals, model.equations.efforts, options)
    values = dict(zip(outputs, result.evaluate(list(outputs.values())), strict=True))
    states = {name: result.state(f"chassis.{name}") for name in ("x", "y", "theta")}
    return _trajectory(scenario, options, states, values, {"nfev": result.nfev})


def _simulate_cone(scenario: Scenario, options: ReferenceOptions) -> Trajectory:
    """A scenario on the numerical cone law (``reference.cone``)."""
    p = scenario.parameters
    if scenario.robot is not None and scenario.robot.robot.actuator.kind != "dcmotor":
        kind = scenario.robot.robot.actuator.kind
        raise SimulationError(NAME, 0.0, f"the cone law drives DC motors, not a {kind}")
    left, right = scenario_inputs(scenario).values() if scenario.robot else (
        scenario.left_voltage, scenario.right_voltage)  # fmt: skip
    law = ConeLaw(
        parameters=p,
        constraint=options.soft,
        normal_dynamics="normal_dynamics" in options.soft_effects,
        bounce_speed_m_s=options.bounce_speed_m_s,
        contact_offsets_m=options.contact_offsets_m,
        torsional_friction_m=options.torsional_friction_m,
        rolling_friction_m=options.rolling_friction_m,
    )
    run = run_cone_law(
        law,
        lambda t: float(left(t)),  # type: ignore[operator]
        lambda t: float(right(t)),  # type: ignore[operator]
        scenario.sample_times_s,
        _breakpoints([scenario]),
        options.method,
        options.rtol,
        options.atol,
    )
    y, force = run.states, run.wheel_force
    column = {name: y[:, k] for k, name in enumerate(STATES)}
    values = {
        "v": column["v"], "theta_dot": column["omega"], "w1": column["w1"], "w2": column["w2"],
        "i1": column["i1"], "i2": column["i2"], "F1": force[:, 0, 1], "F2": force[:, 1, 1],
        "lateral_velocity_m_s": column["u"], "lateral1_N": force[:, 0, 2],
        "lateral2_N": force[:, 1, 2],
    }  # fmt: skip
    penetration = -column["z"] if law.normal_dynamics else law.rest_sink_m + 0 * column["z"]
    penetration = np.maximum(penetration, 0.0)
    for side in SIDES:
        values[f"sink{side}_m"] = penetration
        values[f"rolling_radius{side}_m"] = p.wheel_radius_m - 0.5 * penetration
    values["z_m"] = column["z"]
    values["contact_share"] = run.share
    if law.points_per_wheel > 1:
        labels = [label for side in SIDES for label in point_labels(side, law.points_per_wheel)]
        for k, label in enumerate(labels):
            for index, part in enumerate(("normal", "forward", "lateral")):
                values[f"point{label}_{part}_N"] = run.force[:, k, index]
    frictions = (law.torsional_friction_m, law.rolling_friction_m)
    for (key, k), friction in zip(ROTATIONAL_TORQUES.items(), frictions, strict=True):
        if friction > 0.0:
            for j, side in enumerate(SIDES):
                values[f"{key}{side}_N_m"] = force[:, j, k]
    states = {"x": column["x"], "y": column["y"], "theta": column["theta"]}
    normal = (force[:, 0, 0], force[:, 1, 0])
    info = {"nfev": run.nfev, "mode_changes": run.mode_changes}
    return _trajectory(scenario, options, states, values, info, normal)


def simulate_together(scenarios: Sequence[Scenario]) -> list[Trajectory]:
    """Scenarios sharing a compiled model, solver, tolerances and sample times, in one solve.

    The engine solves the batch as one system (parameters and inputs as arrays of shape (k,)),
    whose step-size control holds the RMS error over all k members to the tolerance: a single
    member may carry up to sqrt(k) times its share. The batch therefore runs at rtol / sqrt(k)
    and atol / sqrt(k), so that every member is solved at least as accurately as alone. Raises
    SimulationError if the solve fails (one member can fail all: see ``simulate_batch``).
    """
    first = scenarios[0]
    options = reference_options(first)
    if any(_batch_key(s) != _batch_key(first) for s in scenarios):
        raise ValueError("simulate_together needs one model, solver, tolerance and time grid")
    model = robot_model(structure_of(first))
    rtol = max(options.rtol / math.sqrt(len(scenarios)), TIGHTEST_RTOL)
    per_member = [scenario_values(s) for s in scenarios]
    parameters = {name: np.array([v[name] for v in per_member]) for name in per_member[0]}
    if first.robot is None:
        inputs = {name: _stacked([getattr(s, profile) for s in scenarios])
                  for profile, name in INPUTS.items()}  # fmt: skip
    else:
        each = [scenario_inputs(s) for s in scenarios]
        inputs = {name: _stacked_functions([given[name] for given in each])
                  for name in each[0]}  # fmt: skip
    result = _solve(
        model,
        (0.0, first.duration_s),
        parameters=parameters,
        inputs=inputs,
        t_eval=first.sample_times_s,
        method=options.method,
        rtol=rtol,
        atol=options.atol * rtol / options.rtol,
        breakpoints=_breakpoints(scenarios),
    )
    outputs = _outputs(model.equations.signals, model.equations.efforts, options)
    evaluated = result.evaluate(list(outputs.values()))
    info = {"nfev": result.nfev, "batch_size": len(scenarios), "batch_rtol": rtol}
    return [
        _trajectory(
            scenario,
            reference_options(scenario),
            {name: result.state(f"chassis.{name}")[j] for name in ("x", "y", "theta")},
            {name: values[j] for name, values in zip(outputs, evaluated, strict=True)},
            info,
        )
        for j, scenario in enumerate(scenarios)
    ]


def _solve(model: Model, t_span: tuple[float, float], **arguments: object) -> SimulationResult:
    """The engine's solve, its failure restated in the suite's words (``SimulationError``).

    Without the engine's storage switching (``bgmodel.switching``): the robot's dependent
    storage is its contacts' inertias (``reference.robot``), whose equations divide by masses
    and inertias plus contact masses, perturbed by the loads' and the attitude's terms (each a
    lever's or a creep's relative change with the load, far below 1): never near zero, so no
    other choice of storage is better conditioned, and watching every other choice's health
    after each step (and deriving their equations) cost half of a free robot's solve. Were a
    denominator to vanish, the engine's watch stops the run, saying when and why."""
    try:
        return simulate(model, t_span, switch_storage=False,  # type: ignore[arg-type]
                        **arguments).raise_for_status()
    except SimulationFailedError as error:
        raise SimulationError(NAME, error.time_s, error.reason) from error


def _batch_key(scenario: Scenario) -> Hashable:
    """What scenarios solved together must share."""
    options = reference_options(scenario)
    return (structure_of(scenario), options.method, options.rtol, options.atol,
            scenario.duration_s, scenario.sample_period_s)  # fmt: skip


def _breakpoints(scenarios: Sequence[Scenario]) -> list[float]:
    """Every time at which a voltage of one of the scenarios jumps, s (the solver restarts)."""
    times: set[float] = set()
    for scenario in scenarios:
        times |= {*scenario.left_voltage.breakpoints_s, *scenario.right_voltage.breakpoints_s}
    return sorted(times)


def _stacked(profiles: Sequence[VoltageProfile]) -> Array | Callable[[float], Array]:
    """k voltage profiles as one batch input: their values, shape (k,), V."""
    if all(isinstance(p, Constant) for p in profiles):
        return np.array([p.voltage_V for p in profiles])  # type: ignore[attr-defined]
    return lambda t: np.array([p(t) for p in profiles], dtype=float)


def _stacked_functions(functions: Sequence[Callable[[float], object]]) -> Callable[[float], Array]:
    """k command functions as one batch input, shape (k,)."""
    return lambda t: np.array([f(t) for f in functions], dtype=float)


def _outputs(signals: dict[str, Expr], efforts: dict[str, Expr],
             options: ReferenceOptions) -> dict[str, Expr]:  # fmt: skip
    """The signals a trajectory is read from (and the lateral ones where the model has them;
    a drive without a current, a torque motor or a velocity servo, has none); on several
    contact points per wheel, also each point's forward and lateral force (extras
    ``point1a_forward_N``, ``point1a_lateral_N``, ...; ``reference.robot.point_labels``), a
    wheel's lateral force their sum."""
    outputs: dict[str, Expr] = {key: signals[name] for key, name in TRAJECTORY_SIGNALS.items()
                                if name in signals}  # fmt: skip
    points = {side: point_labels(side, options.points_per_wheel) for side in SIDES}
    if options.points_per_wheel > 1:
        for label in (label for labels in points.values() for label in labels):
            outputs[f"point{label}_forward_N"] = signals[f"F{label}"]
    if "chassis.u" in signals:
        outputs["lateral_velocity_m_s"] = signals["chassis.u"]
        for side in SIDES:
            if options.points_per_wheel == 1:
                outputs[f"lateral{side}_N"] = _lateral_force(efforts, side)
                continue
            lateral = [_lateral_force(efforts, label) for label in points[side]]
            for label, force in zip(points[side], lateral, strict=True):
                outputs[f"point{label}_lateral_N"] = force
            outputs[f"lateral{side}_N"] = sum(lateral[1:], lateral[0])
    for key, row in zip(ROTATIONAL_TORQUES, ROTATIONAL_ROWS, strict=True):
        for side in SIDES:
            if f"{row}{side}" in efforts:  # the bond into the row takes the row's torque
                outputs[f"{key}{side}_N_m"] = -efforts[f"{row}{side}"]
    return outputs


def _trajectory(
    scenario: Scenario,
    options: ReferenceOptions,
    states: dict[str, Array],
    values: dict[str, Array],
    solver: dict[str, float | int],
    normal: tuple[Array, Array] | None = None,
) -> Trajectory:
    """One scenario's trajectory from its solved states (x, y, theta) and output signals
    (``normal``: the wheels' normal loads where the law computes them, else m g / 2 or the
    soft law's wheel support)."""
    t = scenario.sample_times_s
    p = scenario.parameters
    support = options.wheel_support
    if normal is None:
        load = (p.wheel_normal_load_N if support is None else support.normal_load_N) * np.ones_like(
            t
        )
        normal = (load, load.copy())
    extras = {name: values[name] for name in values if name not in TRAJECTORY_SIGNALS}
    if options.contact_law == "soft" and not uses_cone_law(options):
        contact = soft_contact(p, options.soft, support, options.points_per_wheel)
        radius = parameter_values(p, options)["rho"]
        for side in SIDES:
            extras[f"sink{side}_m"] = contact.sink_m * np.ones_like(t)
            extras[f"rolling_radius{side}_m"] = radius * np.ones_like(t)
        if options.points_per_wheel > 1:  # each point's share of its wheel's load
            share = normal[0] / options.points_per_wheel
            for side in SIDES:
                for label in point_labels(side, options.points_per_wheel):
                    extras[f"point{label}_normal_N"] = share.copy()
    v, theta_dot = values["v"], values["theta_dot"]
    offset = options.cm_ahead_of_axle_m  # x, y: the centre of mass, d ahead of the axle
    return Trajectory(
        simulator=NAME,
        scenario=scenario.name,
        t=t,
        x=states["x"] + offset * np.cos(states["theta"]),
        y=states["y"] + offset * np.sin(states["theta"]),
        theta=states["theta"],
        v=v,
        theta_dot=theta_dot,
        w1=values["w1"],
        w2=values["w2"],
        i1=values.get("i1", np.full_like(t, np.nan)),  # no current: a torque or velocity drive
        i2=values.get("i2", np.full_like(t, np.nan)),
        F1=values["F1"],
        F2=values["F2"],
        slip1=_slip(p.wheel_radius_m, values["w1"], v - p.half_axle_m * theta_dot),
        slip2=_slip(p.wheel_radius_m, values["w2"], v + p.half_axle_m * theta_dot),
        N1=normal[0],
        N2=normal[1],
        extras=extras,
        info={**_law_info(options), **solver, **({"cm_ahead_of_axle_m": offset} if offset else {})},
    )


def _law_info(options: ReferenceOptions) -> dict[str, float | int | str]:
    """What a run says of the law and solver it ran with (the coulomb law's slip scale too, for
    whoever explains a divergence from the run)."""
    law = options.contact_law
    return {
        "contact_law": law,
        "soft_effects": ", ".join(options.soft_effects) if law == "soft" else "",
        "method": options.method,
        "rtol": options.rtol,
        "atol": options.atol,
        "jacobian": options.jacobian,
        **({"slip_scale_m_s": options.slip_scale_m_s} if law == "coulomb" else {}),
    }


def _engine_input(profile: VoltageProfile) -> float | VoltageProfile:
    """A constant voltage as the number it is (the engine then builds no input function)."""
    return float(profile.voltage_V) if isinstance(profile, Constant) else profile


def _slip(radius_m: float, w: Array, wheel_centre_speed: Array) -> Array:
    """The shared convention: r w - (forward speed of the wheel centre), nominal r, m/s."""
    return radius_m * w - wheel_centre_speed


def _lateral_force(efforts: dict[str, Expr], side: str) -> Expr:
    """Ground force on a wheel along the chassis' left axis: jdot source - creep - inertia
    (with load-following creep, what reaches the chassis through the rows' transformer)."""
    if LATERAL_BOND in efforts:  # the hard lateral row's force, half on each wheel
        return 0.5 * efforts[LATERAL_BOND]
    if f"lat{side}" in efforts:
        return -efforts[f"lat{side}"]
    force = -efforts[f"lat_c{side}"]
    if f"lat_j{side}" in efforts:
        force = force + efforts[f"lat_j{side}"] - efforts[f"lat_m{side}"]
    return force


def tightened(options: ReferenceOptions) -> ReferenceOptions:
    """The options of the convergence solve: tolerances TIGHTENING times tighter."""
    rtol = max(options.rtol / TIGHTENING, TIGHTEST_RTOL)
    factor = options.rtol / rtol
    return replace(options, rtol=rtol, atol=options.atol / factor)


class ReferenceSimulator(Simulator):
    """The bond-graph reference (``ddxval.reference.robot`` on ``bgmodel``)."""

    name = NAME
    label = "bond-graph reference"
    options_type = ReferenceOptions
    models_robots = True

    def simulate(self, scenario: Scenario) -> Trajectory:
        return simulate_reference(scenario)

    def simulate_batch(self, scenarios: Sequence[Scenario]) -> list[Trajectory | Failure]:
        """Scenarios on a method that takes batches (``BATCH_METHODS``) and sharing a model,
        tolerances and time grid are solved together (``simulate_together``), the others one by
        one; a batch that fails is solved again one by one, so that each failure is its own."""
        out: list[Trajectory | Failure | None] = [None] * len(scenarios)
        groups: dict[Hashable, list[int]] = {}
        for index, scenario in enumerate(scenarios):
            options = reference_options(scenario)
            if options.method in BATCH_METHODS and not uses_cone_law(options):
                groups.setdefault(_batch_key(scenario), []).append(index)
            else:
                out[index] = self._attempt(scenario)
        for indices in groups.values():
            members = [scenarios[i] for i in indices]
            try:
                solved: list[Trajectory | Failure] = (
                    simulate_together(members) if len(members) > 1 else [self.simulate(members[0])]
                )
            except SimulationError:
                solved = [self._attempt(scenario) for scenario in members]
            for index, trajectory in zip(indices, solved, strict=True):
                out[index] = trajectory
        return out  # type: ignore[return-value]

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        """A solve at tighter tolerances; its own error is estimated as the nominal solve's
        error (the difference) scaled down by the tightening, error being proportional to the
        tolerance for these error-controlled methods."""
        out: list[Convergence | Failure] = []
        for scenario, nominal in zip(scenarios, trajectories, strict=True):
            options = reference_options(scenario)
            tight = tightened(options)
            converged = self._attempt(scenario.with_options(NAME, tight))
            if isinstance(converged, Failure):
                out.append(converged)
                continue
            factor = options.rtol / tight.rtol
            gap = float(np.linalg.norm(converged.final_position_m - nominal.final_position_m))
            out.append(
                Convergence(
                    method=f"solve at rtol {tight.rtol:g}, atol {tight.atol:g}",
                    converged=converged,
                    uncertainty_m=gap / factor if factor > 1 else gap,
                    info={"rtol": tight.rtol, "atol": tight.atol, "tightening": factor},
                )
            )
        return out


SIMULATOR = ReferenceSimulator()
