"""Time ``ddxval run``, the README's first command, end to end and stage by stage: with an empty
result cache (cold), again with nothing changed (warm), and after one scenario changed.

    python benchmarks/bench_run.py [--mode cold|warm|changed|all] [--repeat 3]
                                   [--baseline DIR] [--keep DIR]

Each round starts ``ddxval run`` in a fresh process (interpreter start-up and imports included,
as a user pays them) and timestamps every progress line it writes to stderr as it arrives; a
stage lasts from the line before it to its own line (a stage whose line does not come, e.g. the
simulators' when every scenario comes from the cache, is left out of that round):

    start-up     process start -> "ddxval <version>: N scenarios" (imports, scenario files)
    reference    -> "bond-graph reference: ..." (its runs and converged estimates)
    mujoco       -> "MuJoCo twin: ..." (its runs at dt, dt/2, dt/4)
    budgets      -> the last "[i/N] ..." line (metrics and error budgets, scenario by scenario)
    cache        -> "result cache: ..." (the entries written, the least recent evicted)
    checks       -> "checks: ..."
    bundle       -> "bundle: ..." (printed once the report and recording are written too)
    exit         -> the process has ended

Modes (each round's load average is printed beside it; 1-minute, at its start):

- ``cold``: every round with a new, empty cache directory (the entries written included);
- ``warm``: one untimed run fills a cache, then every round runs again with nothing changed;
- ``changed``: one untimed run fills a cache, then every round runs the built-in scenarios
  from a file (``--file``) in which ``CHANGED`` has another duration (a new one each round, so
  exactly one scenario is computed); beside it, that scenario's own cost: the simulation wall
  time of a run of it alone with ``--no-cache`` (its ``results.json`` info), so that the rest,
  the total minus its own cost, is what the cache leaves to pay.

``--baseline DIR`` (cold only) names another source tree of ddxval with its own ``.venv`` (e.g.
an older commit unpacked with ``git archive``): its rounds are interleaved with ours (A B, B A,
A B...), so that both see the same load of this shared machine, and each round's
``results.json`` is compared with ours once what says where results came from (run info, wall
times, content hashes, reuse marks) is set aside: the numbers must be identical. Prints each
stage's median over the rounds and, with a baseline, the ratios.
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
import tomllib
from pathlib import Path

import pyarrow.parquet as pq

STAGES: tuple[tuple[str, str], ...] = (
    ("start-up", "ddxval "),
    ("reference", "bond-graph reference:"),
    ("mujoco", "MuJoCo twin:"),
    ("budgets", "[{n}/{n}]"),
    ("cache", "result cache:"),
    ("checks", "checks:"),
    ("bundle", "bundle:"),
)
"""Each stage and the start of the stderr line that ends it ('|' separates alternatives)."""
HERE = Path(__file__).resolve().parent.parent
SCENARIOS = HERE / "compare" / "inputs" / "scenarios"
CHANGED = "coulomb_10_15"
"""The scenario the ``changed`` mode changes: a budgeted 20 s turn, the suite's typical case."""
IGNORED = ("wall_time_s", "content_hash", "reused_from")
"""Keys of results.json that say how a run went, not what it found."""


def one_run(tree: Path, out: Path, extra: list[str]) -> dict[str, float]:
    """One ``ddxval run`` of the source tree ``tree`` into ``out``; each stage's seconds."""
    command = [str(tree / ".venv" / "bin" / "ddxval"), "run", "--out", str(out), *extra]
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
    """Each stage's seconds: from the line before its own, in the order the lines arrived;
    a stage without its line is left out."""
    first = next(line for _, line in arrivals if line.startswith("ddxval "))
    count = first.split(": ")[1].split()[0]  # "ddxval 0.1.0: 21 scenarios"
    ends: list[tuple[float, str]] = []
    for stage, starts in STAGES:
        prefixes = tuple(starts.format(n=count).split("|"))
        at = [t for t, line in arrivals if line.startswith(prefixes)]
        if at:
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
    """A results.json document without the run info and what says how a run went."""
    if isinstance(document, dict):
        return {k: _without_times(v) for k, v in document.items()
                if k not in IGNORED and not (k == "info" and "date" in v)}  # fmt: skip
    if isinstance(document, list):
        return [_without_times(v) for v in document]
    return document


def same_numbers(ours: Path, theirs: Path) -> bool:
    """Whether two bundles hold the same results: results.json without its run info (date,
    commit, versions), wall times and cache marks, and every trajectory's Parquet table."""
    documents = [
        _without_times(json.loads((b / "results.json").read_text())) for b in (ours, theirs)
    ]
    if documents[0] != documents[1]:
        return False
    tables = sorted(p.relative_to(ours) for p in ours.rglob("*.parquet"))
    if tables != sorted(p.relative_to(theirs) for p in theirs.rglob("*.parquet")):
        return False
    return all(pq.read_table(ours / t).equals(pq.read_table(theirs / t)) for t in tables)


def changed_suite(directory: Path, duration_s: float) -> Path:
    """The built-in scenarios in one file, ``CHANGED`` lasting ``duration_s``."""
    lines = []
    for path in sorted(SCENARIOS.glob("*.toml")):
        text = path.read_text()
        tables = tomllib.loads(text)["scenario"]
        if any(t["name"] == CHANGED for t in tables):
            at = text.index(f'name = "{CHANGED}"')
            end = text.find("[[scenario]]", at)
            block = text[at: end if end >= 0 else None]
            old = f"duration_s = {next(t for t in tables if t['name'] == CHANGED)['duration_s']}"
            text = text[:at] + block.replace(old, f"duration_s = {duration_s}", 1) + (
                text[end:] if end >= 0 else "")  # fmt: skip
        lines.append(text)
    target = directory / f"suite_{duration_s:g}.toml"
    target.write_text("\n".join(lines))
    return target


def _say(label: str, index: int, times: dict[str, float], load: float) -> None:
    stages = ", ".join(f"{k} {v:.2f}" for k, v in times.items())
    print(f"round {index + 1} {label} (load {load:.2f}; s): {stages}", file=sys.stderr,
          flush=True)  # fmt: skip


def _summary(title: str, runs: dict[str, list[dict[str, float]]]) -> None:
    labels = list(runs)
    print(title)
    print(f"  {'stage':12s}" + "".join(f"{label:>10s}" for label in labels)
          + ("     ratio" if "baseline" in runs else ""))  # fmt: skip
    stages = [s for s in (*(name for name, _ in STAGES), "exit", "total")
              if any(s in r for rounds in runs.values() for r in rounds)]  # fmt: skip
    for stage in stages:
        medians = {label: statistics.median(r.get(stage, 0.0) for r in runs[label])
                   for label in labels}  # fmt: skip
        row = "".join(f"{medians[label]:9.2f}s" for label in labels)
        if "baseline" in runs and medians["baseline"] > 0:
            row += f"{medians['this'] / medians['baseline']:9.2f}x"
        print(f"  {stage:12s}{row}")
    for label in labels:
        totals = ", ".join(f"{r['total']:.1f}" for r in runs[label])
        print(f"  {label} totals by round: {totals} s")


def cold(root: Path, repeat: int, baseline: Path | None) -> None:
    trees = {"this": HERE} if baseline is None else {"baseline": baseline.resolve(), "this": HERE}
    runs: dict[str, list[dict[str, float]]] = {label: [] for label in trees}
    for index in range(repeat):
        for label in (list(trees) if index % 2 == 0 else list(reversed(trees))):
            out = root / f"cold_{label}_{index}"
            cache = _fresh_cache(trees[label], root / f"cache_{label}_{index}")
            load = os.getloadavg()[0]
            runs[label].append(one_run(trees[label], out, cache))
            _say(f"cold {label}", index, runs[label][-1], load)
        if baseline is not None:
            same = same_numbers(root / f"cold_this_{index}" / "bundle",
                                root / f"cold_baseline_{index}" / "bundle")  # fmt: skip
            print(f"round {index + 1}: bundle numbers {'identical' if same else 'DIFFERENT'}",
                  file=sys.stderr)  # fmt: skip
    _summary(f"ddxval run, empty cache, {os.cpu_count()} cores, median of {repeat} rounds"
             + (", interleaved with the baseline" if baseline else "") + ":", runs)  # fmt: skip


def _fresh_cache(tree: Path, directory: Path) -> list[str]:
    """The options that give a run of ``tree`` the new, empty cache ``directory``: ``--cache``,
    where its ``ddxval run`` takes it (a tree older than the cache has none to empty)."""
    usage = subprocess.run([str(tree / ".venv" / "bin" / "ddxval"), "run", "--help"],
                           capture_output=True, text=True, check=True).stdout  # fmt: skip
    return ["--cache", str(directory)] if "--cache" in usage else []


def warm(root: Path, repeat: int) -> None:
    cache = ["--cache", str(root / "cache_warm")]
    one_run(HERE, root / "warm_fill", cache)
    runs: list[dict[str, float]] = []
    for index in range(repeat):
        load = os.getloadavg()[0]
        runs.append(one_run(HERE, root / f"warm_{index}", cache))
        _say("warm", index, runs[-1], load)
    _summary(f"ddxval run, nothing changed, median of {repeat} rounds:", {"this": runs})


def changed(root: Path, repeat: int) -> None:
    cache = ["--cache", str(root / "cache_changed")]
    one_run(HERE, root / "changed_fill", cache)
    runs: list[dict[str, float]] = []
    own: list[float] = []
    for index in range(repeat):
        suite = changed_suite(root, 19.5 - 0.5 * index)
        load = os.getloadavg()[0]
        runs.append(one_run(HERE, root / f"changed_{index}", [*cache, "--file", str(suite)]))
        _say(f"changed ({CHANGED})", index, runs[-1], load)
        alone = root / f"alone_{index}"
        one_run(HERE, alone, ["--file", str(suite), "--scenario", CHANGED, "--no-cache",
                              "--no-report", "--no-recording"])  # fmt: skip
        info = json.loads((alone / "bundle" / "results.json").read_text())["info"]
        own.append(float(info["simulation wall time (s)"]))
        print(f"round {index + 1}: {CHANGED} alone simulates in {own[-1]:.2f} s; the rest of "
              f"the changed run: {runs[-1]['total'] - own[-1]:.2f} s", file=sys.stderr)  # fmt: skip
    _summary(f"ddxval run, {CHANGED} changed, median of {repeat} rounds:", {"this": runs})
    rest = [r["total"] - o for r, o in zip(runs, own, strict=True)]
    print(f"  {CHANGED}'s own cost (alone, simulation wall time): median "
          f"{statistics.median(own):.2f} s; total minus it: median {statistics.median(rest):.2f} s "
          f"({', '.join(f'{r:.2f}' for r in rest)})")  # fmt: skip


def main() -> None:
    formatter = argparse.RawDescriptionHelpFormatter
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=formatter)
    parser.add_argument("--mode", choices=("cold", "warm", "changed", "all"), default="all")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--baseline", type=Path, help="another ddxval source tree with a .venv")
    parser.add_argument("--keep", type=Path, help="keep each run's outputs under this directory")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = args.keep or Path(tmp)
        root.mkdir(parents=True, exist_ok=True)
        if args.mode in ("cold", "all"):
            cold(root, args.repeat, args.baseline)
        if args.mode in ("warm", "all"):
            warm(root, args.repeat)
        if args.mode in ("changed", "all"):
            changed(root, args.repeat)


if __name__ == "__main__":
    main()
