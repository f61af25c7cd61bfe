"""The results bundle: one run of the suite on disk, so that checking, recording and reporting
read it instead of simulating again.

Layout of a bundle directory::

    results.json                 every scenario (as its scenario-file table), every run's
                                 status, failure and solver facts, every metric with both
                                 numerical uncertainties, unit and verdict, every budget, checks
    trajectories/<scenario>/<simulator>.parquet            the trajectory of each run
    trajectories/<scenario>/<simulator>.converged.parquet  its converged estimate
    trajectories/<scenario>/reference_aligned.parquet       the budget's fully aligned reference

A trajectory file has a column ``t`` and one per series and extra (SI units, see
``ddxval.trajectory``), and its simulator, scenario and solver facts in the file's metadata.
``write_bundle`` builds the whole directory under a temporary name beside the target and renames
it into place (``ddxval.files.atomic_directory``), so a crash leaves the previous bundle as it
was; ``read_bundle`` checks every scenario again with the scenario-file rules.
"""

from __future__ import annotations

import json
import math
import numbers
from collections.abc import Mapping
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.compare.inputs.scenario_file import scenario_from_table, scenario_table
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.results import (
    VERDICT_RULE,
    Check,
    Comparison,
    Run,
    ScenarioResult,
    SuiteResult,
    verdict,
)
from ddxval.compare.simulators import HOW_TO_LOAD, registered
from ddxval.errors import ParameterError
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


def trajectory_bytes(trajectory: Trajectory) -> bytes:
    """A trajectory as Parquet (zstd), columns t, series, extras; facts in the metadata."""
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
    return sink.getvalue().to_pybytes()


def read_trajectory(path: Path) -> Trajectory:
    """A trajectory written by ``trajectory_bytes``.

    Raises:
        ParameterError: naming the file, if it is missing or not such a Parquet file.
    """
    try:
        table = pq.read_table(path)
        meta = json.loads(table.schema.metadata[b"ddxval"])
    except (OSError, pa.ArrowException, KeyError, TypeError, ValueError) as error:
        allowed = "a trajectory Parquet file written by ddxval run"
        raise ParameterError("trajectory", str(path), allowed, str(path)) from error
    data = {name: table.column(name).to_numpy() for name in table.column_names}
    info = {k: v for k, v in meta["info"].items() if v is not None}
    return Trajectory(
        simulator=meta["simulator"],
        scenario=meta["scenario"],
        t=data["t"],
        extras={name: data[name] for name in meta["extras"]},
        info=info,
        **{name: data[name] for name in SERIES},
    )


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
        "aligned_trajectory": path,
    }


def check_record(check: Check) -> dict[str, object]:
    return {"scenario": check.scenario, "simulator": check.simulator, "name": check.name,
            "kind": check.kind, "passed": check.passed, "message": check.message}  # fmt: skip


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
        table: dict[str, object] = {}
        for key, value in comparison.metrics.items():
            ref_unc = item.uncertainty(item.reference, key)
            sim_unc = item.uncertainty(simulator, key)
            reason = comparison.not_applicable.get(key)
            table[key] = {
                "value": value,
                "reference_uncertainty": ref_unc,
                "simulator_uncertainty": sim_unc,
                "unit": METRICS[key].unit if key in METRICS else "",
                "verdict": verdict(value, [ref_unc, sim_unc], reason),
                "not_applicable": reason,
            }
        comparisons[simulator] = {"metrics": table}
    budget = None
    if item.budget is not None:
        path = f"{TRAJECTORIES}/{name}/reference_aligned.parquet"
        files[path] = item.budget.aligned
        budget = _budget_record(item.budget, path)
    return {"scenario": scenario_table(item.scenario), "runs": runs,
            "comparisons": comparisons, "budget": budget}  # fmt: skip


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


def write_bundle(result: SuiteResult, directory: str | Path) -> Path:
    """Write ``result`` as a bundle at ``directory`` (replacing any earlier one); its path."""
    directory = Path(directory)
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


# -- reading --------------------------------------------------------------------------------


def _failure(record: Mapping[str, object]) -> Failure:
    return Failure(str(record["simulator"]), str(record["scenario"]),
                   _number(record["time_s"]), str(record["message"]))  # fmt: skip


def _run(directory: Path, simulator: str, record: Mapping[str, object]) -> Run:
    trajectory = None
    if record.get("trajectory"):
        trajectory = read_trajectory(directory / str(record["trajectory"]))
    failure = _failure(record["failure"]) if record.get("failure") else None  # type: ignore[arg-type]
    estimate: Convergence | Failure | None = None
    convergence = record.get("convergence")
    if isinstance(convergence, Mapping):
        if "failure" in convergence:
            estimate = _failure(convergence["failure"])
        else:
            estimate = Convergence(
                method=str(convergence["method"]),
                converged=read_trajectory(directory / str(convergence["trajectory"])),
                uncertainty_m=_number(convergence["uncertainty_m"]),
                info={k: v for k, v in convergence["info"].items() if v is not None},
            )
    uncertainty = {k: _number(v) for k, v in dict(record.get("uncertainty", {})).items()}
    return Run(simulator, trajectory, failure, estimate, uncertainty)


def _budget(directory: Path, name: str, record: Mapping[str, object]) -> Budget:
    steps = tuple(
        BudgetStep(
            name=str(s["name"]),
            predicted_shift_m=None if s["predicted_shift_m"] is None
            else _pair(s["predicted_shift_m"]),
            modelled_shift_m=_pair(s["modelled_shift_m"]),
            remaining_m=_pair(s["remaining_vector_m"]),
            remaining_along_m=_number(s["remaining_along_m"]),
            remaining_cross_m=_number(s["remaining_cross_m"]),
            heading_gap_rad=_number(s["heading_gap_rad"]),
        )
        for s in record["steps"]  # type: ignore[union-attr]
    )  # fmt: skip
    return Budget(
        scenario=name,
        role=str(record["role"]),
        divergence_m=_pair(record["divergence_m"]),
        steps=steps,
        residual_max_m=_number(record["residual_max_m"]),
        uncertainty_m=_number(record["extrapolation_uncertainty_m"]),
        aligned=read_trajectory(directory / str(record["aligned_trajectory"])),
    )


def read_bundle(directory: str | Path) -> SuiteResult:
    """The ``SuiteResult`` a bundle holds (checks included).

    Raises:
        ParameterError: naming the bundle, if it is missing, not a bundle or of another format.
    """
    directory = Path(directory)
    where = str(directory / RESULTS)
    try:
        document = json.loads((directory / RESULTS).read_text(encoding="utf-8"))
    except FileNotFoundError as error:
        allowed = f"a results bundle directory holding {RESULTS} (ddxval run writes one)"
        raise ParameterError("bundle", str(directory), allowed) from error
    except (UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ParameterError(RESULTS, "unreadable", "the JSON ddxval run writes", where) from error
    if not isinstance(document, dict) or document.get("format") != FORMAT:
        found = document.get("format") if isinstance(document, dict) else None
        raise ParameterError("format", found, f"{FORMAT!r}", where)
    for name in document["simulators"]:
        if name not in registered():
            raise ParameterError("simulators", name, HOW_TO_LOAD, where)
    scenarios = []
    for record in document["scenarios"]:
        table = record["scenario"]
        scenario = scenario_from_table(f"{where}: scenario {table.get('name')!r}", table)
        runs = {sim: _run(directory, sim, r) for sim, r in record["runs"].items()}
        comparisons = {}
        for sim, comparison in record["comparisons"].items():
            metrics = {k: _number(v["value"]) for k, v in comparison["metrics"].items()}
            reasons = {k: v["not_applicable"] for k, v in comparison["metrics"].items()
                       if v.get("not_applicable")}  # fmt: skip
            comparisons[sim] = Comparison(sim, metrics, reasons)
        budget = None
        if record.get("budget"):
            budget = _budget(directory, scenario.name, record["budget"])
        scenarios.append(ScenarioResult(scenario, document["reference"], runs, comparisons,
                                        budget))  # fmt: skip
    checks = [Check(c["scenario"], c["simulator"], c["name"], c["kind"], bool(c["passed"]),
                    c["message"]) for c in document.get("checks", [])]  # fmt: skip
    return SuiteResult(scenarios, list(document["simulators"]), document["reference"],
                       dict(document["info"]), checks)  # fmt: skip
