"""Time the budgets' closed-form predictions: their recurrences in blocks or step by step, BLAS
on one thread or on its default threads.

Every built-in scenario's budget stages are predicted (``predict.predicted_path``, as
``compute_budget`` asks for them) in three ways, alternated round by round:

- as ``ddxval run`` does: ``affine_recurrence`` a block of steps at a time, BLAS on one thread
  (``ddxval.compare.cli.process_settings``);
- the recurrence stepped one matrix-vector product at a time (what it replaced), BLAS on one;
- in blocks, with OpenBLAS on its default threads (one per core).

Prints each way's median over the rounds and the largest difference of the predicted paths
from the first way's (round-off: the sums are taken in another order).

    python benchmarks/bench_predict.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from threadpoolctl import threadpool_limits

import ddxval.compare.analysis.predict as predict
from ddxval.compare.analysis.budget import budget_stages
from ddxval.compare.analysis.recurrence import Transition, affine_recurrence
from ddxval.compare.inputs.scenario_file import builtin_scenarios
from ddxval.reference.simulator import reference_options

Array = np.ndarray


def _step_by_step(transitions: list[Array | Transition], which: Array, drive: Array) -> Array:
    """z_k+1 = T z_k + d_k, one product per step (the loop ``affine_recurrence`` replaced)."""
    matrices = [t.matrix if isinstance(t, Transition) else t for t in transitions]
    z = np.zeros((drive.shape[0] + 1, drive.shape[1]))
    for k in range(drive.shape[0]):
        z[k + 1] = matrices[which[k]] @ z[k] + drive[k]
    return z


def _predict_all(stages: list, recurrence: Callable) -> tuple[float, list[Array]]:
    predict.affine_recurrence = recurrence  # the name predict.py calls
    start = time.perf_counter()
    paths = [predict.predicted_path(stage, model) for stage, model in stages]
    return time.perf_counter() - start, [np.column_stack([p.x, p.y]) for p in paths]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    stages = [(stage, predict.contact_model(stage.parameters, reference_options(stage)))
              for scenario in builtin_scenarios()
              for stage in [scenario, *(s for _, s in budget_stages(scenario))]]  # fmt: skip
    ways = {
        "blocks, BLAS on one thread": (affine_recurrence, 1),
        "step by step, BLAS on one thread": (_step_by_step, 1),
        "blocks, BLAS default threads": (affine_recurrence, None),
    }
    seconds: dict[str, list[float]] = {name: [] for name in ways}
    first: list[Array] | None = None
    worst = dict.fromkeys(ways, 0.0)
    for _ in range(args.rounds):
        for name, (recurrence, threads) in ways.items():
            with threadpool_limits(limits=threads, user_api="blas"):
                wall, paths = _predict_all(stages, recurrence)
            seconds[name].append(wall)
            first = first or paths
            apart = [float(np.max(np.abs(a - b))) for a, b in zip(paths, first, strict=True)]
            worst[name] = max(worst[name], *apart)
    predict.affine_recurrence = affine_recurrence
    print(f"{len(stages)} predicted paths (every built-in scenario and budget stage), "
          f"median of {args.rounds} rounds:")  # fmt: skip
    base = float(np.median(seconds["blocks, BLAS on one thread"]))
    for name, values in seconds.items():
        median = float(np.median(values))
        print(f"  {name:34s} {median:7.2f} s  {median / base:5.2f}x   "
              f"max path difference {worst[name]:.2e} m")  # fmt: skip


if __name__ == "__main__":
    main()
