"""The result cache: each scenario's results kept between runs, keyed by their content hash.

``ddxval run`` and ``ddxval sweep`` look every scenario up before simulating it
(``run_suite(cache=...)``): a scenario whose content hash (``content_hash.point_hash``: its
physics, the options that change results, the simulators' provenance, the package versions
and ddxval's source digest) has an entry is read back instead of simulated, and marked as
such (``ScenarioResult.reused``: the run that computed it, and when). The report's figures and
each scenario's part of the recording are kept the same way, keyed by what they show
(``report.figure_key``, ``rerun_log.segment_key``).

Layout of a cache directory (``default_directory``)::

    ddxval-cache-1/<key>.<kind>     one entry: a header line (``HEADER``: its key, kind, size
                                    and the SHA-256 of its payload), then the payload
    .evict.lock                     held (flock) by the process evicting

Kinds: ``result`` (one scenario's results, ``bundle.entry_bytes``), ``png`` (a report's
figure), ``rrd`` (a scenario's part of the Rerun recording).

- Writing: under a temporary name, renamed into place (``ddxval.files.atomic_file``), so a
  reader finds a whole entry or none. Two processes writing one key write the same results;
  the last rename wins.
- Reading: the header, the size and the checksum are checked, then the payload by its own
  reader (``bundle.read_entry`` checks every field as it checks a bundle's). An entry that
  fails anything is deleted and counted as a miss: its scenario is computed again.
- Bound: ``max_bytes`` for all entries. A hit sets the entry's modification time to now; after
  a run (``evict``), while the entries exceed the bound, the least recently used are deleted
  (oldest first, ties by name); temporary files that killed writers left, after an hour. One
  process evicts at a time (another one already evicting does it).
- A cache that cannot be written costs the run nothing but a note (``problems``).
"""

from __future__ import annotations

import dataclasses
import errno
import fcntl
import hashlib
import json
import os
import re
import time
from collections.abc import Collection, Sequence
from pathlib import Path

from ddxval.compare.inputs.scenario_file import scenario_table
from ddxval.compare.pipeline.bundle import entry_bytes, read_entry
from ddxval.compare.pipeline.content_hash import point_hash, result_options
from ddxval.compare.pipeline.results import Run, ScenarioResult
from ddxval.errors import ParameterError
from ddxval.files import atomic_file
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure
from ddxval.trajectory import Trajectory

DIRECTORY_VARIABLE = "DDXVAL_CACHE_DIR"
"""Environment variable: the cache directory (default: the user's cache directory)."""
SIZE_VARIABLE = "DDXVAL_CACHE_SIZE"
"""Environment variable: the cache's bound (``parse_size``), default ``DEFAULT_MAX_BYTES``."""
DEFAULT_MAX_BYTES = 2 * 2**30
"""2 GiB: about 18 runs of the built-in suite (each 36 MB of results, 6 MB of figures and 66 MB
of recording)."""
ENTRIES = "ddxval-cache-1"
"""The folder of the entries, named after their format (another format, another folder)."""
HEADER = b"ddxval-cache-entry "
"""How an entry starts: this, then a JSON line (key, kind, size, sha256), then the payload."""
RESULT = "result"
FIGURE = "png"
RECORDING = "rrd"
KINDS = (RESULT, FIGURE, RECORDING)
STALE_TEMPORARY_S = 3600.0
"""A temporary file older than this was left by a writer that was killed."""
EVICT_LOCK = ".evict.lock"
UNITS = {"": 1, "b": 1, "kb": 10**3, "mb": 10**6, "gb": 10**9, "tb": 10**12,
         "kib": 2**10, "mib": 2**20, "gib": 2**30, "tib": 2**40}  # fmt: skip


def default_directory() -> Path:
    """``DDXVAL_CACHE_DIR`` if set, else the user's cache directory for ddxval (platformdirs:
    ``~/.cache/ddxval`` on Linux, ``~/Library/Caches/ddxval`` on macOS,
    ``%LOCALAPPDATA%\\ddxval\\Cache`` on Windows)."""
    chosen = os.environ.get(DIRECTORY_VARIABLE, "").strip()
    if chosen:
        return Path(chosen)
    import platformdirs

    return platformdirs.user_cache_path("ddxval", appauthor=False)


def parse_size(text: str, where: str = "--cache-size") -> int:
    """A size in bytes from "500MB", "2 GiB", "1e9" or "123456" (kB, MB, GB, TB are powers of
    1000; KiB, MiB, GiB, TiB of 1024); at least 1 MB."""
    match = re.fullmatch(r"\s*([0-9]+(?:\.[0-9]*)?(?:[eE][0-9]+)?)\s*([A-Za-z]*)\s*", text)
    unit = match.group(2).lower() if match else ""
    if match is None or unit not in UNITS:
        raise ParameterError(where, text, "a size such as 500MB, 2GiB or 1000000000 (bytes)")
    size = int(float(match.group(1)) * UNITS[unit])
    if size < 10**6:
        raise ParameterError(where, text, "at least 1 MB")
    return size


def default_max_bytes() -> int:
    """``DDXVAL_CACHE_SIZE`` if set, else ``DEFAULT_MAX_BYTES``."""
    chosen = os.environ.get(SIZE_VARIABLE, "").strip()
    return parse_size(chosen, SIZE_VARIABLE) if chosen else DEFAULT_MAX_BYTES


class ResultCache:
    """The cache in ``directory``, bounded to ``max_bytes`` (module docstring).

    ``computed_by`` says, in each entry this process writes, which run computed it ("ddxval
    run, bundle ...", "ddxval sweep NAME"); ``problems`` collects one line per entry found
    damaged and per failed write, for the run to say. Picklable: a sweep sends it to its
    workers.
    """

    def __init__(self, directory: str | Path, max_bytes: int = DEFAULT_MAX_BYTES,
                 computed_by: str = "") -> None:  # fmt: skip
        self.directory = Path(directory)
        self.max_bytes = max_bytes
        self.computed_by = computed_by
        self.problems: list[str] = []
        self._unwritable = False

    @property
    def entries(self) -> Path:
        return self.directory / ENTRIES

    def path(self, kind: str, key: str) -> Path:
        """Where the entry of ``kind`` and ``key`` lives."""
        if kind not in KINDS or not re.fullmatch(r"[0-9a-f]{16,64}", key):
            raise ValueError(f"no cache entry of kind {kind!r} and key {key!r}")
        return self.entries / f"{key}.{kind}"

    # -- entries ----------------------------------------------------------------------------

    def read(self, kind: str, key: str) -> bytes | None:
        """The payload of the entry (None if there is none, or it is damaged: then it is
        deleted); a hit marks the entry as just used."""
        path = self.path(kind, key)
        try:
            data = path.read_bytes()
        except OSError:
            return None
        payload = self._payload(data, kind, key)
        if payload is None:
            self.discard(kind, key, "its header or checksum does not match its content")
            return None
        try:
            os.utime(path)
        except OSError:
            pass  # evicted meanwhile, or a read-only cache: the payload is whole either way
        return payload

    @staticmethod
    def _payload(data: bytes, kind: str, key: str) -> bytes | None:
        if not data.startswith(HEADER):
            return None
        line, _, payload = data[len(HEADER):].partition(b"\n")
        try:
            header = json.loads(line)
        except ValueError:
            return None
        expected = {"key": key, "kind": kind, "size": len(payload),
                    "sha256": hashlib.sha256(payload).hexdigest()}  # fmt: skip
        return payload if header == expected else None

    def write(self, kind: str, key: str, payload: bytes) -> None:
        """Store ``payload`` under ``kind`` and ``key`` (atomically); a cache that cannot be
        written is noted in ``problems`` once and not tried again."""
        if self._unwritable:
            return
        header = {"key": key, "kind": kind, "size": len(payload),
                  "sha256": hashlib.sha256(payload).hexdigest()}  # fmt: skip
        line = HEADER + json.dumps(header, sort_keys=True).encode() + b"\n"
        try:
            with atomic_file(self.path(kind, key)) as tmp:
                with open(tmp, "wb") as handle:
                    handle.write(line)
                    handle.write(payload)
        except OSError as error:
            self._unwritable = True
            why = error.strerror or str(error)
            self.problems.append(f"the result cache {self.directory} cannot be written ({why}): "
                                 "this run keeps nothing in it")  # fmt: skip

    def discard(self, kind: str, key: str, why: str) -> None:
        """Delete a damaged entry (noted in ``problems``): its results are computed again."""
        path = self.path(kind, key)
        self.problems.append(f"cache entry {path} is damaged ({why}): computed again")
        try:
            path.unlink()
        except OSError:
            pass  # gone already, or a read-only cache: it stays a miss either way

    def usage(self) -> list[tuple[Path, int, float]]:
        """Every entry: (path, size in bytes, last use as a POSIX time), least recent first."""
        found = []
        try:
            listing = list(os.scandir(self.entries))
        except OSError:
            return []
        for entry in listing:
            if entry.name.startswith(".") or entry.name.rpartition(".")[2] not in KINDS:
                continue
            try:
                stat = entry.stat()
            except OSError:
                continue  # evicted by another process meanwhile
            found.append((Path(entry.path), stat.st_size, stat.st_mtime))
        return sorted(found, key=lambda item: (item[2], item[0].name))

    def evict(self) -> list[Path]:
        """Delete the least recently used entries until the rest fit ``max_bytes``, and the
        temporary files killed writers left; returns the entries deleted (none if another
        process is evicting)."""
        try:
            self.entries.mkdir(parents=True, exist_ok=True)
            handle = open(self.directory / EVICT_LOCK, "a")
        except OSError:
            return []
        with handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError as error:
                if error.errno in (errno.EAGAIN, errno.EACCES):
                    return []  # another process is evicting
                raise
            self._remove_stale_temporaries()
            entries = self.usage()
            total = sum(size for _, size, _ in entries)
            deleted = []
            for path, size, _ in entries:
                if total <= self.max_bytes:
                    break
                try:
                    path.unlink()
                except FileNotFoundError:
                    pass  # another process deleted it: it no longer counts either way
                total -= size
                deleted.append(path)
            return deleted

    def _remove_stale_temporaries(self) -> None:
        now = time.time()
        for path in self.entries.glob(".*.tmp"):
            try:
                if now - path.stat().st_mtime > STALE_TEMPORARY_S:
                    path.unlink()
            except OSError:
                continue

    # -- scenario results -------------------------------------------------------------------

    def result(self, scenario: Scenario, key: str) -> ScenarioResult | None:
        """The cached results of ``scenario`` under ``key``, named and described as
        ``scenario`` (the entry may come from a scenario of another name with the same
        physics), or None (a miss, or a damaged entry: deleted)."""
        data = self.read(RESULT, key)
        if data is None:
            return None
        try:
            item = read_entry(data, str(self.path(RESULT, key)))
        except Exception as error:  # whatever a damaged entry makes its reader raise
            self.discard(RESULT, key, f"{type(error).__name__}: {error}")
            return None
        if _physics(item.scenario) != _physics(scenario):
            self.discard(RESULT, key, "it holds another scenario")
            return None
        return dataclasses.replace(as_scenario(item, scenario), content_hash=key)

    def store(self, item: ScenarioResult, simulators: Sequence[str]) -> None:
        """Keep ``item`` under its content hash, unless something failed on it (a failure
        may not happen again: it is computed each time)."""
        failed = item.failures + [e for e in item.explanations.values() if isinstance(e, Failure)]
        if failed or not item.content_hash:
            return
        payload = entry_bytes(item, simulators, self.computed_by)
        self.write(RESULT, item.content_hash, payload)


def _physics(scenario: Scenario) -> dict[str, object]:
    """What a scenario's content hash covers of its table: all but its name and description."""
    return {k: v for k, v in scenario_table(scenario).items() if k not in ("name", "description")}


def scenario_keys(
    scenarios: Sequence[Scenario],
    metrics: Collection[str],
    uncertainty: bool,
    budget: bool,
    simulators: Sequence[str],
) -> list[str]:
    """Each scenario's content hash for these options and simulators (a sweep's point hash of
    the same scenario and options is the same)."""
    options = result_options(metrics, uncertainty, budget, simulators)
    return [point_hash(scenario_table(scenario), options) for scenario in scenarios]


def _renamed(trajectory: Trajectory | None, name: str) -> Trajectory | None:
    """``trajectory`` under the scenario name ``name`` (itself if it has that name already)."""
    if trajectory is None or trajectory.scenario == name:
        return trajectory
    return dataclasses.replace(trajectory, scenario=name)


def as_scenario(item: ScenarioResult, scenario: Scenario) -> ScenarioResult:
    """``item``'s results as those of ``scenario``, which has the same physics under another
    name or description: every trajectory and the budget renamed."""
    name = scenario.name
    runs = {}
    for simulator, run in item.runs.items():
        convergence = run.convergence
        if isinstance(convergence, Convergence):
            converged = _renamed(convergence.converged, name)
            convergence = dataclasses.replace(convergence, converged=converged)
        runs[simulator] = Run(run.simulator, _renamed(run.trajectory, name), run.failure,
                              convergence, run.uncertainty)  # fmt: skip
    budget = item.budget
    if budget is not None:
        budget = dataclasses.replace(budget, scenario=name, aligned=_renamed(budget.aligned, name))
    return dataclasses.replace(item, scenario=scenario, runs=runs, budget=budget)
