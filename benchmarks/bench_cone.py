"""Cost of the reference's cone law (``reference.cone``) against the graph's soft law.

A budgeted sweep point re-simulates the reference once per budget step; the cone law adds two
(``friction cone``, ``normal dynamics``). This times one 10 s scenario per case at the budget's
tolerances (``compare.budget.BUDGET_RTOL``), the graph's soft law (three effects) and the cone
law (all five), and prints the wall time, right-hand sides and their ratio. One run: the
machine is shared, so the ratio (same load for both) says more than the seconds.

    python benchmarks/bench_cone.py [--method LSODA] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

from ddxval.compare.analysis.budget import BUDGET_ATOL, BUDGET_RTOL
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.simulator import simulate_reference
from ddxval.voltage import Constant

CASES = {
    "inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6),
    "skid (-10/15 V, mu 0.1)": (-10.0, 15.0, 0.1),
    "spin (-15/15 V, mu 0.1)": (-15.0, 15.0, 0.1),
}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--method", default="LSODA")
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    base = builtin_scenario("low_friction_step")
    for label, (left, right, mu) in CASES.items():
        scenario = dataclasses.replace(
            base, name="bench", duration_s=10.0,
            parameters=base.parameters.replace(friction_coefficient=mu),
            left_voltage=Constant(left), right_voltage=Constant(right),
        )  # fmt: skip
        timings = {}
        for law, effects in (("graph soft law", SOFT_EFFECTS[:3]), ("cone law", SOFT_EFFECTS)):
            options = ReferenceOptions(
                contact_law="soft", soft_effects=effects, method=args.method,
                rtol=BUDGET_RTOL, atol=BUDGET_ATOL,
            )  # fmt: skip
            run = scenario.with_options("reference", options)
            walls = []
            for _ in range(args.repeat):
                start = time.perf_counter()
                trajectory = simulate_reference(run)
                walls.append(time.perf_counter() - start)
            timings[law] = statistics.median(walls)
            print(f"{label:36s} {law:15s} median {timings[law]:6.2f} s  "
                  f"nfev {trajectory.info['nfev']}", flush=True)  # fmt: skip
        ratio = timings["cone law"] / timings["graph soft law"]
        print(f"{label:36s} cone / graph: {ratio:.2f}")


if __name__ == "__main__":
    main()
