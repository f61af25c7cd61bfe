"""Sweep chunks as Dask tasks: a LocalCluster or a running cluster, a bounded queue.

At most ``IN_FLIGHT_PER_THREAD`` chunks per worker thread are queued at once, so the driver's
memory stays bounded whatever the sweep's size; results come back as they complete. Each
worker's MuJoCo rollouts use that worker's own thread count (``RolloutThreads``), so workers do
not compete for cores; models are compiled once per worker process (the reference's
``robot_model`` and MuJoCo's ``prepare`` caches). On a real cluster every worker needs this
package installed; each loads the simulators of its own installed entry points and of its
``DDXVAL_SIMULATORS``, and the sweep sends it the ones this process loaded by SPEC
(``LoadSimulators``).
"""

from __future__ import annotations

import logging
import os
import traceback
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from multiprocessing import resource_tracker
from pathlib import Path

import dask
from distributed import Client, LocalCluster, WorkerPlugin, as_completed

from ddxval.compare import simulators
from ddxval.compare.sweeps.chunk import Job, Outcome, run_chunk
from ddxval.compare.sweeps.store import Row
from ddxval.errors import ParameterError
from ddxval.interrupts import sigint_held
from ddxval.simulator import THREADS_VARIABLE

IN_FLIGHT_PER_THREAD = 2
"""Chunks queued per worker thread: one running, one ready (bounds the driver's memory)."""
QUIET = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.system-monitor.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
}
"""Dask settings of a LocalCluster: no statistical profiler sampling the workers' threads every
10 ms (there is no dashboard to show it), system and memory monitors once a second instead of
every 0.5 s and 0.1 s: an idle 2-worker cluster then takes 4.6% of a core, not 7.3%."""


class RolloutThreads(WorkerPlugin):
    """A Dask worker plugin: MuJoCo's rollouts in that worker use its thread count."""

    name = "ddxval-rollout-threads"

    def setup(self, worker: object) -> None:
        os.environ[THREADS_VARIABLE] = str(worker.state.nthreads)  # type: ignore[attr-defined]

    def teardown(self, worker: object) -> None:
        """Nothing to undo (the worker process ends)."""


HEARTBEAT_LOST = "Failed to communicate with scheduler during heartbeat"
"""How a Dask worker logs (at ERROR, with a traceback) a heartbeat that found the scheduler's
connection closed."""


class QuietShutdown(WorkerPlugin):
    """A Dask worker plugin for a LocalCluster this process owns: its workers drop the log of a
    lost heartbeat. Closing the cluster (at the end of a sweep, or after Ctrl-C) closes the
    scheduler, which lives in this process, and a worker whose heartbeat was on its way then
    logs a traceback although nothing was lost (distributed retries or closes the worker
    either way). Every other worker log is kept. The filter stays until the process ends: a
    closing worker tears its plugins down before it stops its heartbeat, and a heartbeat in
    flight then fails as the scheduler closes (seen after Ctrl-C on a loaded machine)."""

    name = "ddxval-quiet-shutdown"

    def setup(self, worker: object) -> None:
        logging.getLogger("distributed.worker").addFilter(_not_a_lost_heartbeat)

    def teardown(self, worker: object) -> None:
        """Nothing to undo (the filter is needed up to the worker process's end)."""


def _not_a_lost_heartbeat(record: logging.LogRecord) -> bool:
    return not str(record.msg).startswith(HEARTBEAT_LOST)


def _not_a_cancel_before_its_future(record: logging.LogRecord) -> bool:
    """False for the one error distributed's ``utils.sync`` logs when Ctrl-C comes before its
    coroutine has made the future it waits for: the cancel callback it then schedules reads
    that future unassigned and raises NameError, which tornado logs with a traceback, although
    the KeyboardInterrupt goes on and the sweep stops as it should. Every other record is kept."""
    if record.exc_info is None or not isinstance(record.exc_info[1], NameError):
        return True
    frames = traceback.extract_tb(record.exc_info[2])
    last = frames[-1] if frames else None
    return not (last is not None and last.name == "cancel"
                and Path(last.filename).parts[-2:] == ("distributed", "utils.py"))  # fmt: skip


class WorkerSetup(WorkerPlugin):
    """A Dask worker plugin: a function of no arguments called once in each worker process,
    the application's process-wide settings (``ddxval sweep``'s: MuJoCo's warnings not
    printed, BLAS on one thread; ``ddxval.compare.cli.process_settings``). It travels by name,
    so it must be a module-level function of an installed module."""

    name = "ddxval-worker-setup"

    def __init__(self, function: Callable[[], None]) -> None:
        self.function = function

    def setup(self, worker: object) -> None:
        self.function()

    def teardown(self, worker: object) -> None:
        """Nothing to undo (the worker process ends)."""


class LoadSimulators(WorkerPlugin):
    """A Dask worker plugin: the worker loads the simulators this process loaded by SPEC
    (``--simulator``), so that a cluster started elsewhere runs them too."""

    name = "ddxval-simulators"

    def __init__(self, specs: list[str]) -> None:
        self.specs = list(specs)

    def setup(self, worker: object) -> None:
        for spec in self.specs:
            try:
                simulators.load(spec)
            except ParameterError as error:  # its chunks then fail, saying it is not loaded
                logging.getLogger(__name__).warning("worker could not load %s", error)

    def teardown(self, worker: object) -> None:
        """Nothing to undo (the worker process ends)."""


def run_on(client: Client, jobs: Iterator[Job]) -> Iterator[Outcome]:
    """Jobs as Dask tasks, a bounded number queued at once, outcomes as they complete."""
    threads = sum(client.nthreads().values()) or 1  # type: ignore[attr-defined]
    window = IN_FLIGHT_PER_THREAD * threads
    pending: dict[object, Job] = {}
    done = as_completed()

    def submit(job: Job) -> None:
        future = client.submit(run_chunk, job, pure=False)  # type: ignore[attr-defined]
        pending[future] = job
        done.add(future)

    for job in _take(jobs, window):
        submit(job)
    for future in done:
        job = pending.pop(future)
        try:
            outcome: list[Row] | BaseException = future.result()  # type: ignore[attr-defined]
        except Exception as error:  # a lost worker, a task that could not be sent...
            outcome = error
        future.release()  # type: ignore[attr-defined]
        yield job, outcome
        for following in _take(jobs, 1):
            submit(following)


def _take(jobs: Iterator[Job], n: int) -> list[Job]:
    taken = []
    for job in jobs:
        taken.append(job)
        if len(taken) == n:
            break
    return taken


@contextmanager
def dask_client(
    workers: int, scheduler: str | None, setup: Callable[[], None] | None = None
) -> Iterator[Client]:
    """A Dask client: of the cluster at ``scheduler``, or of a new LocalCluster of ``workers``
    single-threaded processes (closed on exit, after a Ctrl-C too); ``setup`` (if given) is
    called once in each worker (``WorkerSetup``).

    A LocalCluster is started with SIGINT held (``ddxval.interrupts``): its worker processes,
    started from the cluster's threads, inherit SIGINT blocked and never see a Ctrl-C (sent to
    the whole process group), and one that comes while they start is raised here once the
    cluster is whole (a Dask call interrupted half-way can leave the cluster unable to close).
    This process alone answers it and closes the cluster: the workers print no tracebacks and
    lose no result that was on its way. multiprocessing's resource tracker is started first:
    the thread that starts it unblocks SIGINT in itself, and would start the first worker.
    The traceback distributed logs for a Ctrl-C that came before its call had begun is dropped
    (``_not_a_cancel_before_its_future``)."""
    cluster: LocalCluster | None = None
    client: Client | None = None
    # kept for the process' life: the callback may run as the client closes, or after
    logging.getLogger("tornado.application").addFilter(_not_a_cancel_before_its_future)
    try:
        if scheduler:
            client = Client(scheduler)
        else:
            resource_tracker.ensure_running()
        with sigint_held():
            if client is None:
                with dask.config.set(QUIET):
                    cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                           processes=True, dashboard_address=None,
                                           silence_logs=logging.ERROR)  # fmt: skip
                client = Client(cluster)
            _register_plugins(client, setup, own_cluster=cluster is not None)
        yield client
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def _register_plugins(client: Client, setup: Callable[[], None] | None, own_cluster: bool) -> None:
    client.register_plugin(RolloutThreads(), name=RolloutThreads.name)  # type: ignore[arg-type]
    if setup is not None:
        client.register_plugin(WorkerSetup(setup), name=WorkerSetup.name)  # type: ignore[arg-type]
    if own_cluster:
        client.register_plugin(QuietShutdown(), name=QuietShutdown.name)  # type: ignore[arg-type]
    plugin = LoadSimulators(simulators.explicit_specs())
    client.register_plugin(plugin, name=LoadSimulators.name)  # type: ignore[arg-type]
