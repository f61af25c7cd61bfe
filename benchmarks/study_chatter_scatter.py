"""Study: how much MuJoCo's final position scatters where its wheels chatter, level by level, and
what that scatter does to the twin's dt -> 0 estimate and to any cheaper one.

Where a sliding wheel chatters on and off the floor, each of MuJoCo's steps decides contact or
none; a change of the scenario that is nothing physically (here the left motor's voltage moved by
k x --step-V, 1 uV by default: 7e-8 of it) flips some of those decisions and moves the final
position by far more than its smooth effect. For each case the twin runs every level dt / 2^j,
j = 0 .. --finest, for --replicas such voltages (each level solved exactly, as the convergence
levels are: ``mjcf.simulator.refined``), and prints per level:

- the scatter: the standard deviation of the final centre-of-mass position over the replicas;
- the twin's estimate over the finest three levels so far (``RICHARDSON_WEIGHTS``), the scatter
  of that estimate over the replicas, and the uncertainty the twin reports for it
  (``refined_estimate``: the size of its second-order term or its drift from the coarser triple),
  for the unperturbed run;
- a first-order estimate over the finest two (2 y(h/2) - y(h)) and its scatter.

An estimate is honest if its reported uncertainty is at least its scatter; a cheaper one would
have to stop at a coarser level with its scatter below the 100 um the twin refines towards.

    python benchmarks/study_chatter_scatter.py [--finest 6] [--replicas 4] [--step-V 1e-6]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from study_chatter import study_case  # the sibling study's cases (this folder is on the path)

from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.mjcf.simulate import simulate_batch
from ddxval.mjcf.simulator import RICHARDSON_WEIGHTS, refined, refined_estimate
from ddxval.scenario import Scenario
from ddxval.voltage import Constant

CASES = {
    "hard skid -15/7.5 V, mu 0.1, 10 s": study_case(-15.0, 7.5, 0.1, 10.0),
    "skid_low_mu (-10/15 V, mu 0.1, 4 s)": builtin_scenario("skid_low_mu"),
    "pyramidal_skid_low_mu (the same on the pyramid, at 0.25 ms)": builtin_scenario(
        "pyramidal_skid_low_mu"),
}


def _replica(scenario: Scenario, offset_V: float) -> Scenario:
    left = scenario.left_voltage
    assert isinstance(left, Constant)
    return dataclasses.replace(scenario, left_voltage=Constant(left.voltage_V + offset_V))


def _scatter(positions: np.ndarray) -> float:
    """The standard deviation of final positions (replicas, 2), as a length."""
    return float(np.linalg.norm(positions.std(axis=0, ddof=1)))


def _study(name: str, scenario: Scenario, finest: int, replicas: int, step_V: float) -> None:
    factors = [2**j for j in range(finest + 1)]
    start = time.perf_counter()
    members = [_replica(scenario, k * step_V) for k in range(replicas)]
    runs = simulate_batch([refined(member, f) for f in factors for member in members])
    p = np.array([run.final_position_m for run in runs]).reshape(len(factors), replicas, 2)
    print(f"\n{name}: {len(factors)} levels x {replicas} replicas in "
          f"{time.perf_counter() - start:.1f} s")  # fmt: skip
    print("  level    scatter   | 2nd order: scatter  reported (replica 0) "
          "| 1st order: scatter")
    for j, f in enumerate(factors):
        line = f"  dt/{f:<4d} {_scatter(p[j]) * 1e6:8.2f} µm"
        if j >= 2:
            second = np.tensordot(RICHARDSON_WEIGHTS, p[j - 2 : j + 1], axes=1)
            levels = [runs[i * replicas] for i in range(j + 1)]
            reported = refined_estimate(levels, levels[0]).uncertainty_m  # type: ignore[arg-type]
            line += f" | {_scatter(second) * 1e6:9.2f} µm {reported * 1e6:9.2f} µm         "
        else:
            line += " |" + " " * 40
        if j >= 1:
            line += f"| {_scatter(2.0 * p[j] - p[j - 1]) * 1e6:9.2f} µm"
        print(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--finest", type=int, default=6, help="finest level dt / 2^finest")
    parser.add_argument("--replicas", type=int, default=4, help="voltages per level")
    parser.add_argument("--step-V", type=float, default=1e-6, help="voltage step between them")
    args = parser.parse_args()
    process_settings()
    for name, scenario in CASES.items():
        _study(name, scenario, args.finest, args.replicas, args.step_V)


if __name__ == "__main__":
    main()
