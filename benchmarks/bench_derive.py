"""Speed of the engine's symbolic work for the free chassis' error budgets.

    python benchmarks/bench_derive.py [--repeat 5] [--baseline DIR] [--profile FILE]
                                      [--sources FILE]

The budgets of ``free_two_casters_10_15`` and ``free_one_caster_10_15`` (the built-in suite)
build a new bond graph for most of their stages; each is derived (causality, state equations),
compiled and, on its first solve, differentiated (the analytic Jacobian; the reference solves
without the engine's storage switching, so no other storage choice is derived). That symbolic
work, not the numerical solve, was most of those budgets' cost.

Each round starts a fresh process (nothing derived is cached from a round before) that, for
every stage of those budgets in order, times ``robot_model`` of its model (graph, equations,
compiled right-hand side: once per distinct ``reference.robot.GraphStructure``, as in the suite)
and a 20 ms solve of the stage (the Jacobian and the watches, compiled on a model's first
solve, and a few steps). Prints each stage's median and the median of the
total; with ``--baseline DIR`` (another source tree with its own ``.venv``, e.g. an older
commit unpacked with ``git archive``), also that tree's, in alternating rounds (the same load
for both on this shared machine). ``--profile FILE`` writes
one round's cProfile statistics instead (``python -m pstats FILE``). ``--sources FILE`` writes,
instead of times, every source the round's code generation produced (a JSON list, in order):
a faster engine must generate the same code, or (where it compiles less) a subset of it, e.g.
against ``other/.venv/bin/python benchmarks/bench_derive.py --sources theirs.json`` for
another tree's.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

SCENARIOS = ("free_two_casters_10_15", "free_one_caster_10_15")
SOLVE_S = 0.02
"""Simulated time of each stage's solve: enough for the first solve's compilation, a few
steps of numerics."""


def one_round() -> dict[str, float]:
    """Each budget stage's seconds (its model derived and compiled if new, and a short solve),
    in the order the budgets meet them."""
    from ddxval.compare.analysis.budget import budget_stages
    from ddxval.compare.inputs.scenario_file import builtin_scenario
    from ddxval.reference.robot import GraphStructure, robot_model
    from ddxval.reference.simulator import reference_options, simulate_reference

    times: dict[str, float] = {}
    for name in SCENARIOS:
        for step, stage in budget_stages(builtin_scenario(name)):
            structure = GraphStructure.of(reference_options(stage))
            start = time.perf_counter()
            robot_model(structure)
            simulate_reference(replace(stage, duration_s=SOLVE_S, sample_period_s=SOLVE_S))
            times[f"{name}: {step}"] = time.perf_counter() - start
    return times


def generated_sources() -> list[str]:
    """One round's generated sources (``bgmodel.codegen``), in the order made."""
    from bgmodel import codegen

    sources: list[str] = []
    run = codegen._Generator.run

    def recorded(self: codegen._Generator, outputs: list) -> codegen.Compiled:
        compiled = run(self, outputs)
        sources.append(compiled.source)
        return compiled

    codegen._Generator.run = recorded  # type: ignore[method-assign]
    one_round()
    return sources


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--profile", help="write one round's cProfile statistics to this file")
    parser.add_argument("--sources", help="write one round's generated code to this file")
    parser.add_argument("--baseline", type=Path, help="another ddxval source tree with a .venv")
    parser.add_argument("--round", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.sources:
        Path(args.sources).write_text(json.dumps(generated_sources()))
        return
    if args.round:
        print(json.dumps(one_round()))
        return
    if args.profile:
        cProfile.runctx("one_round()", globals(), {}, args.profile)
        return
    pythons = {"this": sys.executable}
    if args.baseline is not None:
        pythons = {"baseline": str(args.baseline.resolve() / ".venv" / "bin" / "python"),
                   "this": sys.executable}  # fmt: skip
    rounds: dict[str, list[dict[str, float]]] = {label: [] for label in pythons}
    for index in range(args.repeat):
        order = list(pythons) if index % 2 == 0 else list(reversed(pythons))
        for label in order:
            output = subprocess.run([pythons[label], __file__, "--round"], check=True,
                                    capture_output=True, text=True).stdout  # fmt: skip
            rounds[label].append(json.loads(output.splitlines()[-1]))
            spent = sum(rounds[label][-1].values())
            print(f"round {index + 1} {label}: {spent:.2f} s", file=sys.stderr, flush=True)
    print(
        f"free chassis budget stages, {os.cpu_count()} cores, median of {args.repeat} fresh "
        "processes" + (", interleaved with the baseline" if args.baseline else "") + " (s):"
    )
    print(f"  {'stage':60s}" + "".join(f"{label:>10s}" for label in pythons))
    medians = {label: {stage: statistics.median(r[stage] for r in runs) for stage in runs[0]}
               for label, runs in rounds.items()}  # fmt: skip
    medians_total = {label: statistics.median(sum(r.values()) for r in runs)
                     for label, runs in rounds.items()}  # fmt: skip
    for stage in rounds["this"][0]:
        print(f"  {stage:60s}" + "".join(f"{medians[label][stage]:10.2f}" for label in pythons))
    print(f"  {'total':60s}" + "".join(f"{medians_total[label]:10.2f}" for label in pythons))


if __name__ == "__main__":
    main()
