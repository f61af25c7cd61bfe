"""The results bundle: one run of the suite on disk, so that checking, recording and reporting
read it instead of simulating again.

Layout of a bundle directory::

    results.json                 every scenario (as its scenario-file table), every run's
                                 status, failure and solver facts, every metric with both
                                 numerical uncertainties, unit and verdict, the same between
                                 every two simulators other than the reference ("pairs",
                                 with three or more), every budget, the other simulators'
                                 own explanations ("explanations", by simulator), checks,
                                 each scenario's content hash and, where its results came
                                 from the result cache, which run computed them
                                 ("reused_from")
    trajectories/<scenario>/<simulator>.parquet            the trajectory of each run
    trajectories/<scenario>/<simulator>.converged.parquet  its converged estimate
    trajectories/<scenario>/reference_aligned.parquet       the budget's fully aligned reference

A trajectory file has a column ``t`` and one per series and extra (SI units, see
``ddxval.trajectory``), and its simulator, scenario and solver facts in the file's metadata.
``write_bundle`` builds the whole directory under a temporary name beside the target and renames
it into place (``ddxval.files.atomic_directory``), so a crash leaves the previous bundle as it
was; ``read_bundle`` checks every scenario again with the scenario-file rules.

A result-cache entry (``entry_bytes``, ``read_entry``) is one scenario's part of a bundle in
one zip archive: its record and its trajectory files, with the run that computed it.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import numbers
import time
import uuid
import weakref
import zipfile
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.compare.inputs.scenario_file import scenario_from_table, scenario_table
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.results import (
    BUNDLE_ID,
    VERDICT_RULE,
    Check,
    Comparison,
    PairComparison,
    Reuse,
    Run,
    ScenarioResult,
    SuiteResult,
    verdict,
)
from ddxval.compare.simulators import HOW_TO_LOAD, registered
from ddxval.errors import ParameterError
from ddxval.explanation import ExplainedStep, Explanation
from ddxval.files import atomic_directory, write_bytes_atomically
from ddxval.simulator import Convergence, Failure
from ddxval.trajectory import SERIES, Trajectory

FORMAT = "ddxval-bundle/1"
RESULTS = "results.json"
TRAJECTORIES = "trajectories"


def json_value(value: object) -> object:
    """A JSON-safe value: numpy numbers become Python ones, NaN and infinities null."""
    if isinstance(value, str | bool) or value is None:
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        number = float(value)
        return number if math.isfinite(number) else None
    if isinstance(value, Mapping):
        return {str(k): json_value(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_value(v) for v in value]
    raise TypeError(f"no JSON form for {value!r}")


def _number(value: object) -> float:
    return math.nan if value is None else float(value)  # type: ignore[arg-type]


def _pair(values: object) -> tuple[float, float]:
    x, y = values  # type: ignore[misc]
    return float(x), float(y)


# -- trajectories ---------------------------------------------------------------------------


_ENCODED: dict[int, bytes] = {}
"""The Parquet bytes of each live trajectory object that was read from them or encoded to
them (by ``id``, dropped when the object goes): a run writes each trajectory twice, into its
cache entry and its bundle, and a reused one was read from its entry; each is encoded once."""


def _remember(trajectory: Trajectory, data: bytes) -> None:
    key = id(trajectory)
    if key not in _ENCODED:
        weakref.finalize(trajectory, _ENCODED.pop, key, None)
    _ENCODED[key] = data


def trajectory_bytes(trajectory: Trajectory) -> bytes:
    """A trajectory as Parquet (zstd), columns t, series, extras; facts in the metadata."""
    known = _ENCODED.get(id(trajectory))
    if known is not None:
        return known
    columns = {"t": trajectory.t} | {name: trajectory.series(name) for name in SERIES}
    columns |= dict(trajectory.extras)
    table = pa.table(columns)
    meta = {
        "simulator": trajectory.simulator,
        "scenario": trajectory.scenario,
        "extras": list(trajectory.extras),
        "info": json_value(trajectory.info),
    }
    table = table.replace_schema_metadata({"ddxval": json.dumps(meta)})
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    data = sink.getvalue().to_pybytes()
    _remember(trajectory, data)
    return data


# -- writing --------------------------------------------------------------------------------


def _convergence_record(estimate: Convergence | Failure | None, path: str | None) -> object:
    if estimate is None:
        return None
    if isinstance(estimate, Failure):
        return {"failure": _failure_record(estimate)}
    return {"method": estimate.method, "uncertainty_m": estimate.uncertainty_m,
            "info": dict(estimate.info), "trajectory": path}  # fmt: skip


def _failure_record(failure: Failure) -> dict[str, object]:
    return {"simulator": failure.simulator, "scenario": failure.scenario,
            "time_s": failure.time_s, "message": failure.message}  # fmt: skip


def _budget_record(budget: Budget, path: str) -> dict[str, object]:
    steps = [
        {
            "name": s.name,
            "cause": s.cause,
            "predicted_m": s.predicted_m,
            "modelled_m": s.modelled_m,
            "remaining_m": s.remaining_norm_m,
            "remaining_along_m": s.remaining_along_m,
            "remaining_cross_m": s.remaining_cross_m,
            "heading_gap_rad": s.heading_gap_rad,
            "predicted_shift_m": None if s.predicted_shift_m is None else list(s.predicted_shift_m),
            "modelled_shift_m": list(s.modelled_shift_m),
            "remaining_vector_m": list(s.remaining_m),
            "prediction_error": s.prediction_error,
            "prediction_checked": s.prediction_checked,
        }
        for s in budget.steps
    ]
    return {
        "role": budget.role,
        "divergence_m": list(budget.divergence_m),
        "steps": steps,
        "residual_m": budget.residual_m,
        "residual_max_m": budget.residual_max_m,
        "extrapolation_uncertainty_m": budget.uncertainty_m,
        "tolerance_m": budget.tolerance_m,
        "closed": budget.closed,
        "unexplained_settings": list(budget.unexplained),
        "aligned_trajectory": path,
    }


def _explanation_record(explained: Explanation | Failure) -> dict[str, object]:
    if isinstance(explained, Failure):
        return {"failure": _failure_record(explained)}
    steps = [{"name": s.name, "cause": s.cause, "shift_m": list(s.shift_m)}
             for s in explained.steps]  # fmt: skip
    return {
        "method": explained.method,
        "divergence_m": list(explained.divergence_m),
        "steps": steps,
        "uncertainty_m": explained.uncertainty_m,
        "left_out": explained.left_out,
        "residual_m": explained.residual_m,
        "tolerance_m": explained.tolerance_m,
        "closed": explained.closed,
    }


def check_record(check: Check) -> dict[str, object]:
    return {"scenario": check.scenario, "simulator": check.simulator, "name": check.name,
            "kind": check.kind, "passed": check.passed, "message": check.message}  # fmt: skip


def _metrics_record(
    item: ScenarioResult,
    simulators: tuple[str, str],
    metrics: Mapping[str, float],
    reasons: Mapping[str, str],
    roles: tuple[str, str],
) -> dict[str, object]:
    """Each metric between two runs of ``item``: value, both runs' own uncertainty (under
    ``<role>_uncertainty``), unit, verdict, and why it does not apply."""
    table: dict[str, object] = {}
    for key, value in metrics.items():
        own = [item.uncertainty(simulator, key) for simulator in simulators]
        reason = reasons.get(key)
        table[key] = {
            "value": value,
            f"{roles[0]}_uncertainty": own[0],
            f"{roles[1]}_uncertainty": own[1],
            "unit": METRICS[key].unit if key in METRICS else "",
            "verdict": verdict(value, own, reason),
            "not_applicable": reason,
        }
    return table


def _scenario_record(item: ScenarioResult, files: dict[str, Trajectory]) -> dict[str, object]:
    name = item.scenario.name
    runs: dict[str, object] = {}
    for simulator, run in item.runs.items():
        path = converged_path = None
        if run.trajectory is not None:
            path = f"{TRAJECTORIES}/{name}/{simulator}.parquet"
            files[path] = run.trajectory
        if isinstance(run.convergence, Convergence):
            converged_path = f"{TRAJECTORIES}/{name}/{simulator}.converged.parquet"
            files[converged_path] = run.convergence.converged
        runs[simulator] = {
            "status": "ok" if run.ok else "failed",
            "failure": None if run.failure is None else _failure_record(run.failure),
            "trajectory": path,
            "info": dict(run.trajectory.info) if run.trajectory is not None else {},
            "convergence": _convergence_record(run.convergence, converged_path),
            "uncertainty": dict(run.uncertainty),
        }
    comparisons: dict[str, object] = {}
    for simulator, comparison in item.comparisons.items():
        table = _metrics_record(item, (item.reference, simulator), comparison.metrics,
                                comparison.not_applicable, ("reference", "simulator"))  # fmt: skip
        comparisons[simulator] = {"metrics": table}
    pairs = [{"simulators": [pair.first, pair.second],
              "metrics": _metrics_record(item, (pair.first, pair.second), pair.metrics,
                                         pair.not_applicable, ("first", "second"))}
             for pair in item.pairs]  # fmt: skip
    budget = None
    if item.budget is not None:
        path = f"{TRAJECTORIES}/{name}/reference_aligned.parquet"
        files[path] = item.budget.aligned
        budget = _budget_record(item.budget, path)
    explanations = {simulator: _explanation_record(explained)
                    for simulator, explained in item.explanations.items()}  # fmt: skip
    reused = None
    if item.reused is not None:
        reused = {"computed_by": item.reused.computed_by, "computed_at": item.reused.computed_at}
    return {"scenario": scenario_table(item.scenario), "runs": runs,
            "comparisons": comparisons, "pairs": pairs, "budget": budget,
            "explanations": explanations, "content_hash": item.content_hash,
            "reused_from": reused}  # fmt: skip


def results_document(result: SuiteResult, files: dict[str, Trajectory]) -> dict[str, object]:
    """The content of results.json; the trajectories it names are added to ``files``."""
    checks = {item.scenario.name: [] for item in result.scenarios}
    for check in result.checks:
        checks.setdefault(check.scenario, []).append(check_record(check))
    scenarios = []
    for item in result.scenarios:
        record = _scenario_record(item, files)
        record["checks"] = checks[item.scenario.name]
        record["passed"] = not item.failures and all(c["passed"] for c in record["checks"])
        scenarios.append(record)
    return {
        "format": FORMAT,
        "info": dict(result.info),
        "reference": result.reference,
        "simulators": list(result.simulators),
        "verdict_rule": VERDICT_RULE,
        "passed": all(s["passed"] for s in scenarios),
        "scenarios": scenarios,
        "checks": [check_record(c) for c in result.checks],
    }


def _json_bytes(document: object) -> bytes:
    return (json.dumps(json_value(document), indent=2, allow_nan=False) + "\n").encode()


def new_bundle_id() -> str:
    """A new bundle id (``BUNDLE_ID``): 16 random hex digits."""
    return uuid.uuid4().hex[:16]


def with_bundle_id(result: SuiteResult, bundle_id: str | None = None) -> SuiteResult:
    """``result`` with ``bundle_id`` (default: a new one) in its ``info`` (``BUNDLE_ID``)."""
    return dataclasses.replace(result, info={**result.info,
                                             BUNDLE_ID: bundle_id or new_bundle_id()})  # fmt: skip


def write_bundle(result: SuiteResult, directory: str | Path) -> Path:
    """Write ``result`` as a bundle at ``directory`` (replacing any earlier one); its path.
    A result without a bundle id gets one (``with_bundle_id``)."""
    directory = Path(directory)
    if BUNDLE_ID not in result.info:
        result = with_bundle_id(result)
    with atomic_directory(directory) as built:
        files: dict[str, Trajectory] = {}
        document = results_document(result, files)
        for relative, trajectory in files.items():
            write_bytes_atomically(built / relative, trajectory_bytes(trajectory))
        write_bytes_atomically(built / RESULTS, _json_bytes(document))
    return directory


def write_checks(directory: str | Path, result: SuiteResult) -> Path:
    """Store ``result.checks`` (and the pass/fail they imply) in the bundle's results.json."""
    directory = Path(directory)
    document = json.loads((directory / RESULTS).read_text(encoding="utf-8"))
    refreshed = results_document(result, {})
    for old, new in zip(document["scenarios"], refreshed["scenarios"], strict=True):
        old["checks"], old["passed"] = new["checks"], new["passed"]
    document["checks"], document["passed"] = refreshed["checks"], refreshed["passed"]
    write_bytes_atomically(directory / RESULTS, _json_bytes(document))
    return directory / RESULTS


# -- one scenario as a cache entry ---------------------------------------------------------

ENTRY_FORMAT = "ddxval-cache-entry/1"
ENTRY_RECORD = "entry.json"


def entry_bytes(item: ScenarioResult, simulators: Sequence[str], computed_by: str) -> bytes:
    """One scenario's results as an entry of the result cache: a zip archive (stored: the
    Parquet files are compressed already) of ``entry.json`` (its record as results.json holds
    it, the run's simulators, who computed it and when) and its trajectory files as a bundle
    names them."""
    files: dict[str, Trajectory] = {}
    record = _scenario_record(dataclasses.replace(item, reused=None), files)
    document = {"format": ENTRY_FORMAT, "reference": item.reference,
                "simulators": list(simulators), "computed_by": computed_by,
                "computed_at": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                "scenario": record}  # fmt: skip
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_STORED) as archive:
        archive.writestr(ENTRY_RECORD, _json_bytes(document))
        for relative, trajectory in files.items():
            archive.writestr(relative, trajectory_bytes(trajectory))
    return buffer.getvalue()


# -- reading --------------------------------------------------------------------------------
#
# Every value is checked as it is read: a bundle that is damaged or edited by hand is refused
# with one ParameterError naming the file and the field (``scenarios[2].runs.mujoco.trajectory``)
# and what belongs there, never a KeyError or TypeError from deep inside.

Kind = tuple[str, type | tuple[type, ...]]
Files = Callable[[str], Trajectory]
"""Reads the trajectory file at a path relative to the bundle (or within a cache entry)."""
TABLE: Kind = ("a table", dict)
LIST: Kind = ("an array", list)
TEXT: Kind = ("a string", str)
FLAG: Kind = ("true or false", bool)
MISSING = object()


class _Reader:
    """Typed access to results.json, each error naming the file and the field's path."""

    def __init__(self, where: str) -> None:
        self.where = where

    def refuse(self, field: str, value: object, allowed: str) -> ParameterError:
        shown = value if not isinstance(value, dict | list) else type(value).__name__
        return ParameterError(field, shown, allowed, self.where)

    def get(self, table: Mapping[str, object], key: str, kind: Kind, field: str,
            default: object = MISSING, optional: bool = False) -> object:  # fmt: skip
        """``table[key]`` of ``kind`` (or None when ``optional``); ``default`` if absent."""
        path = f"{field}.{key}" if field else key
        if key not in table:
            if default is MISSING:
                raise self.refuse(path, None, f"{kind[0]} (required)")
            return default
        value = table[key]
        if value is None and optional:
            return None
        if not isinstance(value, kind[1]) or (kind[1] is not bool and isinstance(value, bool)):
            raise self.refuse(path, value, kind[0] + (" or null" if optional else ""))
        return value

    def number(self, table: Mapping[str, object], key: str, field: str) -> float:
        """A number or null (NaN), as json_value wrote it."""
        path = f"{field}.{key}" if field else key
        value = table.get(key, MISSING)
        if value is MISSING:
            raise self.refuse(path, None, "a number or null (required)")
        if value is None:
            return math.nan
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise self.refuse(path, value, "a number or null")
        return float(value)

    def pair(self, table: Mapping[str, object], key: str, field: str) -> tuple[float, float]:
        values = self.get(table, key, LIST, field)
        path = f"{field}.{key}"
        if len(values) != 2 or not all(  # type: ignore[arg-type]
            isinstance(v, int | float) and not isinstance(v, bool) for v in values  # type: ignore[union-attr]
        ):
            raise self.refuse(path, values, "an array of two numbers")
        return _pair(values)

    def tables(self, table: Mapping[str, object], key: str, field: str,
               default: object = MISSING) -> dict[str, dict]:  # fmt: skip
        """A table of tables (runs by simulator, metrics by name...); ``default`` if absent."""
        inner = self.get(table, key, TABLE, field, default=default)
        for name, value in inner.items():  # type: ignore[union-attr]
            if not isinstance(value, dict):
                raise self.refuse(f"{field}.{key}.{name}", value, "a table")
        return inner  # type: ignore[return-value]

    def trajectory(self, files: Files, table: Mapping[str, object], key: str,
                   field: str) -> Trajectory:  # fmt: skip
        relative = str(self.get(table, key, TEXT, field))
        if Path(relative).is_absolute() or ".." in Path(relative).parts:
            raise self.refuse(f"{field}.{key}", relative, "a path inside the bundle")
        return files(relative)


def read_trajectory(path: Path, data: bytes | None = None) -> Trajectory:
    """A trajectory written by ``trajectory_bytes``: the file at ``path``, or ``data`` (the
    bytes of such a file, ``path`` naming it in messages).

    Raises:
        ParameterError: naming the file (and the column or metadata field), if it is missing,
            not such a Parquet file, or lacks a column or a metadata field.
    """
    where = str(path)
    try:
        table = pq.read_table(path if data is None else pa.BufferReader(data))
    except (OSError, pa.ArrowException) as error:
        allowed = "a trajectory Parquet file written by ddxval run"
        raise ParameterError("trajectory", where, allowed, where) from error
    raw = (table.schema.metadata or {}).get(b"ddxval")
    try:
        meta = json.loads(raw) if raw is not None else None
    except ValueError:
        meta = None
    if not isinstance(meta, dict):
        raise ParameterError("metadata", None, "the ddxval metadata of a trajectory file", where)
    facts = _Reader(where)
    simulator = facts.get(meta, "simulator", TEXT, "metadata")
    scenario = facts.get(meta, "scenario", TEXT, "metadata")
    extras = facts.get(meta, "extras", LIST, "metadata")
    info = facts.get(meta, "info", TABLE, "metadata")
    for name in ["t", *SERIES, *extras]:  # type: ignore[misc]
        if not isinstance(name, str) or name not in table.column_names:
            allowed = "every column: t, " + ", ".join(SERIES) + " and the extras named"
            raise ParameterError(f"column {name!r}", "missing", allowed, where)
    try:
        columns = {name: table.column(name).to_numpy().astype(float)
                   for name in table.column_names}  # fmt: skip
        trajectory = Trajectory(
            simulator=simulator,  # type: ignore[arg-type]
            scenario=scenario,  # type: ignore[arg-type]
            t=columns["t"],
            extras={name: columns[name] for name in extras},  # type: ignore[union-attr]
            info={k: v for k, v in info.items() if v is not None},  # type: ignore[union-attr]
            **{name: columns[name] for name in SERIES},
        )
    except (ValueError, TypeError, pa.ArrowException) as error:
        reason = str(error).splitlines()[0] if str(error) else type(error).__name__
        raise ParameterError("data", reason, "finite samples on increasing times", where) from error
    if data is not None:
        _remember(trajectory, data)
    return trajectory


def _failure(read: _Reader, record: Mapping[str, object], field: str) -> Failure:
    return Failure(str(read.get(record, "simulator", TEXT, field)),
                   str(read.get(record, "scenario", TEXT, field)),
                   read.number(record, "time_s", field),
                   str(read.get(record, "message", TEXT, field)))  # fmt: skip


def _run(read: _Reader, files: Files, simulator: str, record: Mapping[str, object],
         field: str) -> Run:  # fmt: skip
    trajectory = None
    if read.get(record, "trajectory", TEXT, field, default=None, optional=True):
        trajectory = read.trajectory(files, record, "trajectory", field)
    failure_record = read.get(record, "failure", TABLE, field, default=None, optional=True)
    failure = _failure(read, failure_record, f"{field}.failure") if failure_record else None  # type: ignore[arg-type]
    estimate: Convergence | Failure | None = None
    convergence = read.get(record, "convergence", TABLE, field, default=None, optional=True)
    where = f"{field}.convergence"
    if isinstance(convergence, dict):
        if "failure" in convergence:
            inner = read.get(convergence, "failure", TABLE, where)
            estimate = _failure(read, inner, f"{where}.failure")  # type: ignore[arg-type]
        else:
            info = read.get(convergence, "info", TABLE, where)
            estimate = Convergence(
                method=str(read.get(convergence, "method", TEXT, where)),
                converged=read.trajectory(files, convergence, "trajectory", where),
                uncertainty_m=read.number(convergence, "uncertainty_m", where),
                info={k: v for k, v in info.items() if v is not None},  # type: ignore[union-attr]
            )
    table = read.get(record, "uncertainty", TABLE, field, default={})
    uncertainty = {k: read.number(table, k, f"{field}.uncertainty") for k in table}  # type: ignore[union-attr, arg-type]
    return Run(simulator, trajectory, failure, estimate, uncertainty)


def _budget(read: _Reader, files: Files, name: str, record: Mapping[str, object],
            field: str) -> Budget:  # fmt: skip
    steps = []
    for i, s in enumerate(read.get(record, "steps", LIST, field)):  # type: ignore[arg-type]
        where = f"{field}.steps[{i}]"
        if not isinstance(s, dict):
            raise read.refuse(where, s, "a table")
        predicted = s.get("predicted_shift_m")
        steps.append(BudgetStep(
            name=str(read.get(s, "name", TEXT, where)),
            predicted_shift_m=None if predicted is None
            else read.pair(s, "predicted_shift_m", where),
            modelled_shift_m=read.pair(s, "modelled_shift_m", where),
            remaining_m=read.pair(s, "remaining_vector_m", where),
            remaining_along_m=read.number(s, "remaining_along_m", where),
            remaining_cross_m=read.number(s, "remaining_cross_m", where),
            heading_gap_rad=read.number(s, "heading_gap_rad", where),
        ))  # fmt: skip
    unexplained = read.get(record, "unexplained_settings", LIST, field, default=[])
    if not all(isinstance(setting, str) for setting in unexplained):  # type: ignore[union-attr]
        raise read.refuse(f"{field}.unexplained_settings", unexplained, "an array of strings")
    return Budget(
        scenario=name,
        role=str(read.get(record, "role", TEXT, field)),
        divergence_m=read.pair(record, "divergence_m", field),
        steps=tuple(steps),
        residual_max_m=read.number(record, "residual_max_m", field),
        uncertainty_m=read.number(record, "extrapolation_uncertainty_m", field),
        aligned=read.trajectory(files, record, "aligned_trajectory", field),
        unexplained=tuple(unexplained),  # type: ignore[arg-type]
    )


def _explanation(read: _Reader, simulator: str, record: Mapping[str, object],
                 field: str) -> Explanation | Failure:  # fmt: skip
    if "failure" in record:
        return _failure(read, read.get(record, "failure", TABLE, field), f"{field}.failure")  # type: ignore[arg-type]
    steps = []
    for i, s in enumerate(read.get(record, "steps", LIST, field)):  # type: ignore[arg-type]
        where = f"{field}.steps[{i}]"
        if not isinstance(s, dict):
            raise read.refuse(where, s, "a table")
        steps.append(ExplainedStep(str(read.get(s, "name", TEXT, where)),
                                   str(read.get(s, "cause", TEXT, where)),
                                   read.pair(s, "shift_m", where)))  # fmt: skip
    return Explanation(
        simulator=simulator,
        method=str(read.get(record, "method", TEXT, field)),
        divergence_m=read.pair(record, "divergence_m", field),
        steps=tuple(steps),
        uncertainty_m=read.number(record, "uncertainty_m", field),
        left_out=str(read.get(record, "left_out", TEXT, field, default="")),
    )


def _check(read: _Reader, record: object, field: str) -> Check:
    if not isinstance(record, dict):
        raise read.refuse(field, record, "a table")
    text = {key: str(read.get(record, key, TEXT, field))
            for key in ("scenario", "simulator", "name", "kind", "message")}  # fmt: skip
    passed = bool(read.get(record, "passed", FLAG, field))
    return Check(text["scenario"], text["simulator"], text["name"], text["kind"], passed,
                 text["message"])  # fmt: skip


def _metrics(read: _Reader, record: Mapping[str, object],
             where: str) -> tuple[dict[str, float], dict[str, str]]:  # fmt: skip
    """The values and not-applicable reasons of a ``_metrics_record``."""
    metrics, reasons = {}, {}
    for key, entry in read.tables(record, "metrics", where).items():
        metrics[key] = read.number(entry, "value", f"{where}.metrics.{key}")
        reason = read.get(entry, "not_applicable", TEXT, f"{where}.metrics.{key}",
                          default=None, optional=True)  # fmt: skip
        if reason:
            reasons[key] = reason
    return metrics, reasons


def _pairs(read: _Reader, record: Mapping[str, object], runs: set[str],
           field: str) -> tuple[PairComparison, ...]:  # fmt: skip
    """The comparisons between simulators (absent in bundles written before they existed)."""
    pairs = []
    for i, entry in enumerate(read.get(record, "pairs", LIST, field, default=[])):  # type: ignore[arg-type]
        where = f"{field}.pairs[{i}]"
        if not isinstance(entry, dict):
            raise read.refuse(where, entry, "a table")
        names = read.get(entry, "simulators", LIST, where)
        if len(names) != 2 or not all(n in runs for n in names):  # type: ignore[arg-type, union-attr]
            allowed = "two simulators of this scenario's runs"
            raise read.refuse(f"{where}.simulators", names, allowed)
        metrics, reasons = _metrics(read, entry, where)
        pairs.append(PairComparison(str(names[0]), str(names[1]), metrics, reasons))  # type: ignore[index]
    return tuple(pairs)


def _scenario_result(read: _Reader, files: Files, reference: str, record: object,
                     field: str) -> ScenarioResult:  # fmt: skip
    if not isinstance(record, dict):
        raise read.refuse(field, record, "a table (one scenario's results)")
    table = read.get(record, "scenario", TABLE, field)
    scenario = scenario_from_table(f"{read.where}: {field}.scenario", table)  # type: ignore[arg-type]
    field = f"scenarios[{scenario.name}]" if len(scenario.name) <= 40 else field
    runs = {sim: _run(read, files, sim, r, f"{field}.runs.{sim}")
            for sim, r in read.tables(record, "runs", field).items()}  # fmt: skip
    comparisons = {}
    for sim, comparison in read.tables(record, "comparisons", field).items():
        metrics, reasons = _metrics(read, comparison, f"{field}.comparisons.{sim}")
        comparisons[sim] = Comparison(sim, metrics, reasons)
    pairs = _pairs(read, record, set(runs), field)
    budget_record = read.get(record, "budget", TABLE, field, default=None, optional=True)
    budget = None
    if budget_record:
        budget = _budget(read, files, scenario.name, budget_record, f"{field}.budget")  # type: ignore[arg-type]
    explanations = {
        sim: _explanation(read, sim, entry, f"{field}.explanations.{sim}")
        for sim, entry in read.tables(record, "explanations", field, default={}).items()
    }  # absent in bundles written before explanations existed
    content_hash = str(read.get(record, "content_hash", TEXT, field, default=""))
    reused_record = read.get(record, "reused_from", TABLE, field, default=None, optional=True)
    reused = None
    if reused_record is not None:  # absent in bundles written before the result cache
        reused = Reuse(str(read.get(reused_record, "computed_by", TEXT, f"{field}.reused_from")),  # type: ignore[arg-type]
                       str(read.get(reused_record, "computed_at", TEXT, f"{field}.reused_from")))  # type: ignore[arg-type]  # fmt: skip
    return ScenarioResult(scenario, reference, runs, comparisons, budget, pairs, explanations,
                          content_hash, reused)  # fmt: skip


def read_bundle(directory: str | Path) -> SuiteResult:
    """The ``SuiteResult`` a bundle holds (checks included), every field checked.

    Raises:
        ParameterError: naming the bundle's file and the field, if it is missing, not a bundle,
            of another format, or any value of it is missing or of the wrong kind (a
            trajectory file: a column or its metadata).
    """
    directory = Path(directory)
    where = str(directory / RESULTS)
    try:
        document = json.loads((directory / RESULTS).read_text(encoding="utf-8"))
    except FileNotFoundError as error:
        allowed = f"a results bundle directory holding {RESULTS} (ddxval run writes one)"
        raise ParameterError("bundle", str(directory), allowed) from error
    except NotADirectoryError as error:
        raise ParameterError("bundle", str(directory), "a bundle directory, not a file") from error
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ParameterError(RESULTS, "unreadable", "the JSON ddxval run writes", where) from error
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        found = document.get("format") if isinstance(document, dict) else None
        raise ParameterError("format", found, f"{FORMAT!r}", where)
    read = _Reader(where)
    reference = str(read.get(document, "reference", TEXT, ""))
    simulators = read.get(document, "simulators", LIST, "")
    if not all(isinstance(s, str) for s in simulators):  # type: ignore[union-attr]
        raise read.refuse("simulators", simulators, "an array of simulator names")
    for name in simulators:  # type: ignore[union-attr]
        if name not in registered():
            raise ParameterError("simulators", name, HOW_TO_LOAD, where)
    records = read.get(document, "scenarios", LIST, "")

    def files(relative: str) -> Trajectory:
        return read_trajectory(directory / relative)

    scenarios = [_scenario_result(read, files, reference, record, f"scenarios[{i}]")
                 for i, record in enumerate(records)]  # type: ignore[arg-type]  # fmt: skip
    checks = [_check(read, c, f"checks[{i}]")
              for i, c in enumerate(read.get(document, "checks", LIST, "", default=[]))]  # type: ignore[arg-type]  # fmt: skip
    info = read.get(document, "info", TABLE, "")
    return SuiteResult(scenarios, list(simulators), reference, dict(info), checks)  # type: ignore[arg-type]


def read_entry(data: bytes, where: str) -> ScenarioResult:
    """The scenario results of an ``entry_bytes`` entry, every field checked as ``read_bundle``
    checks a bundle's, ``reused`` saying which run computed them and when.

    Raises:
        ParameterError: naming ``where`` (and the field), if it is not such an archive, of
            another format, or any value of it is missing or of the wrong kind.
    """
    try:
        archive = zipfile.ZipFile(io.BytesIO(data))
        document = json.loads(archive.read(ENTRY_RECORD).decode("utf-8"))
    except (zipfile.BadZipFile, KeyError, UnicodeDecodeError, ValueError) as error:
        allowed = f"a zip archive holding {ENTRY_RECORD} (the result cache writes one)"
        raise ParameterError("entry", type(error).__name__, allowed, where) from error
    if not isinstance(document, dict) or document.get("format") != ENTRY_FORMAT:
        found = document.get("format") if isinstance(document, dict) else None
        raise ParameterError("format", found, f"{ENTRY_FORMAT!r}", where)
    read = _Reader(where)

    def files(relative: str) -> Trajectory:
        try:
            content = archive.read(relative)
        except (KeyError, zipfile.BadZipFile) as error:
            raise ParameterError("trajectory", relative, "a whole file of the entry",
                                 where) from error  # fmt: skip
        return read_trajectory(Path(where) / relative, content)

    reference = str(read.get(document, "reference", TEXT, ""))
    item = _scenario_result(read, files, reference, document.get("scenario"), "scenario")
    reused = Reuse(str(read.get(document, "computed_by", TEXT, "")),
                   str(read.get(document, "computed_at", TEXT, "")))  # fmt: skip
    return dataclasses.replace(item, reused=reused)
