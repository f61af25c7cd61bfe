"""Running a sweep: chunks of points through the suite's pipeline, here or on Dask workers.

Each chunk of points is one task (``chunk.run_chunk``): its scenarios go through ``run_suite``, the
one pipeline of ``ddxval run`` (each simulator's batched path, metrics, optionally
uncertainties and budgets), and come back as rows (``store``). The process that
runs the sweep writes each chunk's rows as one Parquet file when it completes, skips points the
store already holds (by content hash), and shows a progress bar (on a terminal only).

Where chunks run:

- ``local``: in this process, one chunk after another; MuJoCo's rollouts use every core.
- Dask (the default): a ``LocalCluster`` of ``workers`` single-threaded processes, or the
  cluster whose scheduler is at ``scheduler`` (``ddxval.compare.sweeps.cluster``).

A point that fails (a simulator's failure, or any error raised while running it) is a row with
its message; a chunk whose task is lost (a worker killed) is written nowhere, counted, and run
again by the next run of the sweep.
"""

from __future__ import annotations

import itertools
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager, contextmanager, nullcontext
from dataclasses import dataclass

import pyarrow as pa

from ddxval.compare.pipeline.cache import ResultCache
from ddxval.compare.simulators import REFERENCE, registered
from ddxval.compare.sweeps.chunk import Job, Outcome, run_chunk
from ddxval.compare.sweeps.cluster import dask_client, run_on
from ddxval.compare.sweeps.spec import Point, SweepSpec, chunks
from ddxval.compare.sweeps.store import SweepStore, row_schema


@dataclass(frozen=True)
class SweepOutcome:
    """What one run of a sweep did.

    Attributes:
        total: points in the design.
        before: points the store already held when it started.
        ran: points run and written now.
        failed: of those, points that failed (recorded with their message).
        lost: points of chunks whose task was lost (not written: the next run retries them).
        wall_s: wall time of the run, s.
        workers: where the chunks ran, one line.
    """

    total: int
    before: int
    ran: int
    failed: int
    lost: int
    wall_s: float
    workers: str

    @property
    def complete(self) -> bool:
        return self.before + self.ran == self.total

    def summary(self) -> str:
        rate = self.ran / self.wall_s if self.wall_s > 0 else 0.0
        parts = [f"{self.ran} points run in {self.wall_s:.1f} s ({rate:.2f} points/s, "
                 f"{self.workers})", f"{self.failed} failed"]  # fmt: skip
        if self.before:
            parts.append(f"{self.before} already done")
        if self.lost:
            parts.append(f"{self.lost} lost with their task (run again to retry)")
        done = self.before + self.ran
        return f"{done} of {self.total} points done: " + ", ".join(parts)


# -- executors ------------------------------------------------------------------------------



def _run_here(jobs: Iterator[Job]) -> Iterator[Outcome]:
    for job in jobs:
        yield job, run_chunk(job)


def _progress_bar(total: int, enabled: bool | None) -> object:
    from tqdm import tqdm

    return tqdm(total=total, unit="point", desc="sweep", file=sys.stderr, dynamic_ncols=True,
                disable=None if enabled is None else not enabled, smoothing=0.1)  # fmt: skip


def run_sweep(
    spec: SweepSpec,
    store: SweepStore,
    *,
    local: bool = False,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    client: object | None = None,
    worker_setup: Callable[[], None] | None = None,
    cache: ResultCache | None = None,
) -> SweepOutcome:
    """Run every point of ``spec`` that ``store`` does not hold yet (module docstring).

    Args:
        local: run the chunks in this process instead of on Dask.
        workers: LocalCluster size (default: the CPU count).
        scheduler: address of a running Dask scheduler instead of a LocalCluster.
        progress: show a progress bar (None: only on a terminal).
        client: an existing Dask client to use (then ``workers`` and ``scheduler`` are unused).
        worker_setup: called once in each worker of the cluster it starts or reaches
            (``cluster.WorkerSetup``; not with ``local`` or ``client``).
        cache: the result cache each point is looked up in before it runs, and kept in
            (``ddxval.compare.pipeline.cache``; every worker needs to reach its directory).
    """
    start = time.perf_counter()
    names = tuple(registered())
    schema = row_schema(spec, names, REFERENCE)
    if store.schema is None:
        store.schema = schema  # so that chunks of another design are never read as this one's
    with store.lock():
        store.remove_partial_files()
        for path, why in store.set_aside():
            print(f"sweep: set aside {path} ({why}); its points run again", file=sys.stderr,
                  flush=True)  # fmt: skip
        stored = set(store.hashes())
        design: set[str] = set()
        bar = _progress_bar(spec.size, progress)
        pending = _pending(spec, stored, design, skipped=bar.update)  # type: ignore[attr-defined]
        jobs = (Job(tuple(chunk), spec.point_options, names, schema, cache)
                for chunk in chunks(pending, spec.chunk_size))  # fmt: skip
        ran = failed = lost = 0
        try:
            first = next(jobs, None)  # hashes up to the first point to run
            if first is None:
                where = "nothing to run"
            else:
                where, context = _executor(local, client, workers, scheduler, worker_setup)
                with context as active, _interrupts_noted() as interrupted:
                    queued = itertools.chain([first], jobs)
                    outcomes = _run_here(queued) if local else run_on(active, queued)
                    ran, failed, lost = _store_outcomes(outcomes, store, schema, bar,
                                                        interrupted)  # fmt: skip
        finally:
            bar.close()  # type: ignore[attr-defined]
    wall = time.perf_counter() - start
    before = len(design & stored)
    return SweepOutcome(len(design), before, ran, failed, lost, wall, where)


@contextmanager
def _interrupts_noted() -> Iterator[threading.Event]:
    """An event set by Ctrl-C (SIGINT), which still raises KeyboardInterrupt as usual. Python
    cannot raise it inside a finaliser (a Dask future's ``__del__``: "Exception ignored in"),
    and a sweep interrupted there once ran on to its end (exit 0, not 130): the event stops it
    at the next chunk. Only in the main thread, where Python runs signal handlers, and only in
    place of Python's own handler (a process started with Ctrl-C ignored keeps ignoring it)."""
    interrupted = threading.Event()
    if (threading.current_thread() is not threading.main_thread()
            or signal.getsignal(signal.SIGINT) is not signal.default_int_handler):  # fmt: skip
        yield interrupted
        return

    def note(signum: int, frame: object) -> None:
        interrupted.set()
        signal.default_int_handler(signum, frame)

    previous = signal.signal(signal.SIGINT, note)
    try:
        yield interrupted
    finally:
        signal.signal(signal.SIGINT, previous)


def _store_outcomes(outcomes: Iterator[Outcome], store: SweepStore, schema: pa.Schema,
                    bar: object, interrupted: threading.Event) -> tuple[int, int, int]:  # fmt: skip
    """Write each chunk's rows as they come; points run, failed and lost with their task.
    Stops with KeyboardInterrupt after the chunk in hand once ``interrupted`` is set."""
    ran = failed = lost = 0
    for job, outcome in outcomes:
        if isinstance(outcome, BaseException):
            lost += len(job.points)
            bar.write(f"sweep: a chunk of {len(job.points)} points was lost: "  # type: ignore[attr-defined]
                      f"{type(outcome).__name__}: {outcome}")  # fmt: skip
        else:
            store.write(outcome, schema)
            ran += len(outcome)
            failed += sum(bool(row["failed"]) for row in outcome)
        bar.update(len(job.points))  # type: ignore[attr-defined]
        bar.set_postfix(failed=failed, refresh=False)  # type: ignore[attr-defined]
        if interrupted.is_set():  # a Ctrl-C whose KeyboardInterrupt was swallowed
            raise KeyboardInterrupt
    return ran, failed, lost


def _executor(
    local: bool,
    client: object | None,
    workers: int | None,
    scheduler: str | None,
    setup: Callable[[], None] | None,
) -> tuple[str, AbstractContextManager[object]]:
    """Where chunks run (one line) and the context that provides it (a Dask client or None)."""
    if local:
        return f"here, {os.cpu_count()} rollout threads", nullcontext(None)
    if client is not None:
        return "on the given Dask client", nullcontext(client)
    count = workers or os.cpu_count() or 1
    where = f"Dask at {scheduler}" if scheduler else f"Dask LocalCluster, {count} workers"
    return where, dask_client(count, scheduler, setup)


def _pending(spec: SweepSpec, stored: set[str], design: set[str],
             skipped: Callable[[int], object]) -> Iterator[Point]:  # fmt: skip
    """The design's points the store does not hold, each distinct hash once, in order, built
    and hashed one at a time as they are needed (``design`` collects every hash seen;
    ``skipped`` is told of each point not to run)."""
    for point in spec.points():
        if point.hash in stored or point.hash in design:
            design.add(point.hash)
            skipped(1)
            continue
        design.add(point.hash)
        yield point


@dataclass(frozen=True)
class SweepStatus:
    """How far a sweep is: design points, stored rows, failures, files that are not its."""

    total: int
    done: int
    failed: int
    files: int
    foreign_rows: int
    unusable: tuple[tuple[str, str], ...] = ()

    def summary(self) -> str:
        line = (f"{self.done} of {self.total} points done ({self.failed} failed), "
                f"{self.total - self.done} to run; {self.files} chunk files")  # fmt: skip
        if self.foreign_rows:
            line += f", {self.foreign_rows} rows of points not in this design (kept, unused)"
        for path, why in self.unusable:
            line += f"; {path} is not used ({why}): the next run sets it aside"
        return line


def sweep_status(spec: SweepSpec, store: SweepStore) -> SweepStatus:
    """The status of ``spec``'s sweep in ``store`` (reads hashes and failure flags only)."""
    if store.schema is None:
        store.schema = row_schema(spec, tuple(registered()), REFERENCE)
    design = {point.hash for point in spec.points()}
    failed = done = foreign = 0
    if store.files():
        table = store.read(["hash", "failed"])
        for hash_, flag in zip(table.column("hash").to_pylist(),
                               table.column("failed").to_pylist(), strict=True):  # fmt: skip
            if hash_ in design:
                done += 1
                failed += bool(flag)
            else:
                foreign += 1
    unusable = tuple((str(path), why) for path, why in store.unusable())
    return SweepStatus(len(design), done, failed, len(store.files()), foreign, unusable)
