"""The results of a sweep on disk: one Parquet row per point, written in atomic chunk files.

Layout of a sweep directory::

    points/chunk-<id>.parquet    the rows of one chunk of points (pyarrow, zstd); written under
                                 a temporary name and renamed, so a killed run leaves whole
                                 files only; <id> is a hash of the chunk's point hashes
    points/quarantine/           files found in points/ that are not chunks of this sweep,
                                 set aside by the next run (their points are run again)
    .lock                        held (flock) by the run writing the store: one at a time

A row (``row_schema``) holds the point (``hash``, ``point`` index, ``name``), its inputs (one
column per axis, named after it), whether it ``failed`` and why (``failure``: every simulator's
failure, and the numerical-uncertainty runs' that failed, one line each, "" if none), then for
each simulator compared with the reference every metric the sweep computes
(``<simulator>.<metric>``, NaN where it does not apply, the reasons as JSON in
``<simulator>.not_applicable``), for every two of those simulators (with three or more) the
same metrics between them (``pair.<first>.<second>.<metric>``, ``results.pair_key``, in the
order the simulators are loaded), with uncertainties each simulator's own uncertainty of each
metric (``<simulator>.uncertainty.<metric>``, the reference's too), with budgets the error
budget's ``budget.residual_m``, ``budget.tolerance_m``, ``budget.uncertainty_m``, ``budget.closed``
(and as a number for maps, ``budget.open``: 1 open, 0 closed), ``budget.divergence_m`` and, where
it is open, its largest remaining cause (``budget.open_cause``, ``Budget.largest_open_cause``;
"" where closed), for every compared
simulator its share of time off the floor (``<simulator>.off_contact_share``), and the wall
times: ``wall_s`` (the point's share of its chunk's whole run) and ``<simulator>.wall_s`` (its
share of that simulator's batch, convergence runs included). Metrics a sweep does not compute
have no column: nothing in the store is a value that was not computed.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from ddxval.compare.pipeline.results import ScenarioResult, pair_key, simulator_pairs
from ddxval.compare.sweeps.spec import (
    BUDGET_OPEN,
    BUDGET_RESIDUAL,
    OFF_CONTACT,
    Point,
    PointOptions,
    SweepSpec,
)
from ddxval.errors import ParameterError
from ddxval.files import atomic_file
from ddxval.simulator import Failure

POINTS = "points"
CHUNK_GLOB = "*.parquet"
"""Every Parquet file of ``points/`` is taken for a chunk until checked (``SweepStore``)."""
QUARANTINE = "quarantine"
FORMAT = "ddxval-sweep/2"
"""The store's format: 2 added the budget's uncertainty and open cause (a store of format 1
is set aside and its points run again)."""
Row = dict[str, object]


def row_schema(spec: SweepSpec, simulators: Sequence[str], reference: str) -> pa.Schema:
    """The columns of a sweep's rows (module docstring), in order."""
    fields = [pa.field("hash", pa.string()), pa.field("point", pa.int64()),
              pa.field("name", pa.string())]  # fmt: skip
    for axis in spec.grid:
        fields.append(pa.field(axis.name, _axis_type(axis.values)))
    fields += [pa.field(axis.name, pa.float64()) for axis in spec.random_axes]
    fields += [pa.field("failed", pa.bool_()), pa.field("failure", pa.string())]
    compared = [simulator for simulator in simulators if simulator != reference]
    for simulator in compared:
        fields += [pa.field(f"{simulator}.{m}", pa.float64()) for m in (*spec.metrics, OFF_CONTACT)]
        fields.append(pa.field(f"{simulator}.not_applicable", pa.string()))
    for first, second in simulator_pairs(compared):
        fields += [pa.field(f"{pair_key(first, second)}.{m}", pa.float64()) for m in spec.metrics]
    if spec.uncertainty:
        for simulator in simulators:
            fields += [pa.field(f"{simulator}.uncertainty.{m}", pa.float64())
                       for m in spec.metrics]  # fmt: skip
    if spec.budget:
        fields += [pa.field(f"budget.{name}", pa.float64())
                   for name in ("residual_m", "tolerance_m", "uncertainty_m", "divergence_m",
                                "open")]  # fmt: skip
        fields += [pa.field("budget.closed", pa.bool_()),
                   pa.field("budget.open_cause", pa.string())]  # fmt: skip
    fields.append(pa.field("wall_s", pa.float64()))
    fields += [pa.field(f"{simulator}.wall_s", pa.float64()) for simulator in simulators]
    return pa.schema(fields, metadata={"ddxval": json.dumps({"format": FORMAT,
                                                              "sweep": spec.name})})  # fmt: skip


def _axis_type(values: Sequence[object]) -> pa.DataType:
    """The column type of a grid axis: text, booleans, integers (an integer option) or floats."""
    if any(isinstance(v, str) for v in values):
        return pa.string()
    if all(isinstance(v, bool) for v in values):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in values):
        return pa.int64()
    return pa.float64()


def metric_column(simulator: str, metric: str) -> str:
    """The column of ``metric`` (or a budget's, ``BUDGET_RESIDUAL``, ``BUDGET_OPEN``) for
    ``simulator`` vs the reference."""
    budget = {BUDGET_RESIDUAL: "budget.residual_m", BUDGET_OPEN: "budget.open"}
    return budget.get(metric, f"{simulator}.{metric}")


def off_contact_share(trajectory: object) -> float:
    """The larger of the wheels' mean shares of time off the floor (``off_contact1``, ``2``
    extras, each sample's share of the interval to the next), NaN without them."""
    extras = getattr(trajectory, "extras", {})
    shares = [float(np.mean(extras[key][:-1])) for key in ("off_contact1", "off_contact2")
              if key in extras]  # fmt: skip
    return max(shares) if shares else math.nan


def _base_row(point: Point) -> Row:
    return {"hash": point.hash, "point": point.index,
            "name": point.scenario.name if point.scenario else "", **point.coordinates}  # fmt: skip


def failed_row(point: Point, message: str, schema: pa.Schema) -> Row:
    """The row of a point that has no results: NaN metrics, ``failed`` and its message."""
    row: Row = {name: math.nan for name in schema.names if schema.field(name).type == pa.float64()}
    row |= _base_row(point) | {"failed": True, "failure": message}
    return row


def result_row(
    point: Point,
    result: ScenarioResult,
    spec: PointOptions,
    wall_s: float,
    simulator_wall_s: Mapping[str, float],
    schema: pa.Schema,
) -> Row:
    """The row of a point from its suite result (module docstring)."""
    row = failed_row(point, "", schema) | {"failed": bool(result.failures)}
    problems = [str(failure) for failure in result.failures]
    for name, run in result.runs.items():
        if isinstance(run.convergence, Failure):
            problems.append(f"uncertainty run: {run.convergence}")
        if spec.uncertainty:
            for metric in spec.metrics:
                row[f"{name}.uncertainty.{metric}"] = float(run.uncertainty.get(metric, math.nan))
    row["failure"] = "\n".join(problems)
    for name, comparison in result.comparisons.items():
        for metric in spec.metrics:
            row[f"{name}.{metric}"] = float(comparison.metrics[metric])
        reasons = {k: v for k, v in comparison.not_applicable.items() if k in spec.metrics}
        row[f"{name}.not_applicable"] = json.dumps(reasons, sort_keys=True) if reasons else ""
        row[f"{name}.{OFF_CONTACT}"] = off_contact_share(result.trajectory(name))
    for pair in result.pairs:
        for metric in spec.metrics:
            row[f"{pair.key}.{metric}"] = float(pair.metrics[metric])
    budget = result.budget
    if spec.budget and budget is not None:
        row |= {"budget.residual_m": budget.residual_m, "budget.tolerance_m": budget.tolerance_m,
                "budget.uncertainty_m": budget.uncertainty_m,
                "budget.divergence_m": math.hypot(*budget.divergence_m),
                "budget.closed": budget.closed, "budget.open_cause": budget.largest_open_cause,
                "budget.open": float(not budget.closed)}  # fmt: skip
    elif spec.budget:
        row |= {"budget.closed": None, "budget.open_cause": ""}
    row["wall_s"] = wall_s
    for name, seconds in simulator_wall_s.items():
        row[f"{name}.wall_s"] = seconds
    return row


class SweepStore:
    """The Parquet rows of one sweep under ``directory`` (module docstring).

    A file of ``points/`` that is not a chunk of this sweep (not Parquet, damaged, of another
    sweep or of another design: its columns differ from ``schema``) is never read as one:
    ``unusable`` names it and why, ``set_aside`` moves it to ``points/quarantine/`` (its
    points are then run again), so nothing is lost and nothing foreign is mixed in.
    """

    def __init__(self, directory: str | Path, schema: pa.Schema | None = None) -> None:
        self.directory = Path(directory)
        self.points = self.directory / POINTS
        self.schema = schema
        self._checked: dict[tuple[Path, int, int], str] = {}

    def _chunk_files(self) -> list[Path]:
        return sorted(self.points.glob(CHUNK_GLOB)) if self.points.is_dir() else []

    def problem(self, path: Path) -> str:
        """Why ``path`` is not a chunk of this sweep ("" if it is one); each file read once."""
        stat = path.stat()
        key = (path, stat.st_mtime_ns, stat.st_size)
        if key not in self._checked:
            self._checked[key] = self._problem(path)
        return self._checked[key]

    def _problem(self, path: Path) -> str:
        try:
            schema = pq.read_schema(path)
            meta = json.loads((schema.metadata or {}).get(b"ddxval", b"null"))
            pq.read_table(path, columns=["hash", "failed"])
        except (OSError, pa.ArrowException, ValueError, KeyError) as error:
            return f"not a Parquet file with hash and failed columns ({type(error).__name__})"
        if not isinstance(meta, dict) or meta.get("format") != FORMAT:
            return f"no {FORMAT} metadata (not written by ddxval sweep)"
        if self.schema is None:
            return ""
        wanted = json.loads(self.schema.metadata[b"ddxval"])["sweep"]
        if meta.get("sweep") != wanted:
            return f"a chunk of sweep {meta.get('sweep')!r}, not of {wanted!r}"
        if not schema.remove_metadata().equals(self.schema.remove_metadata()):
            return "its columns are not this design's (axes, metrics or options changed)"
        return ""

    def files(self) -> list[Path]:
        """The chunk files of this sweep, in name order (temporary files of a killed run and
        ``unusable`` files excluded)."""
        return [path for path in self._chunk_files() if not self.problem(path)]

    def unusable(self) -> list[tuple[Path, str]]:
        """Files of ``points/`` that are not chunks of this sweep, and why."""
        found = [(path, self.problem(path)) for path in self._chunk_files()]
        return [(path, why) for path, why in found if why]

    def set_aside(self) -> list[tuple[Path, str]]:
        """Move ``unusable`` files to ``points/quarantine/`` (only while holding the lock);
        returns where each went and why."""
        moved = []
        for path, why in self.unusable():
            target = self.points / QUARANTINE / path.name
            target.parent.mkdir(exist_ok=True)
            os.replace(path, target)
            moved.append((target, why))
        return moved

    def hashes(self) -> list[str]:
        """The point hash of every stored row (a point written twice would appear twice)."""
        return [h for path in self.files() for h in pq.read_table(path, columns=["hash"])
                .column("hash").to_pylist()]  # fmt: skip

    def write(self, rows: Sequence[Row], schema: pa.Schema) -> Path:
        """One chunk of rows, atomically; returns its file."""
        digest = hashlib.sha256("".join(str(r["hash"]) for r in rows).encode()).hexdigest()
        path = self.points / f"chunk-{digest[:20]}.parquet"
        table = pa.Table.from_pylist(list(rows), schema=schema)
        with atomic_file(path) as tmp:
            pq.write_table(table, tmp, compression="zstd")
        return path

    def read(self, columns: Sequence[str] | None = None) -> pa.Table:
        """Every stored row (``columns`` only, if given), in file order.

        Raises:
            ParameterError: naming a chunk file that cannot be read after all.
        """
        tables = []
        for path in self.files():
            try:
                tables.append(pq.read_table(path, columns=list(columns) if columns else None))
            except (OSError, pa.ArrowException) as error:
                allowed = "a whole Parquet file (move it aside; its points run again)"
                raise ParameterError("chunk file", str(path), allowed, str(path)) from error
        if not tables:
            raise FileNotFoundError(2, "no results yet: run the sweep first", str(self.points))
        return pa.concat_tables(tables, promote_options="none")

    def remove_partial_files(self) -> int:
        """Delete temporary files a killed run left (only while holding the lock)."""
        stale = list(self.points.glob(".chunk-*.tmp")) if self.points.is_dir() else []
        for path in stale:
            path.unlink(missing_ok=True)
        return len(stale)

    @contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the store's lock (released by the system even if the process is killed)."""
        self.points.mkdir(parents=True, exist_ok=True)
        # "a": opening must not empty the file of a run that holds the lock
        with open(self.directory / ".lock", "a") as handle:
            try:
                fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError as error:
                raise BlockingIOError(
                    error.errno, "another run is writing this sweep", str(self.directory)
                ) from error
            handle.truncate(0)
            handle.write(str(os.getpid()))
            handle.flush()
            try:
                yield
            finally:
                fcntl.flock(handle, fcntl.LOCK_UN)
