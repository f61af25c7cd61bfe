"""A user's robot in both simulators: each test robot's 10 s turn with its error budget, and its
cost beside the same scenario on the paper's robot.

For each robot of ``tests/robots`` (read with its own MJCF's options: the twin runs the file as
written), a 10 s turn on the coulomb reference, its commands ramped over 2 s (a geared DC
motor's stall torque would skid its wheels at once), with ``budget = "check"`` where no step is
missing and ``"report"`` where the scenario file refuses the check (the line it refuses it with
is printed). Printed: the steady wheel speeds and turning radius of the reference and the twin
against the closed forms (``tests/test_robot_drives.py``), the budget's divergence, steps,
residual and uncertainty, and the wall time of ``run_suite`` (both simulators, their
uncertainties and the budget) beside the same scenario on the paper's robot: the paper's
parameters with the robot's MuJoCo options (chassis joint, wheel shape and number of casters,
time step, integrator, solver and its caps, cone, solref, solimp), the same duration, commands
(in volts), reference options and budget role; the two robots' own dynamics differ (stiffer
servos, lighter bodies take the reference's solver more steps), so each line also gives the
reference's right-hand sides and the twin's time at dt alone, and the budget's stages on each
(a user's robot has more to explain: its casters' balls, its centre of mass' offset), and the
same two runs without their budgets (the simulators and their uncertainties alone).
The target: the robot's run no dearer than 1.2 x the paper's. Medians of ``--rounds`` runs
each, the two scenarios alternating, the budgets' caches cleared before each run; each run's
wall time, and its CPU time (this process and the forks that prepare its budget), steadier
than the wall time on a shared machine.

With ``--stages`` each budget's stages are timed one after the other in this process instead,
on the robot and on the paper's robot: each stage's graph derived and compiled (its model
uncached), its reference solve and its closed-form prediction, with the compiled right-hand
side's length in lines and the solve's right-hand-side evaluations, where a budget's time goes.

    python benchmarks/bench_robot.py [--rounds 3] [--only planar_dcmotors] [--stages]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import resource
import statistics
import time
from pathlib import Path

from ddxval.compare.analysis import budget
from ddxval.compare.analysis.budget import budget_stages, clear_caches
from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import scenario_from_table
from ddxval.compare.pipeline.results import ScenarioResult
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import REFERENCE, TWIN, registered
from ddxval.errors import ParameterError
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.actuators import drive_of
from ddxval.reference.robot import GraphStructure, robot_model
from ddxval.reference.simulator import reference_options
from ddxval.scenario import Scenario

ROBOTS = Path(__file__).resolve().parents[1] / "tests" / "robots"
COMMANDS = {  # robot: (left, right steady command, in its unit)
    "free_dcmotors": (2.0, 3.0),
    "free_one_skid": (2.0, 3.0),
    "geared_spheres": (0.004, 0.005),
    "planar_dcmotors": (6.0, -4.0),
    "planar_servo": (16.0, 24.0),
    "planar_torque": (0.012, 0.008),
    "velocity_cylinders": (3.0, 4.0),
}
DURATION_S = 10.0
RAMP_S = 2.0


def robot_scenario(
    name: str, robots: Path = ROBOTS, duration_s: float = DURATION_S,
    commands: tuple[float, float] | None = None,
) -> tuple[Scenario, str]:
    """The robot's turn (its file ``name``.xml in ``robots``; its steady ``commands``,
    ``COMMANDS``' by default), with a check budget where allowed (else a report, and why)."""
    left, right = COMMANDS[name] if commands is None else commands
    table = {
        "name": name, "duration_s": duration_s, "robot": f"{name}.xml", "budget": "check",
        "left_command": {"type": "ramp", "start": 0.0, "end": left, "start_s": 0.0,
                         "end_s": RAMP_S},
        "right_command": {"type": "ramp", "start": 0.0, "end": right, "start_s": 0.0,
                          "end_s": RAMP_S},
        "reference": {"contact_law": "coulomb"},
    }  # fmt: skip
    try:
        return scenario_from_table(name, table, robots), ""
    except ParameterError as error:
        return scenario_from_table(name, {**table, "budget": "report"}, robots), str(error)


def paper_scenario(robot: Scenario) -> Scenario:
    """The same scenario on the paper's robot: its parameters, the robot's MuJoCo options (its
    chassis joint, wheel shape, number of casters, contact and numerical settings on the
    built-in twin), commands as volts."""
    twin: MujocoOptions = robot.options[TWIN]  # type: ignore[assignment]
    numerical = {f.name: getattr(twin, f.name) for f in dataclasses.fields(MujocoOptions)}
    casters = len(robot.robot.robot.casters)  # type: ignore[union-attr]
    numerical["casters"] = casters if casters in (1, 2) else 2
    reference = dataclasses.replace(robot.options[REFERENCE], cm_ahead_of_axle_m=0.0,  # type: ignore[arg-type]
                                    wheel_load_N=0.0, wheel_inverse_inertia_1_kg=0.0,
                                    caster_rolling_masses_kg=(), caster_centres_ahead_m=())
    return Scenario(
        name=f"paper_like_{robot.name}", duration_s=robot.duration_s,
        left_voltage=robot.left_voltage, right_voltage=robot.right_voltage,
        parameters=PAPER_PARAMETERS, budget="report",
        options={REFERENCE: reference, TWIN: MujocoOptions(**numerical)},
    )  # fmt: skip


def suite_item(scenario: Scenario, budgets: bool = True) -> ScenarioResult:
    """The scenario's suite item: both simulators' runs and their uncertainties, and (with
    ``budgets``) its budget."""
    simulators = [registered()[name] for name in (REFERENCE, TWIN)]
    return run_suite([scenario], simulators=simulators, budgets=budgets).scenarios[0]


def _cpu_s() -> float:
    """CPU time of this process and of its children that have ended (the budget's forks), s."""
    own, children = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(
        resource.RUSAGE_CHILDREN)  # fmt: skip
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def _timed_suite(scenario: Scenario,
                 budgets: bool = True) -> tuple[ScenarioResult, float, float]:  # fmt: skip
    """The suite item, its wall time and its CPU time (this process and its forks), s."""
    clear_caches()
    start, cpu = time.perf_counter(), _cpu_s()
    item = suite_item(scenario, budgets)
    return item, time.perf_counter() - start, _cpu_s() - cpu


def _steady(item: object, scenario: Scenario) -> str:
    runs = item.runs  # type: ignore[attr-defined]
    lines = []
    for name in (REFERENCE, TWIN):
        run = runs[name].trajectory
        p = scenario.parameters
        radius = p.half_axle_m * (run.w1[-1] + run.w2[-1]) / (run.w2[-1] - run.w1[-1])
        lines.append(f"{name}: w1 {run.w1[-1]:.6g}, w2 {run.w2[-1]:.6g} rad/s, axle radius "
                     f"(kinematic, l (w1 + w2) / (w2 - w1)) {radius:.6g} m, measured "
                     f"{run.v[-1] / run.theta_dot[-1]:.6g} m")  # fmt: skip
    return "; ".join(lines)


def print_stages(scenario: Scenario) -> None:
    """Each budget stage of ``scenario`` timed alone, one after the other (module docstring):
    its graph derived and compiled, its reference solve, its prediction; and the totals."""
    drive = drive_of(None if scenario.robot is None else scenario.robot.robot)
    totals = [0.0, 0.0, 0.0]
    for name, stage in budget_stages(scenario):
        structure = GraphStructure.of(reference_options(stage), drive)
        robot_model.cache_clear()
        start = time.perf_counter()
        model = robot_model(structure)
        derived = time.perf_counter()
        clear_caches()
        run = budget._reference_run(stage)
        solved = time.perf_counter()
        if name != "reference solver":
            budget._predicted_final_position(stage, budget._model_of(stage))
        seconds = (derived - start, solved - derived, time.perf_counter() - solved)
        totals = [a + b for a, b in zip(totals, seconds, strict=True)]
        lines = model.rhs.source.count("\n")
        print(f"   {name:24s} derive {seconds[0] * 1e3:6.1f} ms, solve {seconds[1] * 1e3:6.1f} ms "
              f"({run.info.get('nfev')} evaluations of {lines} lines), "
              f"predict {seconds[2] * 1e3:5.1f} ms")  # fmt: skip
    derive, solve, predict = totals
    print(f"   in all: derive {derive:.2f} s, solve {solve:.2f} s, predict {predict:.2f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--only", choices=sorted(COMMANDS))
    parser.add_argument("--stages", action="store_true",
                        help="time each budget stage alone instead (module docstring)")
    args = parser.parse_args()
    process_settings()
    for name in [args.only] if args.only else sorted(COMMANDS):
        scenario, refused = robot_scenario(name)
        paper = paper_scenario(scenario)
        if args.stages:
            for which, each in ((name, scenario), ("the paper's robot", paper)):
                print(f"== {which}: {len(budget_stages(each))} stages")
                print_stages(each)
            continue
        robot_s, paper_s, robot_runs_s, paper_runs_s = [], [], [], []
        robot_cpu: list[float] = []
        paper_cpu: list[float] = []
        item = None
        for _ in range(args.rounds):
            item, seconds, cpu = _timed_suite(scenario)
            robot_s.append(seconds)
            robot_cpu.append(cpu)
            _, seconds, cpu = _timed_suite(paper)
            paper_s.append(seconds)
            paper_cpu.append(cpu)
            robot_runs_s.append(_timed_suite(scenario, budgets=False)[1])
            paper_runs_s.append(_timed_suite(paper, budgets=False)[1])
        print(f"== {name} ({scenario.command_unit}): {scenario.budget} budget")
        if refused:
            print(f"   check refused: {refused}")
        print(f"   steady: {_steady(item, scenario)}")
        budget = item.budget  # type: ignore[union-attr]
        steps = ", ".join(f"{s.name} {s.modelled_m * 1e3:.4g} mm" for s in budget.steps)
        print(f"   divergence {math.hypot(*budget.divergence_m) * 1e3:.4g} mm; steps: {steps}")
        print(f"   residual {budget.residual_m * 1e6:.3g} um, uncertainty "
              f"{budget.uncertainty_m * 1e6:.3g} um, closed {budget.closed}"
              + (f" (open: {budget.largest_open_cause})" if not budget.closed else ""))
        robot_median, paper_median = statistics.median(robot_s), statistics.median(paper_s)
        print(f"   run_suite: robot {robot_median:.2f} s, paper's robot {paper_median:.2f} s, "
              f"ratio {robot_median / paper_median:.3f} (target <= 1.2; rounds "
              f"{', '.join(f'{a:.2f}/{b:.2f}' for a, b in zip(robot_s, paper_s, strict=True))}; "
              f"budget stages {len(budget_stages(scenario))} and {len(budget_stages(paper))})")
        robot_cpu_s, paper_cpu_s = statistics.median(robot_cpu), statistics.median(paper_cpu)
        print(f"   CPU time (this process and its forks): robot {robot_cpu_s:.2f} s, paper's "
              f"robot {paper_cpu_s:.2f} s, ratio {robot_cpu_s / paper_cpu_s:.3f}")
        robot_runs, paper_runs = statistics.median(robot_runs_s), statistics.median(paper_runs_s)
        print(f"   without the budget (the two simulators and their uncertainties): robot "
              f"{robot_runs:.2f} s, paper's robot {paper_runs:.2f} s, ratio "
              f"{robot_runs / paper_runs:.3f}")
        runs = item.runs  # type: ignore[union-attr]
        print(f"   reference right-hand sides {runs[REFERENCE].trajectory.info.get('nfev')}, "
              f"the twin at dt {runs[TWIN].trajectory.info.get('wall_time_s', 0.0):.3f} s")


if __name__ == "__main__":
    main()
