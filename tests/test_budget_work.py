"""How a budget's preparation is shared among processes (``budget_work``): a lone budget whose
stages wait on no run before them is cut stage by stage, and the parts, in any order, leave the
same reference runs and predictions as ``prepare_budget`` does."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.analysis.budget import (
    CONE_STEPS,
    budget_stages,
    budget_work,
    clear_caches,
    prepare_budget,
    prepared,
)
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.compare.pipeline import suite
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import registered
from ddxval.forking import can_fork
from tests.conftest import ramped_turn

ROBOTS = Path(__file__).resolve().parent / "robots"


def _prepared_by(steps: list) -> tuple[dict, dict]:
    clear_caches()
    for step in steps:
        step()
    found = prepared()
    clear_caches()
    return found


def test_a_lone_free_budget_is_cut_stage_by_stage_into_the_same_runs_and_predictions() -> None:
    # free_dcmotors turning for 2 s: its chain stops before the cone law (a free twin's budget
    # has no cone step), so no stage waits on the run before it. One part per stage and one
    # for the scenario's own prediction; run backwards, they give prepare_budget's runs and
    # predictions, the same keys and the same numbers to the bit.
    scenario = ramped_turn(ROBOTS, "free_dcmotors", 2.0, 3.0, duration_s=2.0)
    stages = budget_stages(scenario)
    assert not any(name in CONE_STEPS for name, _ in stages)
    parts = budget_work([scenario], workers=2)
    assert len(parts) == len(stages) + 1
    split_runs, split_predictions = _prepared_by(parts[::-1])
    whole_runs, whole_predictions = _prepared_by([lambda: prepare_budget(scenario)])
    assert split_runs.keys() == whole_runs.keys() and len(whole_runs) == len(stages)
    for key, run in whole_runs.items():
        for field in ("t", "x", "y", "theta"):
            np.testing.assert_array_equal(getattr(split_runs[key], field), getattr(run, field))
    assert split_predictions.keys() == whole_predictions.keys()
    for key, position in whole_predictions.items():
        np.testing.assert_array_equal(split_predictions[key], position)


def test_groups_stay_whole_where_there_are_enough_or_a_stage_waits_on_the_last_run() -> None:
    # One worker: the lone budget is one part. The paper's planar 10/15 V turn: its cone steps
    # are run only where the run before them leaves the cone, so its budget stays whole too.
    scenario = ramped_turn(ROBOTS, "free_dcmotors", 2.0, 3.0, duration_s=2.0)
    assert len(budget_work([scenario], workers=1)) == 1
    planar = builtin_scenario("paper_10_15")
    assert any(name in CONE_STEPS for name, _ in budget_stages(planar))
    assert len(budget_work([planar], workers=2)) == 1
    assert len(budget_work([planar, scenario], workers=2)) == 2


def test_a_lone_budget_prepared_on_forked_processes_is_the_budget_prepared_here(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The same 2 s turn of free_dcmotors through run_suite twice: its budget's stages prepared
    # on the forked processes one by one (budget_work) and adopted, then with forking refused
    # (prepared on a thread of this process). Each budget is a function of its runs alone, so
    # every step comes out the same to the bit.
    if not can_fork():
        pytest.skip("this process cannot fork")
    scenario = ramped_turn(ROBOTS, "free_dcmotors", 2.0, 3.0, duration_s=2.0)
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    parts: list[int] = []

    def counted(scenarios: list, workers: int) -> list:
        parts.append(len(found := budget_work(scenarios, workers)))
        return found

    monkeypatch.setattr(suite, "budget_work", counted)
    clear_caches()
    (forked,) = run_suite([scenario], simulators=simulators).scenarios
    assert parts == [len(budget_stages(scenario)) + 1] or os.cpu_count() == 1
    clear_caches()
    monkeypatch.setattr(suite, "can_fork", lambda: False)
    (here,) = run_suite([scenario], simulators=simulators).scenarios
    clear_caches()
    assert forked.budget is not None and here.budget is not None
    # the stages' steps, then the settled start and MuJoCo's solver stopping and dt -> 0
    assert len(forked.budget.steps) == len(budget_stages(scenario)) + 3
    assert forked.budget.steps == here.budget.steps
