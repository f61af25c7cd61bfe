"""Study: how MuJoCo's final position converges as dt -> 0 where the wheels chatter on and off
the floor, and what each extrapolation would claim there.

For each case the twin runs at dt / 2^j, j = 0 .. --finest (every step solved to round-off, as
the convergence levels are: ``mjcf.simulator.refined``). Printed per case:

- each level's final centre-of-mass position and its move from the level before (µm), and the
  observed order of each successive triple;
- the estimate the twin uses (``richardson``: orders 1 and 2 cancelled over the finest three
  levels, ``RICHARDSON_WEIGHTS``) and a first-order one (2 y(h/2) - y(h) over the finest two),
  each with its drift from the same estimate one level coarser (the twin's uncertainty measure),
  as the finest level goes from dt/8 down;
- both estimates' distance from the finest first-order estimate, the best proxy of the limit.

A case's estimate is honest at a level if its drift bounds its distance from the proxy. This is
a study, not a test: it informs whether a cheaper estimate could replace levels to dt/64.

    python benchmarks/study_chatter.py [--finest 7]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np

from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.mjcf.simulate import simulate_batch
from ddxval.mjcf.simulator import RICHARDSON_WEIGHTS, refined
from ddxval.scenario import Scenario
from ddxval.voltage import Constant


def study_case(left_V: float, right_V: float, mu: float, duration_s: float) -> Scenario:
    """coulomb_10_15 with constant voltages, mu and a duration of the study's choosing."""
    base = builtin_scenario("coulomb_10_15")
    return dataclasses.replace(
        base, name="study", duration_s=duration_s,
        left_voltage=Constant(left_V), right_voltage=Constant(right_V),
        parameters=base.parameters.replace(friction_coefficient=mu),
    )  # fmt: skip


CASES = {
    "hard skid -15/7.5 V, mu 0.1, 10 s": study_case(-15.0, 7.5, 0.1, 10.0),
    "skid -10/15 V, mu 0.1, 4 s (skid_low_mu)": builtin_scenario("skid_low_mu"),
    "spin -14/15 V, mu 0.1, 4 s (spin_low_mu)": builtin_scenario("spin_low_mu"),
    "low_friction_step (15 s)": builtin_scenario("low_friction_step"),
}


def _second_order(p: np.ndarray) -> np.ndarray:
    """The twin's estimate over the finest three of ``p``'s rows (coarse to fine)."""
    return np.tensordot(RICHARDSON_WEIGHTS, p[-3:], axes=1)


def _first_order(p: np.ndarray) -> np.ndarray:
    return 2.0 * p[-1] - p[-2]


def _study(name: str, scenario: Scenario, finest: int) -> None:
    factors = [2**j for j in range(finest + 1)]
    start = time.perf_counter()
    runs = simulate_batch([refined(scenario, f) for f in factors])
    p = np.array([run.final_position_m for run in runs])  # type: ignore[union-attr]
    print(f"\n{name}: {len(factors)} levels in {time.perf_counter() - start:.1f} s")
    moves = np.linalg.norm(np.diff(p, axis=0), axis=1)
    for j, f in enumerate(factors):
        move = f"{moves[j - 1] * 1e6:10.2f} µm" if j else " " * 13
        order = (f"  order {np.log2(moves[j - 2] / moves[j - 1]):6.2f}"
                 if j >= 2 and moves[j - 1] > 0 else "")  # fmt: skip
        print(f"  dt/{f:<4d} x {p[j, 0]: .9f} y {p[j, 1]: .9f} moved {move}{order}")
    proxy = _first_order(p)
    print("  finest   second order: estimate - proxy, drift"
          "     first order: estimate - proxy, drift")
    for j in range(3, len(factors)):
        second, second_before = _second_order(p[: j + 1]), _second_order(p[:j])
        first, first_before = _first_order(p[: j + 1]), _first_order(p[:j])
        print(f"  dt/{factors[j]:<4d}       {np.linalg.norm(second - proxy) * 1e6:9.2f} µm "
              f"{np.linalg.norm(second - second_before) * 1e6:9.2f} µm          "
              f"{np.linalg.norm(first - proxy) * 1e6:9.2f} µm "
              f"{np.linalg.norm(first - first_before) * 1e6:9.2f} µm")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--finest", type=int, default=7, help="finest level dt / 2^finest")
    args = parser.parse_args()
    process_settings()
    for name, scenario in CASES.items():
        _study(name, scenario, args.finest)


if __name__ == "__main__":
    main()
