"""Run scenarios on every simulator and compare them: the suite's one pipeline.

scenarios -> each simulator's batch (a failure is recorded, not raised) -> each simulator's
converged estimate (its numerical uncertainty) -> metrics of every simulator against the
reference, and between every two others (``compare_runs``) -> error budgets of the scenarios
that ask, the twin's (``ddxval.compare.analysis.budget``) and any other simulator's own
(``Simulator.explain``) -> ``SuiteResult``. Checking, recording and reporting read that result
(or a bundle of it on disk, ``ddxval.compare.pipeline.bundle``).

Scenarios that differ only in what a simulator does not read (another simulator's options,
their names) are simulated by it once (``Simulator.run_key``). With a result cache
(``ddxval.compare.pipeline.cache``), a scenario it holds is read back and not simulated at all.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import os
import platform
import subprocess
import time
from collections.abc import Callable, Collection, Hashable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from importlib import metadata
from pathlib import Path

from ddxval.compare.analysis.budget import (
    Budget,
    Prepared,
    adopt,
    budget_work,
    compute_budget,
    prepare_budget,
    prepared,
)
from ddxval.compare.pipeline.cache import ResultCache, scenario_keys
from ddxval.compare.pipeline.metrics import METRICS, divergence
from ddxval.compare.pipeline.results import (
    BUDGETS_INFO,
    BUDGETS_SKIPPED,
    CACHE_INFO,
    CACHE_OFF,
    Comparison,
    PairComparison,
    Run,
    ScenarioResult,
    SuiteResult,
    simulator_pairs,
)
from ddxval.compare.simulators import REFERENCE, TWIN, provenance, registered
from ddxval.explanation import Explanation
from ddxval.forking import can_fork, start_forked
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory

Progress = Callable[[str], None]
VERSIONED_PACKAGES = ("ddxval", "numpy", "scipy", "mujoco", "rerun-sdk", "matplotlib", "pyarrow")
"""Packages whose versions a run records."""


def _deduplicated(
    simulator: Simulator,
    scenarios: Sequence[Scenario],
    work: Callable[[list[Scenario]], list[object]],
) -> list[object]:
    """``work`` on one scenario per distinct ``run_key``, the results handed back to all."""
    keys: list[Hashable] = [simulator.run_key(scenario) for scenario in scenarios]
    unique: dict[Hashable, int] = {}
    for index, key in enumerate(keys):
        unique.setdefault(key, index)
    results = dict(zip(unique, work([scenarios[i] for i in unique.values()]), strict=True))
    return [
        _renamed(results[key], scenario.name) for key, scenario in zip(keys, scenarios, strict=True)
    ]


def _renamed(result: object, name: str) -> object:
    """A result of one scenario handed to another with the same physics: its name changed."""
    if isinstance(result, Trajectory | Failure):
        return dataclasses.replace(result, scenario=name)
    if isinstance(result, Convergence):
        return dataclasses.replace(result, converged=_renamed(result.converged, name))
    return result


def _guarded(
    simulator: Simulator,
    method: str,
    call: Callable[[list[Scenario]], Sequence[object]],
    allowed: tuple[type, ...],
) -> Callable[[list[Scenario]], list[object]]:
    """``call`` on a batch, with whatever it raises, or returns that is not one of ``allowed``
    per scenario, recorded as each scenario's ``Failure``: a simulator's bug is a result of the
    run (exit code 4), never the end of it."""

    def run(batch: list[Scenario]) -> list[object]:
        if not simulator.models_robots and any(s.robot is not None for s in batch):
            modelled = [s for s in batch if s.robot is None]
            done = iter(run(modelled) if modelled else [])
            why = (f"{simulator.label} does not model a user's own robot (the scenario's robot "
                   "key): it would simulate the paper's robot instead")  # fmt: skip
            return [next(done) if s.robot is None else Failure(simulator.name, s.name, math.nan,
                                                               why) for s in batch]  # fmt: skip
        try:
            outcomes = list(call(batch))
        except Exception as error:  # a plugin's bug, whatever it is
            why = f"{method} raised {type(error).__name__}: {error}"
            return [Failure(simulator.name, s.name, math.nan, why) for s in batch]
        if len(outcomes) != len(batch):
            why = f"{method} returned {len(outcomes)} results for {len(batch)} scenarios"
            return [Failure(simulator.name, s.name, math.nan, why) for s in batch]
        return [
            o if isinstance(o, allowed) else Failure(simulator.name, s.name, math.nan,
                                                     f"{method} returned a {type(o).__name__}")
            for s, o in zip(batch, outcomes, strict=True)
        ]  # fmt: skip

    return run


def _simulate(simulator: Simulator, scenarios: Sequence[Scenario], uncertainty: bool) -> list[Run]:
    """One simulator on every scenario: trajectories, converged estimates, own uncertainty."""
    batch = _guarded(simulator, "simulate_batch", simulator.simulate_batch, (Trajectory, Failure))
    outcomes = _deduplicated(simulator, scenarios, batch)
    done = [(s, o) for s, o in zip(scenarios, outcomes, strict=True) if isinstance(o, Trajectory)]
    converged: dict[str, Convergence | Failure] = {}
    if uncertainty and done:
        ok_scenarios = [s for s, _ in done]
        by_name = {s.name: t for s, t in done}

        def estimates(batch: list[Scenario]) -> Sequence[object]:
            return simulator.convergence(batch, [by_name[s.name] for s in batch])

        for scenario, estimate in zip(
            ok_scenarios,
            _deduplicated(simulator, ok_scenarios,
                          _guarded(simulator, "convergence", estimates, (Convergence, Failure))),
            strict=True,
        ):
            if isinstance(estimate, Failure) and not estimate.message.startswith("convergence"):
                estimate = dataclasses.replace(estimate, message=f"convergence: {estimate.message}")
            converged[scenario.name] = estimate  # type: ignore[assignment]
    runs = []
    for scenario, outcome in zip(scenarios, outcomes, strict=True):
        if isinstance(outcome, Failure):
            runs.append(Run(simulator.name, None, failure=outcome))
            continue
        estimate = converged.get(scenario.name)
        own = {}
        if isinstance(estimate, Convergence):
            own = divergence(
                outcome, estimate.converged, scenario.parameters.half_axle_m, bounds=True
            ).values
        runs.append(Run(simulator.name, outcome, convergence=estimate, uncertainty=own))
    return runs


def _simulate_all(
    chosen: Sequence[Simulator],
    scenarios: Sequence[Scenario],
    uncertainty: bool,
    budgets: bool,
    say: Progress,
) -> dict[str, list[Run]]:
    """Every simulator's runs (``_simulate``), by name, with one progress line each.

    The simulators run side by side, one thread each (speed only; each one's numbers are those
    it gives alone): the reference's solves hold the GIL on one core while MuJoCo's rollouts
    release it, so the twin's rollout threads take what the reference leaves. With
    ``budgets``, the budgets' own reference runs are computed ahead, in forked processes
    (``_prepare_forked``) or, where this process cannot fork, on the first free thread.
    """
    runs: dict[str, list[Run]] = {}
    budgeted = [s for s in scenarios if s.budget] if budgets else []
    forked = _prepare_forked(budgeted)  # before any thread starts: forks only then
    with ThreadPoolExecutor(len(chosen)) as pool:
        timed = [pool.submit(_timed_simulate, s, scenarios, uncertainty) for s in chosen]
        if budgeted and forked is None:
            pool.submit(lambda: [prepare_budget(s) for s in budgeted])
        for simulator, future in zip(chosen, timed, strict=True):
            runs[simulator.name], seconds = future.result()
            failed = sum(not run.ok for run in runs[simulator.name])
            say(
                f"{simulator.label}: {len(scenarios)} scenarios"
                + (" and their converged estimates" if uncertainty else "")
                + f" in {seconds:.1f} s"
                + (f", {failed} failed" if failed else "")
            )
    if forked is not None:
        forked()
    return runs


def _prepare_forked(budgeted: Sequence[Scenario]) -> Callable[[], None] | None:
    """The budgets' own reference runs and predictions (``prepare_budget``) started in forked
    processes, one per core, each taking the next part of the work (``budget_work``: a group
    of scenarios that share runs, or a lone budget's stages one by one) as it is free; and a
    function that waits for them and adopts what they computed. None where this process
    cannot fork (then a thread of it prepares them). Speed only: the budgets' solves hold the
    GIL, which the reference's solves and MuJoCo's readouts need too; in processes of their
    own the three share both cores."""
    if not budgeted or not can_fork():
        return None
    cores = os.cpu_count() or 1
    parts = budget_work(budgeted, cores)
    context = multiprocessing.get_context("fork")
    taken = context.Value("i", 0)

    def prepare_parts() -> Prepared:
        while True:
            with taken.get_lock():
                index = taken.value
                taken.value += 1
            if index >= len(parts):
                return prepared()
            parts[index]()

    workers = min(len(parts), cores)
    waits = [start_forked(prepare_parts, "budgets' reference runs") for _ in range(workers)]

    def adopt_all() -> None:
        for wait in waits:
            adopt(wait())

    return adopt_all


def _timed_simulate(
    simulator: Simulator, scenarios: Sequence[Scenario], uncertainty: bool
) -> tuple[list[Run], float]:
    """``_simulate`` and its wall time, s."""
    mark = time.perf_counter()
    return _simulate(simulator, scenarios, uncertainty), time.perf_counter() - mark


def _budget(scenario: Scenario, runs: Mapping[str, Run]) -> Budget | None:
    """The scenario's error budget, if it asks for one and both runs and estimates exist."""
    reference, mujoco = runs.get(REFERENCE), runs.get(TWIN)
    if not scenario.budget or reference is None or mujoco is None:
        return None
    estimates = (reference.convergence, mujoco.convergence)
    if not (reference.ok and mujoco.ok and all(isinstance(e, Convergence) for e in estimates)):
        return None
    return compute_budget(scenario, reference.trajectory, reference.convergence,  # type: ignore[arg-type]
                          mujoco.trajectory, mujoco.convergence)  # fmt: skip


def _explanations(
    scenario: Scenario, runs: Mapping[str, Run], simulators: Mapping[str, Simulator]
) -> dict[str, Explanation | Failure]:
    """Each other simulator's own explanation of its divergence (``Simulator.explain``), for a
    scenario with a ``budget`` role where it and the reference both ran and converged; one
    that raises or returns something else is recorded as its ``Failure``."""
    reference = runs.get(REFERENCE)
    if not scenario.budget or reference is None or not isinstance(reference.convergence,
                                                                  Convergence):  # fmt: skip
        return {}
    explained: dict[str, Explanation | Failure] = {}
    for name, run in runs.items():
        if name == REFERENCE or not isinstance(run.convergence, Convergence):
            continue
        simulator = simulators[name]
        try:
            outcome = simulator.explain(scenario, run.trajectory, run.convergence,  # type: ignore[arg-type]
                                        reference.trajectory, reference.convergence)  # type: ignore[arg-type]  # fmt: skip
        except Exception as error:  # a plugin's bug, whatever it is
            why = f"explain raised {type(error).__name__}: {error}"
            explained[name] = Failure(name, scenario.name, math.nan, why)
            continue
        if outcome is None:
            continue
        if not isinstance(outcome, Explanation):
            why = f"explain returned a {type(outcome).__name__}"
            outcome = Failure(name, scenario.name, math.nan, why)  # type: ignore[assignment]
        explained[name] = outcome  # type: ignore[assignment]
    return explained


def compare_runs(
    scenario: Scenario, runs: Mapping[str, Run], metrics: Collection[str] | None = None
) -> tuple[dict[str, Comparison], tuple[PairComparison, ...]]:
    """Every metric (``metrics`` only, if given) of each simulator that ran against the
    reference, and between every two of them (``results.simulator_pairs``): the same
    ``metrics.divergence`` both ways, on the first one's samples."""
    half_axle = scenario.parameters.half_axle_m
    reference = runs[REFERENCE].trajectory if REFERENCE in runs else None
    ran = [name for name, run in runs.items() if name != REFERENCE and run.ok]
    comparisons = {}
    if reference is not None:
        for name in ran:
            measured = divergence(reference, runs[name].trajectory, half_axle, keys=metrics)  # type: ignore[arg-type]
            comparisons[name] = Comparison(name, measured.values, measured.not_applicable)
    pairs = []
    for first, second in simulator_pairs(ran):
        measured = divergence(runs[first].trajectory, runs[second].trajectory, half_axle,  # type: ignore[arg-type]
                              keys=metrics)  # fmt: skip
        pairs.append(PairComparison(first, second, measured.values, measured.not_applicable))
    return comparisons, tuple(pairs)


def run_suite(
    scenarios: Sequence[Scenario],
    *,
    simulators: Sequence[Simulator] | None = None,
    uncertainty: bool = True,
    budgets: bool = True,
    metrics: Collection[str] | None = None,
    progress: Progress | None = None,
    cache: ResultCache | None = None,
) -> SuiteResult:
    """Simulate, measure and explain ``scenarios`` on ``simulators`` (default: all registered).

    Args:
        scenarios: distinct names.
        simulators: must include the reference (``ddxval.compare.simulators.REFERENCE``); with
            a ``cache``, registered ones (their provenance enters each result's key).
        uncertainty: also estimate each simulator's numerical uncertainty (needed by budgets).
        budgets: compute the error budgets of scenarios with a ``budget`` role.
        metrics: the ``metrics.METRICS`` keys of the comparisons (default: all); the
            others are left out of them, not computed (the Frechet distances cost 0.1 s a pair).
        progress: called with one line per stage and per scenario.
        cache: the result cache: each scenario found in it (by its content hash) is read
            back instead of simulated (``ScenarioResult.reused`` says so), and each one
            computed is kept in it (``ddxval.compare.pipeline.cache``).
    """
    say = progress or (lambda _line: None)
    chosen = list(simulators) if simulators is not None else list(registered().values())
    names = [s.name for s in chosen]
    by_name = {s.name: s for s in chosen}
    if REFERENCE not in names:
        raise ValueError(f"the simulators must include the reference {REFERENCE!r}, got {names}")
    started = time.perf_counter()
    budgets = budgets and uncertainty
    keys, reused = _cached(scenarios, names, uncertainty, budgets, metrics, cache, say)
    fresh = {index: at for at, index in
             enumerate(i for i in range(len(scenarios)) if i not in reused)}  # fmt: skip
    to_run = [scenarios[index] for index in fresh]
    runs = _simulate_all(chosen, to_run, uncertainty, budgets, say) if to_run else {}
    results = []
    for index, scenario in enumerate(scenarios):
        if index in reused:
            results.append(reused[index])
        else:
            by_simulator = {name: runs[name][fresh[index]] for name in names}
            results.append(_measured(scenario, by_simulator, by_name, metrics, budgets,
                                     keys[index]))  # fmt: skip
            if cache is not None:
                cache.store(results[-1], names)
        say(_progress_line(index, len(scenarios), results[-1]))
    info = run_info(names) | {
        "simulation wall time (s)": f"{time.perf_counter() - started:.1f}",
        BUDGETS_INFO: "computed" if budgets else BUDGETS_SKIPPED,
        CACHE_INFO: (f"{len(reused)} of {len(scenarios)} scenarios reused from {cache.directory}"
                     if cache is not None else CACHE_OFF),
    }  # fmt: skip
    if cache is not None:
        cache.evict()
        _say_problems(cache, say)
    return SuiteResult(results, names, REFERENCE, info)


def _measured(
    scenario: Scenario,
    runs: Mapping[str, Run],
    simulators: Mapping[str, Simulator],
    metrics: Collection[str] | None,
    budgets: bool,
    key: str,
) -> ScenarioResult:
    """One scenario's results from its runs: metrics, pairs, budget, explanations."""
    comparisons, pairs = compare_runs(scenario, runs, metrics)
    budget = _budget(scenario, runs) if budgets else None
    explained = _explanations(scenario, runs, simulators) if budgets else {}
    return ScenarioResult(scenario, REFERENCE, runs, comparisons, budget, pairs, explained, key)


def _cached(
    scenarios: Sequence[Scenario],
    names: Sequence[str],
    uncertainty: bool,
    budgets: bool,
    metrics: Collection[str] | None,
    cache: ResultCache | None,
    say: Progress,
) -> tuple[list[str], dict[int, ScenarioResult]]:
    """Each scenario's content hash ("" without a cache) and, by index, those the cache holds."""
    if cache is None:
        return [""] * len(scenarios), {}
    unknown = [name for name in names if name not in registered()]
    if unknown:
        raise ValueError(f"a cached run needs registered simulators, not {unknown[0]!r}")
    keys = scenario_keys(scenarios, metrics or METRICS, uncertainty, budgets, names)
    reused = {}
    for index, (scenario, key) in enumerate(zip(scenarios, keys, strict=True)):
        found = cache.result(scenario, key)
        if found is not None:
            reused[index] = found
    _say_problems(cache, say)
    return keys, reused


def _say_problems(cache: ResultCache, say: Progress) -> None:
    for problem in cache.problems:
        say(f"note: {problem}")
    cache.problems.clear()


def _progress_line(index: int, total: int, result: ScenarioResult) -> str:
    name = result.scenario.name
    if result.reused is not None:
        name += f" (from the cache, computed by {result.reused.computed_by})"
    if result.failures:
        return f"[{index + 1}/{total}] {name}: FAILED ({'; '.join(map(str, result.failures))})"
    parts = [f"{sim} {c.metrics['position_error_final_m'] * 1000:.3g} mm"
             for sim, c in result.comparisons.items()
             if "position_error_final_m" in c.metrics]  # fmt: skip
    parts += [f"{p.first} - {p.second} {p.metrics['position_error_final_m'] * 1000:.3g} mm"
              for p in result.pairs if "position_error_final_m" in p.metrics]  # fmt: skip
    if result.budget is not None:
        state = "closed" if result.budget.closed else "open"
        parts.append(f"budget {state}, residual {result.budget.residual_m * 1e6:.2g} um")
    for sim, explained in result.explanations.items():
        if isinstance(explained, Explanation):
            state = "closed" if explained.closed else "open"
            parts.append(f"{sim}'s budget {state}, residual {explained.residual_m * 1e6:.2g} um")
        else:
            parts.append(f"{sim}'s budget failed ({explained.message})")
    return f"[{index + 1}/{total}] {name}: final position divergence " + ", ".join(parts)


def run_info(simulators: Sequence[str] | None = None) -> dict[str, str]:
    """Facts that make a run reproducible: versions, the git commit, the date, the machine, and
    where each simulator (default: every loaded one) came from (``simulator_line``)."""
    info = {"date": time.strftime("%Y-%m-%d %H:%M:%S %Z"), "python": platform.python_version()}
    for package in VERSIONED_PACKAGES:
        try:
            info[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            info[package] = "not installed"
    commit = _git_commit()
    if commit:
        info["git commit"] = commit
    for name in simulators if simulators is not None else registered():
        if name in registered():
            info[f"simulator {name}"] = simulator_line(name)
    return info


def simulator_line(name: str) -> str:
    """Where simulator ``name`` came from, in one line: distribution and version, origin, the
    source digest of one from outside ddxval, its default options."""
    record = provenance(name)
    parts = [f"{record['distribution']} {record['version']}", record["origin"]]
    if "source" in record:
        parts.append(f"source sha256 {record['source']}")
    if "defaults" in record:
        parts.append(f"defaults {record['defaults']}")
    return "; ".join(parts)


def _git_commit() -> str:
    """The commit of the source tree this package runs from, with "+dirty" for local edits."""
    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=root,
                              capture_output=True, text=True, timeout=5, check=True)  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, capture_output=True, text=True, timeout=5)  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return ""
    return head.stdout.strip() + ("+dirty" if dirty.stdout.strip() else "")
