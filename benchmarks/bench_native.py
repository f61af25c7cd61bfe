"""The reference's right-hand sides in Python and as machine code (``bgmodel.native``).

For each budget stage of a test robot's 10 s turn (``bench_robot.robot_scenario``; geared_spheres
by default, whose budget has the largest graphs), its graph's unbatched right-hand side: the
generated lines of its evaluate step, the time to translate it and compile it to machine code,
and the median time of one call in Python (the scalar flavour, its tuple turned into an array as
a solver gets it) and in machine code (states and inputs copied in, the outputs copied out), at
random states and parameters. The values are checked equal bit for bit on the way. Python's
garbage collector runs at ``process_settings``' thresholds, as in a run.

    python benchmarks/bench_native.py [--robot geared_spheres] [--calls 2000]
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit
from functools import partial

import numpy as np
from bench_robot import COMMANDS, robot_scenario

from bgmodel.codegen import Compiled
from bgmodel.native import native_function
from ddxval.compare.analysis.budget import budget_stages
from ddxval.compare.cli import process_settings
from ddxval.reference.actuators import drive_of
from ddxval.reference.robot import GraphStructure, robot_model
from ddxval.reference.simulator import reference_options


def per_call_us(call: object, calls: int) -> float:
    """Median of five timings of ``calls`` calls, µs per call."""
    times = timeit.repeat(call, number=calls, repeat=5)  # type: ignore[arg-type]
    return statistics.median(times) / calls * 1e6


def _python_call(scalar: Compiled, x: np.ndarray, prepared: tuple, u: list[float]) -> object:
    """One call of the scalar flavour, as ``bgmodel.simulate`` makes it."""
    return np.array(scalar.evaluate(0.3, x.tolist(), prepared, u), dtype=float)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(COMMANDS), default="geared_spheres")
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    process_settings()
    scenario, _ = robot_scenario(args.robot)
    drive = drive_of(scenario.robot.robot)  # type: ignore[union-attr]
    rng = np.random.default_rng(1)
    print(f"{'stage':24s} {'lines':>5s} {'compile':>9s} {'Python':>9s} {'machine':>9s}")
    for name, stage in budget_stages(scenario):
        model = robot_model(GraphStructure.of(reference_options(stage), drive))
        scalar = model.right_hand_side(False, "scalar")
        start = time.perf_counter()
        native = native_function(scalar)
        compile_ms = (time.perf_counter() - start) * 1e3
        assert native is not None
        prepared = scalar.prepare(list(rng.uniform(0.5, 2.0, len(model.parameter_names))))
        x = rng.normal(size=len(model.state_names))
        u = list(rng.normal(size=len(model.input_names)))
        machine = native.bind(prepared)
        python = np.array(scalar.evaluate(0.3, x.tolist(), prepared, u), dtype=float)
        assert np.array_equal(python, machine(0.3, x, u)[0]), name
        python_us = per_call_us(partial(_python_call, scalar, x, prepared, u), args.calls)
        machine_us = per_call_us(partial(machine, 0.3, x, u), args.calls)
        print(f"{name:24s} {scalar.evaluate_lines:5d} {compile_ms:6.1f} ms {python_us:6.1f} µs "
              f"{machine_us:6.2f} µs")  # fmt: skip


if __name__ == "__main__":
    main()
