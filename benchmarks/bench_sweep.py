"""Time a sweep against the two engines' batched paths alone, its Dask scaling, its memory.

    python benchmarks/bench_sweep.py [--points 2000] [--duration 20] [--workers 2] [--rounds 5]
                                     [--scaling-points 200] [--scaling-rounds 3] [--chunk-size 50]

1. Engines alone: every point's scenario through MuJoCo's ``simulate_batch`` (rollout threads
   on every core) and the reference's ``simulate_batch`` (one BDF solve per chunk), chunk by
   chunk as the sweep cuts them, results discarded: the work a sweep cannot avoid.
2. The sweep (``run_sweep`` on a LocalCluster of ``--workers``, the default path of
   ``ddxval sweep``): wall time to the last row written, cluster start-up included;
   throughput against (1), and the projection to 10,000 points. (1) and (2) alternate in
   ``--rounds`` rounds over interleaved friction values, so that both see the same load of
   the machine; the median of the rounds' ratios is printed beside the total. Meanwhile the
   RSS of this process and of all its children (the workers) is sampled every 0.2 s: the peak
   of their sum (shared library pages counted once per process, so an upper bound).
3. Scaling: a ``--scaling-points`` sweep on 1 and on 2 workers, each on an already started
   cluster (start-up excluded), in ``--scaling-rounds`` rounds: the median ratio of the wall
   times; with their peak RSS, which beside (2)'s shows whether memory grows with size.

4. Options: the cost per point of the Frechet distances, of numerical uncertainties (MuJoCo at
   dt/2 and dt/4, the reference at rtol / 100) and of error budgets, on 40 points (2 x 2
   voltages x 10 friction coefficients), each configuration on the same started cluster.

Targets: (2) >= 90% of (1)'s throughput, 10,000 points in under
15 minutes; (3) >= 1.7x; peak RSS under 2 GB whatever the size. One run measures all three, so
the ratios share the machine's load.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import psutil

from ddxval.compare.cli import process_settings
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.simulators import registered
from ddxval.compare.sweeps.cluster import dask_client
from ddxval.compare.sweeps.run import run_sweep
from ddxval.compare.sweeps.spec import chunks, load_sweep
from ddxval.compare.sweeps.store import SweepStore
from ddxval.mjcf.simulate import simulate_batch as mujoco_batch
from ddxval.reference.simulator import SIMULATOR as REFERENCE

SPEC = """
[sweep]
name = "bench"
chunk_size = {chunk}
{options}
[base]
name = "base"
duration_s = {duration}
left_voltage = {{ type = "constant", voltage_V = 10.0 }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}
reference = {{ contact_law = "coulomb", method = "BDF" }}
mujoco = {{ timestep_s = 0.001 }}

[grid]
U1_V = {{ from = -15.0, to = 15.0, steps = {voltage_steps} }}
U2_V = {{ from = -15.0, to = 15.0, steps = {voltage_steps} }}
mu = {{ values = [{mu_values}] }}
"""


OPTIONS = {
    "default (no Frechet, no uncertainty)": "",
    "+ Frechet distances": f"metrics = {list(METRICS)!r}".replace("'", '"'),
    "+ uncertainty": "uncertainty = true",
    "+ uncertainty and budget": "uncertainty = true\nbudget = true",
}


def spec_file(
    directory: Path,
    duration: float,
    chunk: int,
    options: str = "",
    *,
    mu_values: np.ndarray,
    voltage_steps: int = 10,
) -> Path:
    """A sweep of ``voltage_steps`` x ``voltage_steps`` voltages x ``mu_values``."""
    values = ", ".join(f"{v:.6g}" for v in mu_values)
    text = SPEC.format(
        chunk=chunk,
        duration=duration,
        mu_values=values,
        options=options,
        voltage_steps=voltage_steps,
    )
    path = directory / f"bench_{abs(hash(text))}.toml"
    path.write_text(text)
    return path


class PeakRss:
    """The peak over time of the summed RSS of this process and its descendants, bytes."""

    def __init__(self, period_s: float = 0.2) -> None:
        self.peak = 0
        self.largest_single = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, args=(period_s,), daemon=True)

    def _run(self, period_s: float) -> None:
        me = psutil.Process()
        while not self._stop.is_set():
            total = 0
            for process in [me, *me.children(recursive=True)]:
                try:
                    rss = process.memory_info().rss
                except psutil.Error:
                    continue
                total += rss
                self.largest_single = max(self.largest_single, rss)
            self.peak = max(self.peak, total)
            self._stop.wait(period_s)

    def __enter__(self) -> PeakRss:
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        self._stop.set()
        self._thread.join()


def engines_alone(path: Path) -> tuple[float, float, int]:
    """Wall times of MuJoCo's and the reference's batched paths over every point, chunk by
    chunk (the scenarios built beforehand, outside the timing)."""
    spec = load_sweep(path)
    mujoco_s = reference_s = 0.0
    count = 0
    for chunk in chunks(spec.points(), spec.chunk_size):
        scenarios = [point.scenario for point in chunk]
        start = time.perf_counter()
        mujoco_batch(scenarios)  # type: ignore[arg-type]
        middle = time.perf_counter()
        REFERENCE.simulate_batch(scenarios)  # type: ignore[arg-type]
        mujoco_s += middle - start
        reference_s += time.perf_counter() - middle
        count += len(scenarios)
    return mujoco_s, reference_s, count


def timed_sweep(path: Path, out: Path, workers: int, client: object | None = None) -> float:
    spec = load_sweep(path)
    start = time.perf_counter()
    outcome = run_sweep(spec, SweepStore(out), workers=workers, client=client, progress=False)
    wall = time.perf_counter() - start
    if not outcome.complete or outcome.failed:
        raise SystemExit(f"the benchmark sweep did not complete cleanly: {outcome.summary()}")
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--points", type=int, default=2000)
    parser.add_argument("--duration", type=float, default=20.0)
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--scaling-points", type=int, default=200)
    parser.add_argument("--scaling-rounds", type=int, default=3)
    parser.add_argument("--chunk-size", type=int, default=50)
    args = parser.parse_args()
    process_settings()  # as the ddxval command runs: BLAS on one thread, MuJoCo quiet
    print(
        f"{os.cpu_count()} cores, simulators {', '.join(registered())}; "
        f"{args.duration:g} s scenarios at dt = 1 ms, chunks of {args.chunk_size}"
    )
    mu = np.linspace(0.05, 1.0, args.points // 100)
    with tempfile.TemporaryDirectory() as tmp:
        directory = Path(tmp)
        start = time.perf_counter()
        with dask_client(args.workers, None, setup=process_settings) as client:
            startup = time.perf_counter() - start
            engines, sweeps = [], []
            with PeakRss() as rss:
                for r in range(args.rounds):  # interleaved mu values: rounds of equal cost
                    path = spec_file(
                        directory, args.duration, args.chunk_size, mu_values=mu[r :: args.rounds]
                    )
                    mujoco_s, reference_s, count = engines_alone(path)
                    engines.append((mujoco_s, reference_s, count))
                    sweeps.append(timed_sweep(path, directory / f"big{r}", args.workers, client))
                    print(
                        f"round {r + 1}: {count} points, engines alone {mujoco_s:.1f} s "
                        f"MuJoCo + {reference_s:.1f} s reference, sweep {sweeps[-1]:.1f} s: "
                        f"{100 * (mujoco_s + reference_s) / sweeps[-1]:.1f}%"
                    )
        count = sum(e[2] for e in engines)
        alone = sum(e[0] + e[1] for e in engines)
        wall = sum(sweeps) + startup
        ratios = [(e[0] + e[1]) / w for e, w in zip(engines, sweeps, strict=True)]
        rate = count / wall
        print(
            f"engines alone: {count} points in {alone:.1f} s, {count / alone:.2f} points/s "
            f"(MuJoCo rollout on {os.cpu_count()} threads, reference BDF batches)"
        )
        print(
            f"sweep on a LocalCluster of {args.workers} workers: {count} points in {wall:.1f} s "
            f"(cluster start {startup:.1f} s included), {rate:.2f} points/s = "
            f"{100 * alone / wall:.1f}% of the engines alone; median of the rounds "
            f"{100 * statistics.median(ratios):.1f}% (target >= 90%)"
        )
        print(f"projection: 10,000 points in {10_000 / rate / 60:.1f} min (target < 15 min)")
        print(
            f"peak RSS, this process + workers: {rss.peak / 2**20:.0f} MiB (largest single "
            f"process {rss.largest_single / 2**20:.0f} MiB; target < 2048 MiB)"
        )
        scaling = []
        for r in range(args.scaling_rounds):
            path = spec_file(
                directory,
                args.duration,
                args.chunk_size,
                mu_values=np.linspace(0.05, 1.0, args.scaling_points // 100) + r * 1e-3,
            )
            walls = {}
            for workers in (1, 2):
                cluster = dask_client(workers, None, setup=process_settings)
                with cluster as client, PeakRss() as small_rss:
                    walls[workers] = timed_sweep(
                        path, directory / f"scale{r}_{workers}", workers, client
                    )
            scaling.append(walls[1] / walls[2])
            print(
                f"scaling round {r + 1}: {args.scaling_points} points, 1 worker "
                f"{walls[1]:.1f} s, 2 workers {walls[2]:.1f} s: {scaling[-1]:.2f}x; peak RSS "
                f"{small_rss.peak / 2**20:.0f} MiB"
            )
        print(f"scaling 1 -> 2 workers: median {statistics.median(scaling):.2f}x (target >= 1.7x)")
        with dask_client(args.workers, None, setup=process_settings) as client:
            for label, options in OPTIONS.items():  # 2 x 2 voltages x 10 mu
                path = spec_file(
                    directory,
                    args.duration,
                    10,
                    options,
                    voltage_steps=2,
                    mu_values=np.linspace(0.05, 1.0, 10),
                )
                wall = timed_sweep(
                    path, directory / f"options{abs(hash(label))}", args.workers, client
                )
                print(
                    f"40 points, {label}: {wall:.1f} s, {wall / 40 * args.workers:.3f} "
                    f"core-s per point"
                )


if __name__ == "__main__":
    main()
