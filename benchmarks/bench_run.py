"""Time ``ddxval run``, the README's first command, end to end and stage by stage.

    python benchmarks/bench_run.py [--repeat 3] [--baseline DIR ...] [--keep DIR]

Each round starts ``ddxval run`` in a fresh process (interpreter start-up and imports included,
as a user pays them) and timestamps every progress line it writes to stderr as it arrives; a
stage lasts from the line before it to its own line:

    start-up     process start -> "ddxval <version>: N scenarios" (imports, scenario files)
    reference    -> "bond-graph reference: ..." (its runs and converged estimates)
    mujoco       -> "MuJoCo twin: ..." (its runs at dt, dt/2, dt/4)
    budgets      -> the last "[i/N] ..." line (metrics and error budgets, scenario by scenario)
    bundle       -> "bundle: ..."
    checks       -> "checks: ..."
    recording    -> "recording: ..."
    screenshot   -> "screenshot: ..." or the note that there is none (no Vulkan driver)
    report       -> "report: ..." (the figures and report.md)
    exit         -> the process has ended

Stages are listed in the order their lines arrive; one that the code under test overlaps with
another shows only the time it adds after the line before it.

``--baseline DIR`` names another source tree of ddxval with its own ``.venv`` (e.g. an older
commit unpacked with ``git archive``): its rounds are interleaved with ours (A B, B A, A B...),
so that both see the same load of this shared machine, and each round's ``results.json`` is
compared with ours once the run info (dates, wall times, commit) is set aside: the numbers must
be identical. Prints each stage's median over the rounds and, with a baseline, the ratios.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pyarrow.parquet as pq

STAGES: tuple[tuple[str, str], ...] = (
    ("start-up", "ddxval "),
    ("reference", "bond-graph reference:"),
    ("mujoco", "MuJoCo twin:"),
    ("budgets", "[{n}/{n}]"),
    ("bundle", "bundle:"),
    ("checks", "checks:"),
    ("recording", "recording:"),
    ("screenshot", "screenshot:|note: no viewer screenshot"),
    ("report", "report:"),
)
"""Each stage and the start of the stderr line that ends it ('|' separates alternatives)."""
HERE = Path(__file__).resolve().parent.parent


def one_run(tree: Path, out: Path) -> dict[str, float]:
    """One ``ddxval run`` of the source tree ``tree`` into ``out``; each stage's seconds."""
    command = [str(tree / ".venv" / "bin" / "ddxval"), "run", "--out", str(out)]
    start = time.perf_counter()
    process = subprocess.Popen(command, cwd=tree, stderr=subprocess.PIPE, text=True,
                               stdout=subprocess.DEVNULL)  # fmt: skip
    assert process.stderr is not None
    arrivals: list[tuple[float, str]] = []
    for line in process.stderr:
        arrivals.append((time.perf_counter() - start, line.rstrip()))
    code = process.wait()
    ended = time.perf_counter() - start
    if code != 0:
        tail = "\n".join(line for _, line in arrivals[-20:])
        raise RuntimeError(f"ddxval run in {tree} exited with {code}:\n{tail}")
    return _stages(arrivals, ended)


def _stages(arrivals: list[tuple[float, str]], ended: float) -> dict[str, float]:
    """Each stage's seconds: from the line before its own, in the order the lines arrived
    (the run overlaps stages, so the recording's line may come before the bundle's)."""
    first = next(line for _, line in arrivals if line.startswith("ddxval "))
    count = first.split(": ")[1].split()[0]  # "ddxval 0.1.0: 21 scenarios"
    ends: list[tuple[float, str]] = []
    for stage, starts in STAGES:
        prefixes = tuple(starts.format(n=count).split("|"))
        at = [t for t, line in arrivals if line.startswith(prefixes)]
        if not at:
            raise RuntimeError(f"no line for stage {stage} ({starts!r})")
        ends.append((at[-1], stage))
    times: dict[str, float] = {}
    previous = 0.0
    for at, stage in sorted(ends):
        times[stage] = at - previous
        previous = at
    times["exit"] = ended - previous
    times["total"] = ended
    return times


def _without_times(document: object) -> object:
    """A results.json document without the run info and any run's wall time."""
    if isinstance(document, dict):
        return {k: _without_times(v) for k, v in document.items()
                if k != "wall_time_s" and not (k == "info" and "date" in v)}  # fmt: skip
    if isinstance(document, list):
        return [_without_times(v) for v in document]
    return document


def same_numbers(ours: Path, theirs: Path) -> bool:
    """Whether two bundles hold the same results: results.json without its run info (date,
    commit, versions) and wall times, and every trajectory's Parquet table."""
    documents = [
        _without_times(json.loads((b / "results.json").read_text())) for b in (ours, theirs)
    ]
    if documents[0] != documents[1]:
        return False
    tables = sorted(p.relative_to(ours) for p in ours.rglob("*.parquet"))
    if tables != sorted(p.relative_to(theirs) for p in theirs.rglob("*.parquet")):
        return False
    return all(pq.read_table(ours / t).equals(pq.read_table(theirs / t)) for t in tables)


def main() -> None:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline", type=Path, help="another ddxval source tree with a .venv")
    parser.add_argument("--keep", type=Path, help="keep each run's outputs under this directory")
    args = parser.parse_args()
    trees = {"this": HERE}
    if args.baseline is not None:
        trees = {"baseline": args.baseline.resolve(), "this": HERE}
    runs: dict[str, list[dict[str, float]]] = {label: [] for label in trees}
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        for index in range(args.repeat):
            order = list(trees) if index % 2 == 0 else list(reversed(trees))
            for label in order:
                out = root / f"{label}_{index}"
                runs[label].append(one_run(trees[label], out))
                stages = ", ".join(f"{k} {v:.2f}" for k, v in runs[label][-1].items())
                print(f"round {index + 1} {label} (s): {stages}", file=sys.stderr, flush=True)
            if "baseline" in trees:
                same = same_numbers(root / f"this_{index}" / "bundle",
                                    root / f"baseline_{index}" / "bundle")  # fmt: skip
                verdict = "identical" if same else "DIFFERENT"
                print(f"round {index + 1}: bundle numbers {verdict}", file=sys.stderr)
    print(f"ddxval run (built-in suite), {os.cpu_count()} cores, median of {args.repeat} rounds"
          + (", interleaved with the baseline" if "baseline" in trees else "") + ":")  # fmt: skip
    header = "".join(f"{label:>10s}" for label in trees)
    print(f"  {'stage':12s}{header}" + ("     ratio" if "baseline" in trees else ""))
    for stage in runs["this"][0]:
        medians = {label: statistics.median(r[stage] for r in runs[label]) for label in trees}
        row = "".join(f"{medians[label]:9.2f}s" for label in trees)
        if "baseline" in trees and medians["baseline"] > 0:
            row += f"{medians['this'] / medians['baseline']:9.2f}x"
        print(f"  {stage:12s}{row}")
    for label in trees:
        totals = ", ".join(f"{r['total']:.1f}" for r in runs[label])
        print(f"  {label} totals by round: {totals} s")


if __name__ == "__main__":
    main()
