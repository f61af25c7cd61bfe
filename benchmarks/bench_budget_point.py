"""Where a budgeted sweep point's time goes: each run its error budget needs, timed alone.

A sweep point with ``uncertainty = true`` and ``budget = true`` runs the reference as
configured and at the budget's tolerances, the reference once per budget stage
(``compare.analysis.budget.budget_stages``: up to seven, the cone law's two among them), and
MuJoCo at dt, dt/2, dt/4 solved to round-off (dt/8 as well where a wheel leaves the floor, and
finer while the estimate is uncertain: ``ddxval.mjcf.simulator``). This times each of those
runs one after the other on one core, for a 10 s point inside the friction cone and two where
the wheels slide, and three on the pyramidal cone (inside it, with edges going slack along the
turn, and a skid), then the point as the suite runs it (``run_suite``: both simulators on
threads side by side), and prints the shares. Issue 14's target: a budgeted 10 s point in at
most 1 s of wall time.

    python benchmarks/bench_budget_point.py [--duration 10] [--only pyramid]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from collections.abc import Callable

from ddxval.compare.analysis.budget import budget_stages, clear_caches
from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import REFERENCE, TWIN, registered
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import simulate
from ddxval.mjcf.simulator import SIMULATOR as MUJOCO
from ddxval.reference.simulator import simulate_reference
from ddxval.scenario import Scenario
from ddxval.voltage import Constant

CASES = {
    "inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6, "elliptic"),
    "skid (-15/7.5 V, mu 0.1)": (-15.0, 7.5, 0.1, "elliptic"),
    "spin (-15/15 V, mu 0.05)": (-15.0, 15.0, 0.05, "elliptic"),
    "pyramid inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6, "pyramidal"),
    "pyramid, edges slack (10/15 V, mu 0.25)": (10.0, 15.0, 0.25, "pyramidal"),
    "pyramid skid (-10/15 V, mu 0.1)": (-10.0, 15.0, 0.1, "pyramidal"),
}


def _timed(call: Callable[[], object]) -> tuple[object, float]:
    start = time.perf_counter()
    value = call()
    return value, time.perf_counter() - start


def _point(left_V: float, right_V: float, mu: float, cone: str, duration_s: float) -> Scenario:
    base = builtin_scenario("coulomb_10_15")
    return dataclasses.replace(
        base, name="bench", duration_s=duration_s, budget="report",
        left_voltage=Constant(left_V), right_voltage=Constant(right_V),
        parameters=base.parameters.replace(friction_coefficient=mu),
    ).with_options("mujoco", MujocoOptions(cone=cone))  # fmt: skip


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
        _, seconds[f"reference stage: {name}"] = _timed(lambda s=stage: simulate_reference(s))
    return seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="s simulated per point")
    parser.add_argument("--only", default="", help="only the cases whose label holds this")
    args = parser.parse_args()
    process_settings()  # as the ddxval command runs: BLAS on one thread, MuJoCo quiet
    simulators = [registered()[REFERENCE], registered()[TWIN]]
    for label, (left, right, mu, cone) in CASES.items():
        if args.only and args.only not in label:
            continue
        scenario = _point(left, right, mu, cone, args.duration)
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
