"""Where a budgeted sweep point's time goes: each run its error budget needs, timed alone.

A sweep point with ``uncertainty = true`` and ``budget = true`` runs the reference as
configured and at the budget's tolerances, the reference once per budget stage
(``compare.analysis.budget.budget_stages``: up to seven, the cone law's two among them), and
MuJoCo at dt, dt/2, dt/4 solved to round-off (dt/8 as well where a wheel leaves the floor, and
finer while the estimate is uncertain: ``ddxval.mjcf.simulator``). This times each of those
runs one after the other on one core, for a 10 s point inside the friction cone and two where
the wheels slide, two on cylinder wheels (inside the cone, and turning with their scrub's points
on it), two on a twin of condim 6 (MuJoCo's torsional and rolling friction at its defaults: the
budget's torsional and rolling friction steps) on a slow turn inside the cone and on the 10/15 V
turn, where both rows reach the cone, one inside the cone on a twin with noslip, three on the
pyramidal cone (inside it, with edges going slack along the turn, and a skid), then the point as
the suite runs it (``run_suite``: both simulators on threads side by side), and prints the
shares. The target: a budgeted 10 s point in at most 1 s of wall time inside the cone, 3 s
outside it.

    python benchmarks/bench_budget_point.py [--duration 10] [--only pyramid]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable

from ddxval.compare.analysis.budget import (
    ROTATIONAL_STEPS,
    SHAPE_STEPS,
    budget_stages,
    clear_caches,
    shape_stage_as_run,
)
from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import REFERENCE, TWIN, registered
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import simulate
from ddxval.mjcf.simulator import SIMULATOR as MUJOCO
from ddxval.reference.options import CONE_EFFECTS
from ddxval.reference.robot import uses_cone_law
from ddxval.reference.simulator import reference_options, simulate_reference
from ddxval.scenario import Scenario
from ddxval.voltage import Constant

CASES = {
    "inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6, {}),
    "skid (-15/7.5 V, mu 0.1)": (-15.0, 7.5, 0.1, {}),
    "spin (-15/15 V, mu 0.05)": (-15.0, 15.0, 0.05, {}),
    "cylinder wheels inside the cone (10/10.5 V, mu 0.6)": (10.0, 10.5, 0.6,
                                                            {"wheel_geometry": "cylinder"}),
    "cylinder wheels' scrub on the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6,
                                                             {"wheel_geometry": "cylinder"}),
    "condim 6 inside the cone (8/8.5 V, mu 0.6)": (8.0, 8.5, 0.6, {"condim": 6}),
    "condim 6 on the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6, {"condim": 6}),
    "noslip inside the cone (10/15 V, mu 0.6, 10 sweeps)": (10.0, 15.0, 0.6,
                                                            {"noslip_iterations": 10}),
    "pyramid inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6, {"cone": "pyramidal"}),
    "pyramid, edges slack (10/15 V, mu 0.25)": (10.0, 15.0, 0.25, {"cone": "pyramidal"}),
    "pyramid skid (-10/15 V, mu 0.1)": (-10.0, 15.0, 0.1, {"cone": "pyramidal"}),
}
"""label -> (U1 V, U2 V, mu, the twin's settings beside its defaults; noslip's exact levels
sweep it to round-off, and its budget runs the twin once more at dt with only its noslip
converged)."""


def _timed(call: Callable[[], object]) -> tuple[object, float]:
    start = time.perf_counter()
    value = call()
    return value, time.perf_counter() - start


def _point(left_V: float, right_V: float, mu: float, settings: dict[str, object],
           duration_s: float) -> Scenario:  # fmt: skip
    base = builtin_scenario("coulomb_10_15")
    return dataclasses.replace(
        base, name="bench", duration_s=duration_s, budget="report",
        left_voltage=Constant(left_V), right_voltage=Constant(right_V),
        parameters=base.parameters.replace(friction_coefficient=mu),
    ).with_options(MUJOCO.name, MujocoOptions(**settings))  # type: ignore[arg-type]


def _parts(scenario: Scenario) -> dict[str, float]:
    """Seconds of each run a budget needs, one after the other."""
    seconds: dict[str, float] = {}
    twin, seconds["mujoco at dt"] = _timed(lambda: simulate(scenario))
    estimate, seconds["mujoco estimate (levels)"] = _timed(
        lambda: MUJOCO.convergence([scenario], [twin])[0]  # type: ignore[list-item]
    )
    seconds["  levels: " + estimate.info["timesteps_s"]] = 0.0  # type: ignore[attr-defined]
    _, seconds["reference as configured"] = _timed(lambda: simulate_reference(scenario))
    for name, stage in budget_stages(scenario):
        if name in SHAPE_STEPS:
            clear_caches()  # its linear run, and where a point reaches the cone its cone law's
            _, seconds[f"reference stage: {name}"] = _timed(
                lambda s=stage: simulate_reference(shape_stage_as_run(s)))  # fmt: skip
            if uses_cone_law(reference_options(shape_stage_as_run(stage))):
                seconds[f"  {name}: its points reach the cone, the cone law ran"] = 0.0
            continue
        _, seconds[f"reference stage: {name}"] = _timed(lambda s=stage: simulate_reference(s))
        if name in ROTATIONAL_STEPS:  # inside the cone the budget takes its linear law's run
            options = reference_options(stage)
            linear = stage.with_options(REFERENCE, dataclasses.replace(options, soft_effects=tuple(
                e for e in options.soft_effects if e not in CONE_EFFECTS)))  # fmt: skip
            run = _timed(lambda s=linear: simulate_reference(s))
            seconds[f"  {name}: its linear law instead"] = run[1]
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="s simulated per point")
    parser.add_argument("--only", default="", help="only the cases whose label holds this")
    args = parser.parse_args()
    process_settings()  # as the ddxval command runs: BLAS on one thread, MuJoCo quiet
    simulators = [registered()[REFERENCE], registered()[TWIN]]
    for label, (left, right, mu, settings) in CASES.items():
        if args.only and args.only not in label:
            continue
        scenario = _point(left, right, mu, settings, args.duration)
        parts = _parts(scenario)
        clear_caches()
        result, wall = _timed(lambda s=scenario: run_suite([s], simulators=simulators))
        budget = result.scenarios[0].budget  # type: ignore[attr-defined]
        total = sum(parts.values())
        print(f"{label}, {args.duration:g} s: point {wall:.2f} s wall (target 1 s), runs "
              f"{total:.2f} s one after the other; budget "
              f"{'closed' if budget.closed else 'open'}")  # fmt: skip
        for name, seconds in parts.items():
            share = f"{seconds:7.2f} s {100 * seconds / total:5.1f}%" if seconds else ""
            print(f"  {name:44s}{share}")


if __name__ == "__main__":
    main()
