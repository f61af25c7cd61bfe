"""Cost of the reference's cone law (``reference.cone``) against the graph's soft law, of the
friction cone built in the graph (``reference.cone_field``) against the cone law, and of the
cone law's modes taken from the graph with the normal dynamics (``GraphConeModel``) against
its plain floats (``ConeModel``).

A budgeted sweep point re-simulates the reference once per budget step; the cone law adds two
(``friction cone``, ``normal dynamics``). This times one 10 s scenario per case at the budget's
tolerances (``compare.budget.BUDGET_RTOL``): the graph's soft law (three effects), the cone law
with the height held (four) and the graph's cone field (the same equations, the height held),
the cone law (all five) and the same modes from the graph, and prints the wall time,
right-hand sides and the ratios. The
runs alternate, each law's median of ``--repeat``: the machine is shared, so the ratio (under
the same load for both) says more than the seconds.

    python benchmarks/bench_cone.py [--method LSODA] [--repeat 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Callable

from bgmodel import simulate
from ddxval.compare.analysis.budget import BUDGET_ATOL, BUDGET_RTOL
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.reference.cone import ConeLaw, run_cone_law
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot import GraphStructure, parameter_values, robot_model
from ddxval.reference.simulator import simulate_reference
from ddxval.scenario import Scenario
from ddxval.voltage import Constant

CASES = {
    "inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6),
    "skid (-10/15 V, mu 0.1)": (-10.0, 15.0, 0.1),
    "spin (-15/15 V, mu 0.1)": (-15.0, 15.0, 0.1),
}
CONE_FIELD = GraphStructure("soft", SOFT_EFFECTS[:3], cone_field=True)


def _options(effects: tuple[str, ...], method: str) -> ReferenceOptions:
    return ReferenceOptions(contact_law="soft", soft_effects=effects, method=method,  # type: ignore[arg-type]
                            rtol=BUDGET_RTOL, atol=BUDGET_ATOL)  # fmt: skip


def _reference(scenario: Scenario, options: ReferenceOptions) -> Callable[[], int]:
    run = scenario.with_options("reference", options)
    return lambda: simulate_reference(run).info["nfev"]


def _cone_field(scenario: Scenario, options: ReferenceOptions) -> Callable[[], int]:
    """The graph's cone field, run as ``simulate_reference`` runs the graph's laws."""
    model = robot_model(CONE_FIELD)
    values = parameter_values(scenario.parameters, options)
    inputs = {"left.U": scenario.left_voltage, "right.U": scenario.right_voltage}
    return lambda: simulate(model, (0.0, scenario.duration_s), parameters=values, inputs=inputs,
                            t_eval=scenario.sample_times_s, method=options.method,
                            rtol=options.rtol, atol=options.atol).nfev  # fmt: skip


def _cone_law_in_graph(scenario: Scenario, options: ReferenceOptions) -> Callable[[], int]:
    """The cone law with every mode's right-hand side from the graph, run as
    ``simulate_reference`` runs the cone law."""
    law = ConeLaw(scenario.parameters, options.soft, True, options.bounce_speed_m_s, in_graph=True)
    return lambda: run_cone_law(law, scenario.left_voltage, scenario.right_voltage,
                                scenario.sample_times_s, [], options.method, options.rtol,
                                options.atol).nfev  # fmt: skip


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
        runs = {
            "graph soft law": _reference(scenario, _options(SOFT_EFFECTS[:3], args.method)),
            "cone law, held": _reference(scenario, _options(SOFT_EFFECTS[:4], args.method)),
            "cone field, held": _cone_field(scenario, _options(SOFT_EFFECTS[:4], args.method)),
            "cone law": _reference(scenario, _options(SOFT_EFFECTS, args.method)),
            "cone law, graph": _cone_law_in_graph(scenario, _options(SOFT_EFFECTS, args.method)),
        }
        walls: dict[str, list[float]] = {law: [] for law in runs}
        nfev: dict[str, int] = {}
        for _ in range(args.repeat):
            for law, run in runs.items():
                start = time.perf_counter()
                nfev[law] = run()
                walls[law].append(time.perf_counter() - start)
        timings = {law: statistics.median(w) for law, w in walls.items()}
        for law in runs:
            print(f"{label:36s} {law:17s} median {timings[law]:6.2f} s  nfev {nfev[law]}",
                  flush=True)  # fmt: skip
        ratios = {"cone law / graph soft law": ("cone law", "graph soft law"),
                  "cone field / cone law, held": ("cone field, held", "cone law, held"),
                  "cone law, graph / cone law": ("cone law, graph", "cone law")}  # fmt: skip
        print(f"{label:36s} " + "; ".join(f"{name}: {timings[a] / timings[b]:.2f}"
                                          for name, (a, b) in ratios.items()))  # fmt: skip

if __name__ == "__main__":
    main()
