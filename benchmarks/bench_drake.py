"""Speed of the Drake twin, and where it lands beside the MuJoCo twin and the reference.

Usage (Python >= 3.12 with the ``drake`` extra):
    python benchmarks/bench_drake.py [--repeat 3] [--duration 20] [--compare] [--convergence]

Prints
- the median wall time of ``ddxval_drake.simulate`` on a 20 s scenario at 1 ms (twin built and
  settled beforehand: ``prepare`` is cached), and per step;
- the same scenario through Drake's ``Simulator.AdvanceTo`` alone (one call, no readout): the
  part of the time that is Drake's own discrete update rather than our sampling loop;
- Drake's floor: a lone sphere resting on a half space, the smallest contact problem its
  discrete plant solves, stepped at 1 ms in each SAP approximation (CPU-us per step);
- with ``--compare``: the final centre-of-mass distances after ``--duration`` s at 10/10 V and
  10/15 V between Drake, MuJoCo (planar, 1 ms) and the reference (coulomb law, the matched
  physics of the built-in suite), and Drake's steady wheel speed against the free-running
  U k / (R B + k^2) and the SAP-tolerance prediction of ``ddxval_drake.contact``, and the
  straight-run budget of ``ddxval_drake.budget`` at 10/10 V;
- with ``--convergence``: Drake's and MuJoCo's extrapolated estimates at 10/15 V, their
  uncertainties, observed orders, and the distances between the estimates.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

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
from pydrake.systems.framework import DiagramBuilder

from ddxval import PAPER_PARAMETERS, Scenario, paper_scenario
from ddxval.mjcf.simulator import SIMULATOR as MUJOCO
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.trajectory import Trajectory
from ddxval_drake import contact
from ddxval_drake.budget import straight_budget
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import prepare, simulate, voltage_trajectory
from ddxval_drake.simulator import SIMULATOR as DRAKE


def drake_alone_s(scenario: Scenario) -> tuple[float, float]:
    """Wall and CPU time of one AdvanceTo over the whole scenario: Drake stepping alone."""
    options = DrakeOptions()
    twin, settled = prepare(scenario.parameters, options)
    steps = round(scenario.duration_s / options.time_step_s)
    twin.voltages.UpdateTrajectory(voltage_trajectory(scenario, options.time_step_s, steps))
    simulator = Simulator(twin.diagram, settled.Clone())
    simulator.Initialize()
    start, cpu = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(scenario.duration_s - 0.5 * options.time_step_s)
    return time.perf_counter() - start, time.process_time() - cpu


def lone_sphere_us_per_step(approximation: str, duration_s: float, time_step_s: float) -> float:
    """CPU-us per step of a 1 kg, 0.1 m sphere resting on a half space (Drake's floor)."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step_s)
    plant.set_discrete_contact_approximation(getattr(DiscreteContactApproximation, approximation))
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
    simulator = Simulator(diagram, context)
    simulator.Initialize()
    cpu = time.process_time()
    simulator.AdvanceTo(duration_s)
    return 1e6 * (time.process_time() - cpu) / round(duration_s / time_step_s)


def floor(repeat: int, duration_s: float) -> None:
    """Drake's own cost per step on the smallest contact problem, per SAP approximation."""
    for approximation in ("kSap", "kLagged", "kSimilar"):
        costs = [lone_sphere_us_per_step(approximation, duration_s, 1e-3) for _ in range(repeat)]
        print(
            f"lone sphere on a half space, {approximation}, 1 ms: median "
            f"{statistics.median(costs):.0f} CPU-us per step ({min(costs):.0f}-{max(costs):.0f})"
        )


def distance_mm(a: Trajectory, b: Trajectory) -> float:
    return 1e3 * float(np.linalg.norm(a.final_position_m - b.final_position_m))


def speed(repeat: int, duration_s: float) -> None:
    scenario = paper_scenario("bench_10_15", 10.0, 15.0, duration_s=duration_s)
    prepare(scenario.parameters, DrakeOptions())
    times, cpus = [], []
    for _ in range(repeat):
        start, cpu = time.perf_counter(), time.process_time()
        simulate(scenario)
        times.append(time.perf_counter() - start)
        cpus.append(time.process_time() - cpu)
    alone = [drake_alone_s(scenario) for _ in range(repeat)]
    steps = round(duration_s / DrakeOptions().time_step_s)
    median, median_cpu = statistics.median(times), statistics.median(cpus)
    bare, bare_cpu = (statistics.median(column) for column in zip(*alone, strict=True))
    print(
        f"simulate, {duration_s:g} s at 1 ms, median of {repeat}: wall {median:.2f} s "
        f"({min(times):.2f}-{max(times):.2f}), CPU {median_cpu:.2f} s, "
        f"{1e6 * median_cpu / steps:.0f} CPU-us per step"
    )
    print(
        f"Drake's AdvanceTo alone: wall {bare:.2f} s, CPU {bare_cpu:.2f} s, "
        f"{1e6 * bare_cpu / steps:.0f} CPU-us per step: the sampling loop and readout are "
        f"{100 * (median_cpu - bare_cpu) / median_cpu:.0f}% of the CPU time"
    )
    print(f"(load average while measuring: {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


def compare(duration_s: float, convergence: bool) -> None:
    coulomb = ReferenceOptions(contact_law="coulomb", method="BDF")
    for left, right in ((10.0, 10.0), (10.0, 15.0)):
        scenario = paper_scenario(f"v{left:g}_{right:g}", left, right, duration_s=duration_s)
        scenario = scenario.with_options(REFERENCE.name, coulomb)
        drake, mujoco = DRAKE.simulate(scenario), MUJOCO.simulate(scenario)
        reference = REFERENCE.simulate(scenario)
        print(
            f"{left:g}/{right:g} V after {duration_s:g} s: drake-mujoco "
            f"{distance_mm(drake, mujoco):.1f} mm, drake-reference "
            f"{distance_mm(drake, reference):.1f} mm, mujoco-reference "
            f"{distance_mm(mujoco, reference):.1f} mm; drake at "
            f"({drake.x[-1]:.4f}, {drake.y[-1]:.4f}) m, {drake.info['wall_time_s']:.1f} s"
        )
        if left == right:
            free = left * 0.1 / (0.5 * 0.1 + 0.1**2)
            predicted = contact.steady_wheel_speed_rad_s(PAPER_PARAMETERS, DrakeOptions(), left)
            print(
                f"  steady wheel speed {drake.w1[-1]:.4f} rad/s: free-running {free:.4f}, "
                f"SAP-tolerance prediction {predicted:.4f} (MuJoCo {mujoco.w1[-1]:.4f})"
            )
            budget = straight_budget(PAPER_PARAMETERS, DrakeOptions(), left, duration_s, 0.01)
            divergence = drake.x[-1] - reference.x[-1]
            residual = drake.x[-1] - budget.drake.x_m
            print(
                f"  budget, x: drake - reference {1e3 * divergence:.3f} mm = creep "
                f"{1e3 * budget.creep_m:.3f} + rolling radius {1e3 * budget.rolling_radius_m:.3f}"
                f" + SAP tolerance {1e3 * budget.sap_tolerance_m:.3f} (freeze at "
                f"{budget.drake.freeze_s:.2f} s) + residual {1e3 * residual:.3f} mm (Drake's "
                f"time step; the linearised reference is "
                f"{1e6 * (budget.reference.x_m - reference.x[-1]):.2f} um off)"
            )
        if convergence and left != right:
            (d_est,) = DRAKE.convergence([scenario], [drake])
            (m_est,) = MUJOCO.convergence([scenario], [mujoco])
            for name, estimate, run in (("drake", d_est, drake), ("mujoco", m_est, mujoco)):
                print(
                    f"  {name} estimate: {distance_mm(estimate.converged, run):.2f} mm from "
                    f"its run, uncertainty {1e3 * estimate.uncertainty_m:.3f} mm, observed "
                    f"order {float(estimate.info['observed_order']):.3f}"
                )
            print(
                f"  estimates apart: {distance_mm(d_est.converged, m_est.converged):.1f} mm; "
                f"drake estimate to reference {distance_mm(d_est.converged, reference):.1f} mm"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--compare", action="store_true")
    parser.add_argument("--convergence", action="store_true")
    arguments = parser.parse_args()
    speed(arguments.repeat, arguments.duration)
    floor(arguments.repeat, arguments.duration)
    if arguments.compare or arguments.convergence:
        compare(arguments.duration, arguments.convergence)


if __name__ == "__main__":
    main()
