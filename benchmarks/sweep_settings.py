"""Does the error budget close over MuJoCo's settings? Four budgeted sweeps, 420 points.

    python benchmarks/sweep_settings.py [--workers 2] [--out DIR]

The sweeps in ``benchmarks/sweeps/`` cross MuJoCo's settings with a Latin hypercube over both
motor voltages (uniform in [-15, 15] V) and the friction coefficient (uniform in [0.2, 1.0]),
10 s from rest (each sweep its own seed), each point with both simulators' numerical
uncertainties and its error budget:

- ``cone_solver.toml``: elliptic and pyramidal cones x Newton, CG and PGS x 100 and 5
  iterations (240 points);
- ``wheel_shapes.toml``: cylinder, capsule and ellipsoid wheels (90 points);
- ``condim.toml``: condim 4 and 6 at MuJoCo's default torsional and rolling friction (60);
- ``noslip.toml``: 10 noslip iterations (30).

Each runs through ``ddxval sweep`` (no cache, no recording); the store's rows are then read
back and counted: how many points' budgets close, and for each one that does not, its axes,
residual, tolerance and largest open cause. Prints the wall time of each sweep.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ddxval.compare.sweeps.spec import read_sweep
from ddxval.compare.sweeps.store import SweepStore

SWEEPS = Path(__file__).parent / "sweeps"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="keep the stores here")
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="ddxval-settings-"))
    closed_total = points_total = 0
    for file in sorted(SWEEPS.glob("*.toml")):
        spec = read_sweep(file)
        store_dir = out / spec.name
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "ddxval.compare", "sweep", str(file), "--out",
                        str(store_dir), "--workers", str(args.workers), "--no-cache",
                        "--no-recording", "--no-report"], check=True)  # fmt: skip
        wall_s = time.perf_counter() - start
        table = SweepStore(store_dir).read().to_pylist()
        closed = [row for row in table if row.get("budget.closed")]
        closed_total += len(closed)
        points_total += len(table)
        print(f"{spec.name}: {len(closed)} of {len(table)} budgets closed, {wall_s:.0f} s wall")
        axes = spec.axes
        for row in table:
            if row.get("budget.closed"):
                continue
            where = ", ".join(f"{name} {row.get(name)}" for name in axes)
            print(f"  open: {where}: residual {row.get('budget.residual_m')} m, tolerance "
                  f"{row.get('budget.tolerance_m')} m, cause {row.get('budget.open_cause')}, "
                  f"failure {row.get('failure')}")  # fmt: skip
    share = closed_total / points_total if points_total else float("nan")
    print(f"all: {closed_total} of {points_total} closed ({share:.1%}); stores in {out}")


if __name__ == "__main__":
    main()
