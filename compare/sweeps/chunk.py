"""One chunk of a sweep's points through the suite's pipeline: the whole work of one task.

``run_chunk`` runs a ``Job`` (its points, what to compute, which simulators, the row schema)
wherever it is sent, in the sweep's own process or on a Dask worker, and returns its rows
(``store``); a point that fails, or raises, is a row with its message.
"""

from __future__ import annotations

import dataclasses
import os
import socket
import time
from collections.abc import Callable, Collection, Hashable, Sequence
from dataclasses import dataclass

import pyarrow as pa

from ddxval.compare.pipeline.cache import ResultCache
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import HOW_TO_LOAD, registered
from ddxval.compare.sweeps.spec import Point, PointOptions
from ddxval.compare.sweeps.store import Row, failed_row, result_row
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory


@dataclass(frozen=True)
class Job:
    """One chunk of points and what to compute for them: a task's whole input."""

    points: tuple[Point, ...]
    options: PointOptions
    simulators: tuple[str, ...]
    schema: pa.Schema
    cache: ResultCache | None = None
    """The result cache its points are looked up in and kept in (None: none)."""


class _Timed(Simulator):
    """A registered simulator, unchanged, with the wall time of its calls added up."""

    def __init__(self, inner: Simulator) -> None:
        self.inner = inner
        self.name = inner.name  # type: ignore[misc]
        self.label = inner.label  # type: ignore[misc]
        self.options_type = inner.options_type  # type: ignore[misc]
        self.models_robots = inner.models_robots  # type: ignore[misc]
        self.wall_s = 0.0

    def _timed(self, call: Callable[[], list]) -> list:
        start = time.perf_counter()
        try:
            return call()
        finally:
            self.wall_s += time.perf_counter() - start

    def options(self, scenario: Scenario) -> object:
        return self.inner.options(scenario)

    def run_key(self, scenario: Scenario) -> Hashable:
        return self.inner.run_key(scenario)

    def simulate(self, scenario: Scenario) -> Trajectory:
        return self._timed(lambda: [self.inner.simulate(scenario)])[0]

    def simulate_batch(self, scenarios: Sequence[Scenario]) -> list[Trajectory | Failure]:
        return self._timed(lambda: self.inner.simulate_batch(scenarios))

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        return self._timed(lambda: self.inner.convergence(scenarios, trajectories))


def _simulators(names: Collection[str]) -> list[Simulator]:
    available = registered()
    missing = [name for name in names if name not in available]
    if missing:
        raise RuntimeError(f"simulator {missing[0]!r} is not loaded in this process "
                           f"({socket.gethostname()}, pid {os.getpid()}); allowed: "
                           f"{HOW_TO_LOAD}")  # fmt: skip
    return [available[name] for name in names]


def run_chunk(job: Job) -> list[Row]:
    """The rows of one chunk: its buildable points through ``run_suite`` in one batch.

    If the batch raises (not a simulator failure, which the suite records), each point is run
    again alone, so that only the point that raises is recorded as failed, with the error.
    """
    rows: dict[int, Row] = {}
    runnable = []
    for point in job.points:
        if point.scenario is None:
            rows[point.index] = failed_row(point, point.error, job.schema)
        else:
            runnable.append(point)
    try:
        rows |= _run_points(job, runnable)
    except Exception as error:
        if len(runnable) == 1:
            message = f"{type(error).__name__}: {error}"
            rows[runnable[0].index] = failed_row(runnable[0], message, job.schema)
        else:
            for point in runnable:
                (row,) = run_chunk(dataclasses.replace(job, points=(point,)))
                rows[point.index] = row
    return [rows[point.index] for point in job.points]


def _run_points(job: Job, points: Sequence[Point]) -> dict[int, Row]:
    if not points:
        return {}
    timed = [_Timed(simulator) for simulator in _simulators(job.simulators)]
    spec = job.options
    start = time.perf_counter()
    result = run_suite([p.scenario for p in points], simulators=timed,  # type: ignore[misc]
                       uncertainty=spec.uncertainty, budgets=spec.budget,
                       metrics=spec.metrics, cache=job.cache)  # fmt: skip
    share = 1.0 / len(points)
    wall = (time.perf_counter() - start) * share
    walls = {t.name: t.wall_s * share for t in timed}
    return {
        point.index: result_row(point, item, spec, wall, walls, job.schema)
        for point, item in zip(points, result.scenarios, strict=True)
    }


Outcome = tuple[Job, list[Row] | BaseException]
"""A job and what came of it: its rows, or the error that lost its task."""
