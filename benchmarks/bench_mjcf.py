"""Speed of the MuJoCo twin against a bare ``mujoco.rollout`` call on the same models.

Usage: python benchmarks/bench_mjcf.py [--scenarios 1000] [--duration 20] [--nthread 2]

Prints steps per second of
- a bare ``mujoco.rollout`` call over the batch on rollout's own thread pool (what one would
  write by hand: nothing but MuJoCo stepping),
- ``simulate_batch`` over the same batch (planning, a rollout per scenario on a pool of threads,
  readout into Trajectory objects): above 100% where its threads share the cores out better,
- a bare single-thread rollout of one scenario and the ``simulate`` step loop on it,
and the wall time of ``simulate_batch`` over ``--scenarios`` scenarios of ``--duration`` s at
1 ms, cold (models built and settled inside the timing) and warm. Best of ``--repeat`` runs.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable

import mujoco
import numpy as np
from mujoco import rollout

from ddxval import PAPER_PARAMETERS, Scenario
from ddxval.mjcf.simulate import plan_scenario, prepare, simulate, simulate_batch
from ddxval.voltage import Constant, Sine, Step

FRICTIONS = (0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 1.0)


def scenarios(count: int, duration_s: float, seed: int = 0) -> list[Scenario]:
    """Constant, step and sine voltage pairs of -15..15 V on ten friction coefficients."""
    rng = np.random.default_rng(seed)
    out = []
    for index in range(count):
        a, b = rng.uniform(-15.0, 15.0, 2)
        kind = index % 3
        if kind == 0:
            left, right = Constant(a), Constant(b)
        elif kind == 1:
            left, right = Step(a, -a, duration_s / 2), Step(b, -b, duration_s / 2)
        else:
            left, right = Sine(a, 3.0, 0.5), Sine(a, 3.0, 0.5, phase_rad=np.pi)
        mu = FRICTIONS[index % len(FRICTIONS)]
        out.append(
            Scenario(
                name=f"bench{index}",
                duration_s=duration_s,
                left_voltage=left,
                right_voltage=right,
                parameters=PAPER_PARAMETERS.replace(friction_coefficient=mu),
            )
        )
    return out


def best_of(repeat: int, run: Callable[[], object]) -> float:
    """Shortest wall time of ``repeat`` calls, s."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return min(times)


def bare_rollout(batch: list[Scenario], nthread: int) -> tuple[Callable[[], object], int]:
    """A bare rollout call on the batch's models, initial states and controls; its step count."""
    plans = [plan_scenario(s) for s in batch]
    models = [p.model for p in plans]
    initial = np.stack([p.initial_state for p in plans])
    controls = np.stack([p.controls() for p in plans])
    data = [mujoco.MjData(models[0]) for _ in range(max(1, nthread))]
    pool = rollout.Rollout(nthread=nthread if nthread > 1 else 0)
    return (lambda: pool.rollout(models, data, initial, controls)), controls.shape[
        0
    ] * controls.shape[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", type=int, default=1000)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--nthread", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    batch = scenarios(4 * args.nthread, args.duration)
    run, steps = bare_rollout(batch, args.nthread)
    bare_s = best_of(args.repeat, run)
    batch_s = best_of(args.repeat, lambda: simulate_batch(batch, nthread=args.nthread))
    bare_rate, batch_rate = steps / bare_s, steps / batch_s
    print(f"batch of {len(batch)} x {args.duration:g} s, {args.nthread} threads:")
    print(f"  bare mujoco.rollout   {bare_rate:12,.0f} steps/s")
    print(f"  simulate_batch        {batch_rate:12,.0f} steps/s  ({batch_rate / bare_rate:.1%})")

    one = batch[:1]
    run, steps = bare_rollout(one, 0)
    bare_s = best_of(args.repeat, run)
    loop_s = best_of(args.repeat, lambda: simulate(one[0]))
    bare_rate, loop_rate = steps / bare_s, steps / loop_s
    print(f"one scenario of {args.duration:g} s, one thread:")
    print(f"  bare mujoco.rollout   {bare_rate:12,.0f} steps/s")
    print(f"  simulate (step loop)  {loop_rate:12,.0f} steps/s  ({loop_rate / bare_rate:.1%})")

    many = scenarios(args.scenarios, args.duration, seed=1)
    prepare.cache_clear()
    start = time.perf_counter()
    simulate_batch(many, nthread=args.nthread)
    cold_s = time.perf_counter() - start
    start = time.perf_counter()
    trajectories = simulate_batch(many, nthread=args.nthread)
    warm_s = time.perf_counter() - start
    total_steps = sum(int(t.info["steps"]) for t in trajectories)
    print(f"{args.scenarios} scenarios of {args.duration:g} s at 1 ms, {args.nthread} threads:")
    print(f"  cold {cold_s:7.1f} s   warm {warm_s:7.1f} s   ({total_steps / warm_s:,.0f} steps/s)")


if __name__ == "__main__":
    main()
