"""Time the whole built-in comparison suite, stage by stage: every simulator with its converged
estimates, metrics and error budgets (the run stage), the bundle, the checks, the Rerun
recording, the findings and the report; the viewer screenshot is left out.

    python benchmarks/bench_suite.py [--repeat 3] [--no-budget]

Prints each stage's median over the repeats, measured in one run. Targets: the whole suite under
15 s on a 2-core machine without budgets, and the budgets adding under 30 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import statistics
import tempfile
import time
from pathlib import Path

from ddxval.compare.analysis.budget import clear_caches
from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import builtin_scenarios
from ddxval.compare.outputs.findings import findings
from ddxval.compare.outputs.report import write_report
from ddxval.compare.outputs.rerun_log import write_recording
from ddxval.compare.pipeline.bundle import write_bundle
from ddxval.compare.pipeline.checks import check
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.pipeline.tolerances import BUILTIN_TOLERANCES, load_tolerances
from ddxval.mjcf.simulate import prepare
from ddxval.reference.robot import robot_model


def one_run(out: Path, budgets: bool) -> dict[str, float]:
    clear_caches()  # every repeat pays for its budget runs
    prepare.cache_clear()
    robot_model.cache_clear()
    times: dict[str, float] = {}
    start = time.perf_counter()
    scenarios = builtin_scenarios()
    tolerances = load_tolerances(BUILTIN_TOLERANCES, {s.name for s in scenarios})
    result = run_suite(scenarios, budgets=budgets)
    times["simulate, metrics, budgets"] = time.perf_counter() - start
    stages = (
        ("bundle", lambda r: write_bundle(r, out / "bundle")),
        ("checks", lambda r: dataclasses.replace(r, checks=check(r, [tolerances]))),
        ("recording", lambda r: write_recording(r, out / "suite.rrd")),
        ("report", lambda r: write_report(r, out / "report", findings=findings(r))),
    )
    for name, stage in stages:
        mark = time.perf_counter()
        value = stage(result)
        if name == "checks":
            result = value
        times[name] = time.perf_counter() - mark
    times["total"] = time.perf_counter() - start
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-budget", action="store_true", help="time the suite without budgets")
    args = parser.parse_args()
    process_settings()  # as the ddxval command runs: BLAS on one thread, MuJoCo quiet
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            runs.append(one_run(Path(tmp), budgets=not args.no_budget))
    budgets = "without" if args.no_budget else "with"
    print(f"built-in suite ({len(builtin_scenarios())} scenarios, {budgets} budgets), "
          f"{os.cpu_count()} cores, median of {args.repeat}:")  # fmt: skip
    for stage in runs[0]:
        print(f"  {stage:28s} {statistics.median(r[stage] for r in runs):6.2f} s")


if __name__ == "__main__":
    main()
