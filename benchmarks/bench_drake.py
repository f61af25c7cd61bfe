"""Speed of the Drake twin beside Drake's own floor, the replica of its SAP step against Drake,
and Drake's explanation of the built-in scenarios.

Usage (Python >= 3.12 with the ``drake`` extra):
    python benchmarks/bench_drake.py [--repeat 3] [--duration 20] [--replica] [--explain]
                                     [--scenario NAME ...]

Prints
- the CPU time of ``ddxval_drake.simulate`` on a 10/15 V scenario of ``--duration`` s at 1 ms
  (twin built and settled beforehand: ``prepare`` is cached), of Drake's ``AdvanceTo`` alone
  over the same scenario (one call, no sampling or readout), of the twin's plant alone
  (no motors, voltage source or multiplexer) fed the motors' torques of the same run (from the
  replica: the same Newton steps) and with its actuation fixed, at rest and in a steady turn,
  and of Drake's floor, a lone sphere resting on a half space (point contact, SAP lagged, 1 ms,
  the same duration): medians of ``--repeat`` rounds, the cases alternated within each round,
  with the load average; and the Newton steps SAP takes per step in each (from the replica);
- with ``--replica``: how far the replica of Drake's step (``ddxval_drake.sap``) ends from
  Drake's run on the built-in scenarios the twin runs (largest distance over the samples), and
  the replica's CPU time per step with Drake's stopping test and solved to round-off;
- with ``--explain``: Drake's own explanation (``ddxval_drake.explain``) of each built-in
  scenario it models (or those named with ``--scenario``), as the suite makes it: divergence,
  every step's shift, residual, uncertainty and whether it closes, with the time it took.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import time
from collections.abc import Callable

import numpy as np
from pydrake.geometry import HalfSpace, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    CoulombFriction,
    DiscreteContactApproximation,
)
from pydrake.multibody.tree import SpatialInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.compare.inputs.scenario_file import builtin_scenarios
from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.scenario import Scenario
from ddxval_drake import sap
from ddxval_drake.build import add_plant
from ddxval_drake.explain import explains
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import prepare, simulate, voltage_trajectory
from ddxval_drake.simulator import SIMULATOR as DRAKE

TIME_STEP_S = 1e-3


def _cpu_s(run: Callable[[], object]) -> float:
    start = time.process_time()
    run()
    return time.process_time() - start


def lone_sphere(duration_s: float) -> tuple[Diagram, Context]:
    """A 1 kg, 0.1 m sphere resting on a half space: the smallest contact problem Drake's
    discrete plant solves (SAP, lagged, the twin's approximation)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, TIME_STEP_S)
    plant.set_discrete_contact_approximation(DiscreteContactApproximation.kLagged)
    ball = plant.AddRigidBody("ball", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
    friction = CoulombFriction(0.6, 0.6)
    plant.RegisterCollisionGeometry(ball, RigidTransform(), Sphere(0.1), "ball", friction)
    plant.RegisterCollisionGeometry(
        plant.world_body(), RigidTransform(), HalfSpace(), "floor", friction
    )
    plant.Finalize()
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.SetFreeBodyPose(plant.GetMyContextFromRoot(context), ball, RigidTransform([0, 0, 0.0999]))
    return diagram, context


def advance(diagram: Diagram, context: Context, duration_s: float) -> None:
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    simulator.AdvanceTo(duration_s - 0.5 * TIME_STEP_S)


def plant_alone(state: np.ndarray, torques: np.ndarray) -> tuple[Diagram, Context]:
    """The twin's plant without the motors, voltage source and multiplexer, its actuation
    fixed at ``torques``, from the plant state ``state``."""
    builder = DiagramBuilder()
    plant = add_plant(builder, PAPER_PARAMETERS, DrakeOptions(time_step_s=TIME_STEP_S))
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant_context = plant.GetMyContextFromRoot(context)
    plant.SetPositionsAndVelocities(plant_context, state)
    plant.get_actuation_input_port().FixValue(plant_context, torques)
    return diagram, context


def plant_replayed(scenario: Scenario) -> Callable[[], tuple[Diagram, Context]]:
    """The twin's plant without the motors, driven by a ``TrajectorySource`` of the torques
    k i the motors give it in ``scenario`` (each step's, from the replica): the twin's run,
    its Newton steps included, without the motors' system and multiplexer (built once; the
    function returned makes a fresh context for each round)."""
    options = DrakeOptions(time_step_s=TIME_STEP_S)
    twin, settled = prepare(scenario.parameters, options)
    steps = round(scenario.duration_s / TIME_STEP_S)
    t = np.arange(steps) * TIME_STEP_S
    state = twin.plant.GetPositionsAndVelocities(twin.plant.GetMyContextFromRoot(settled))
    currents = twin.motors.GetMyContextFromRoot(settled).get_discrete_state_vector().value()
    voltages = np.stack([scenario.left_voltage(t), scenario.right_voltage(t)], axis=1)
    replica = sap.run(scenario.parameters, options, state, currents, voltages,
                      np.arange(steps + 1))  # fmt: skip
    torques = scenario.parameters.motor_constant_Nm_per_A * replica.samples[:, 12:14].T
    breaks = (np.arange(steps + 2) - 0.5) * TIME_STEP_S
    builder = DiagramBuilder()
    plant = add_plant(builder, scenario.parameters, options)
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(
        breaks, np.concatenate([torques, torques[:, -1:]], axis=1))))  # fmt: skip
    builder.Connect(source.get_output_port(), plant.get_actuation_input_port())
    diagram = builder.Build()

    def fresh() -> tuple[Diagram, Context]:
        context = diagram.CreateDefaultContext()
        plant.SetPositionsAndVelocities(plant.GetMyContextFromRoot(context), state)
        return diagram, context

    return fresh


def turning_state(scenario: Scenario, at_s: float) -> tuple[np.ndarray, np.ndarray]:
    """The twin's plant state and motor torques at ``at_s`` of ``scenario``."""
    twin, settled = prepare(scenario.parameters, DrakeOptions())
    twin.voltages.UpdateTrajectory(voltage_trajectory(scenario, TIME_STEP_S, round(at_s * 1e3)))
    context = settled.Clone()
    advance(twin.diagram, context, at_s)
    state = twin.plant.GetPositionsAndVelocities(twin.plant.GetMyContextFromRoot(context))
    currents = twin.motors.GetMyContextFromRoot(context).get_discrete_state_vector().value()
    return state.copy(), scenario.parameters.motor_constant_Nm_per_A * currents


def speed(repeat: int, duration_s: float) -> None:
    scenario = paper_scenario("bench_10_15", 10.0, 15.0, duration_s=duration_s)
    twin, settled = prepare(scenario.parameters, DrakeOptions())
    steps = round(duration_s / TIME_STEP_S)
    rest = twin.plant.GetPositionsAndVelocities(twin.plant.GetMyContextFromRoot(settled)).copy()
    turn, torques = turning_state(paper_scenario("turn", 10.0, 15.0, duration_s=15.0), 15.0)

    replayed = plant_replayed(scenario)

    def drake_alone() -> None:
        twin.voltages.UpdateTrajectory(voltage_trajectory(scenario, TIME_STEP_S, steps))
        advance(twin.diagram, settled.Clone(), duration_s)

    cases: dict[str, Callable[[], object]] = {
        "simulate (the twin's run, sampled every 10 ms)": lambda: simulate(scenario),
        "AdvanceTo alone (the same diagram, one call)": drake_alone,
        "the twin's plant fed the motors' torques": lambda: advance(*replayed(), duration_s),
        "the twin's plant alone, at rest": lambda: advance(*plant_alone(rest, np.zeros(2)),
                                                           duration_s),
        "the twin's plant alone, turning (15 s state)": lambda: advance(
            *plant_alone(turn, torques), duration_s),
        "floor: a lone sphere resting on a half space": lambda: advance(
            *lone_sphere(duration_s), duration_s),
    }  # fmt: skip
    times: dict[str, list[float]] = {name: [] for name in cases}
    loads = [os.getloadavg()[0]]
    for _ in range(repeat):
        for name, case in cases.items():
            times[name].append(_cpu_s(case))
        loads.append(os.getloadavg()[0])
    floor = statistics.median(times["floor: a lone sphere resting on a half space"])
    print(f"{duration_s:g} s at 1 ms, CPU time, median of {repeat} (cases alternated; load "
          f"average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores):")  # fmt: skip
    for name, values in times.items():
        median = statistics.median(values)
        print(f"  {name:50s} {median:6.2f} s ({min(values):.2f}-{max(values):.2f}), "
              f"{1e6 * median / steps:5.0f} us a step, {median / floor:.2f}x the floor")
    run = sap.replicate(scenario, DrakeOptions())
    at_rest = sap.replicate(paper_scenario("rest", 0.0, 0.0, duration_s=duration_s),
                            DrakeOptions())  # fmt: skip
    counts = np.bincount(run.iterations, minlength=4)
    print(f"  SAP's Newton steps a step (replica): the 10/15 V run {np.mean(run.iterations):.2f} "
          f"(0/1/2/3+: {counts[0]}/{counts[1]}/{counts[2]}/{counts[3:].sum()}), at rest "
          f"{np.mean(at_rest.iterations):.2f}")  # fmt: skip


def replica_agreement(scenarios: list[Scenario]) -> None:
    print("replica of Drake's step against Drake's run (largest distance over the samples):")
    for scenario in scenarios:
        options = DRAKE.options(scenario)
        run = simulate(scenario)
        start = time.process_time()
        stopping = sap.replicate(scenario, options)  # type: ignore[arg-type]
        middle = time.process_time()
        sap.replicate(scenario, options, sap.ROUND_OFF_TOLERANCE)  # type: ignore[arg-type]
        end = time.process_time()
        twin = sap.trajectory(scenario, options, stopping)  # type: ignore[arg-type]
        apart = float(np.max(np.hypot(twin.x - run.x, twin.y - run.y)))
        wheels = float(np.max(np.abs(np.concatenate([twin.w1 - run.w1, twin.w2 - run.w2]))))
        steps = stopping.iterations.shape[0]
        print(f"  {scenario.name:24s} {apart:.1e} m, wheels {wheels:.1e} rad/s; replica "
              f"{1e6 * (middle - start) / steps:.1f} us a step (Drake's test, with each step's "
              f"leftover), {1e6 * (end - middle) / steps:.1f} us (to round-off)")  # fmt: skip


def explanations(scenarios: list[Scenario]) -> None:
    print("Drake's own explanation (final (x, y); as the suite makes it):")
    for scenario in scenarios:
        start = time.perf_counter()
        run = DRAKE.simulate(scenario)
        (estimate,) = DRAKE.convergence([scenario], [run])
        reference = REFERENCE.simulate(scenario)
        (reference_estimate,) = REFERENCE.convergence([scenario], [reference])
        if not explains(reference.info):
            continue
        explained = DRAKE.explain(scenario, run, estimate, reference, reference_estimate)  # type: ignore[arg-type]
        wall = time.perf_counter() - start
        assert explained is not None
        steps = ", ".join(f"{s.name} {1e3 * s.shift_norm_m:.4g}" for s in explained.steps)
        state = "closed" if explained.closed else "open"
        stopping = math.hypot(float(estimate.info["sap_stopping_x_m"]),  # type: ignore[union-attr]
                              float(estimate.info["sap_stopping_y_m"]))  # type: ignore[union-attr]  # fmt: skip
        print(f"  {scenario.name}: divergence {1e3 * math.hypot(*explained.divergence_m):.4g} "
              f"mm = {steps} mm; residual {1e6 * explained.residual_m:.3g} um, uncertainty "
              f"{1e6 * explained.uncertainty_m:.3g} um: {state} ({wall:.1f} s wall, estimate "
              f"uncertainty {1e3 * estimate.uncertainty_m:.3g} mm, SAP's stopping "
              f"{1e3 * stopping:.3g} mm)")  # type: ignore[union-attr]  # fmt: skip


def modelled(scenario: Scenario) -> bool:
    """Whether Drake's chain models ``scenario`` (the reference on its coulomb law): the
    others are not run."""
    return REFERENCE.options(scenario).contact_law == "coulomb"  # type: ignore[attr-defined]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--replica", action="store_true")
    parser.add_argument("--explain", action="store_true")
    parser.add_argument("--scenario", action="append", default=[])
    parser.add_argument("--no-speed", action="store_true")
    arguments = parser.parse_args()
    suite = builtin_scenarios()
    if arguments.scenario:
        suite = [s for s in suite if s.name in arguments.scenario]
    if not arguments.no_speed:
        speed(arguments.repeat, arguments.duration)
    if arguments.replica:
        replica_agreement(suite)
    if arguments.explain:
        explanations([s for s in suite if modelled(s)])


if __name__ == "__main__":
    main()
