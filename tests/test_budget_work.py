"""How a budget's preparation is shared among processes (``budget_work``): a lone budget whose
stages wait on no run before them is cut stage by stage, and the parts, in any order, leave the
same reference runs and predictions as ``prepare_budget`` does."""

from __future__ import annotations

import json
import multiprocessing
import os
import subprocess
import sys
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


def forked_and_here() -> None:
    """The lone budget of a 2 s turn of free_dcmotors through run_suite twice, in this process
    (a fresh one: forking must not meet another thread, which a test process may hold): its
    stages prepared on forked processes, then on a thread of this process. Prints a line of
    JSON: whether it could fork, the parts handed out, the steps, whether they are the same."""
    scenario = ramped_turn(ROBOTS, "free_dcmotors", 2.0, 3.0, duration_s=2.0)
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    parts: list[int] = []

    def counted(scenarios: list, workers: int) -> list:
        parts.append(len(found := budget_work(scenarios, workers)))
        return found

    could_fork = can_fork()
    suite.budget_work = counted  # type: ignore[assignment]
    (forked,) = run_suite([scenario], simulators=simulators).scenarios
    clear_caches()
    suite.can_fork = lambda: False  # type: ignore[assignment]
    (here,) = run_suite([scenario], simulators=simulators).scenarios
    assert forked.budget is not None and here.budget is not None
    print(json.dumps({"could_fork": could_fork, "parts": parts, "stages": len(budget_stages(
        scenario)), "steps": len(forked.budget.steps),
        "same": forked.budget.steps == here.budget.steps}))  # fmt: skip


@pytest.mark.skipif(os.cpu_count() == 1, reason="one core: a lone budget stays whole")
def test_a_lone_budget_prepared_on_forked_processes_is_the_budget_prepared_here() -> None:
    # forked_and_here in a fresh process: the budget's stages were handed out one part each
    # (and the scenario's own prediction), and each budget is a function of its runs alone, so
    # every step comes out the same to the bit: the stages' steps, then the settled start and
    # MuJoCo's solver stopping and dt -> 0.
    if "fork" not in multiprocessing.get_all_start_methods():
        pytest.skip("this platform cannot fork")
    code = "from tests.test_budget_work import forked_and_here; forked_and_here()"
    out = subprocess.run([sys.executable, "-c", code], cwd=ROBOTS.parents[1], check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    found = json.loads(out.splitlines()[-1])
    assert found["could_fork"]
    assert found["parts"] == [found["stages"] + 1]
    assert found["steps"] == found["stages"] + 3
    assert found["same"]
