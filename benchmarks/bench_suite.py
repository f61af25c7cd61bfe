"""Time the whole built-in comparison suite: both simulators (with their uncertainty re-runs),
metrics, the Rerun recording and the report; the viewer screenshot is left out.

    python benchmarks/bench_suite.py [--repeat 3]

Prints each stage's median over the repeats, measured in one run; target: under 30 s in all on
a 2-core machine.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

from compare.cli import DEFAULT_TOLERANCES
from compare.report import write_report
from compare.rerun_log import write_recording
from compare.scenario_file import builtin_scenarios
from compare.suite import findings, run_suite
from compare.tolerances import load_tolerances


def one_run(out: Path) -> dict[str, float]:
    times: dict[str, float] = {}
    start = time.perf_counter()
    scenarios = builtin_scenarios()
    tolerances = load_tolerances(DEFAULT_TOLERANCES, {s.name for s in scenarios})
    results = run_suite(scenarios, tolerances=tolerances)
    times["simulate + metrics"] = time.perf_counter() - start
    mark = time.perf_counter()
    write_recording(results, out / "suite.rrd")
    times["recording"] = time.perf_counter() - mark
    mark = time.perf_counter()
    write_report(results, out / "report", findings=findings(results))
    times["report"] = time.perf_counter() - mark
    times["total"] = time.perf_counter() - start
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.repeat):
            runs.append(one_run(Path(tmp)))
    print(f"built-in suite ({len(builtin_scenarios())} scenarios), {os.cpu_count()} cores, "
          f"median of {args.repeat}:")  # fmt: skip
    for stage in runs[0]:
        print(f"  {stage:20s} {statistics.median(r[stage] for r in runs):6.2f} s")


if __name__ == "__main__":
    main()
