"""The Drake twin as a simulator of the suite, and its numerical uncertainty.

Drake's run has two numerical errors. Its time stepping: SAP solves for the velocities at the
end of the step with the configuration-dependent terms at its start, and the motors' current
update holds the wheel speed of the step's end over the step: first order, C dt. And SAP's
stopping test: each step is solved only until the momentum residual is within 1e-6 of the
momentum, and what the iterate keeps acts like a force of order 1e-6 / dt (``turning``'s
docstring): the straight run's freeze, the turning run's leftover, growing as dt shrinks.

``convergence`` measures both with the replica of Drake's step (``sap``, checked against
Drake's own steps to round-off) instead of running Drake again: the replica with Drake's
stopping test at dt (which must reproduce the run: how far it ends from it is part of the
uncertainty), and the replica with every step solved to round-off at dt, dt/2 and dt/4, whose
time-step error alone is C h + D h^2 + ...; the estimate is their Richardson extrapolation
with orders 1 and 2,

    y0 = (y(dt) - 6 y(dt/2) + 8 y(dt/4)) / 3,

the limit of Drake's equations solved exactly as dt -> 0, and its uncertainty the size of the
order-2 term at the final position, |y0 - (2 y(dt/4) - y(dt/2))|, beside the replica's
distance from the run. ``info`` keeps the replicas' final positions (``final_*_stopping_m``
with Drake's test, ``final_*_exact_m``, ``final_*_exact_dt2_m``, ``final_*_exact_dt4_m``) for
``ddxval_drake.explain``, the observed order, and SAP's stopping: its shift of the final
position at dt (``sap_stopping_*_m``) and how the run's steps ended (``newton_steps_mean``,
the share of steps SAP returned after a single Newton step, ``single_newton_step_share``,
and after none, ``frozen_share``). The replica costs a few microseconds a step, a tenth of
Drake's own cost, so the three exact runs cost less than one run of Drake.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ddxval.errors import SimulationError
from ddxval.explanation import Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator, observed_order
from ddxval.trajectory import Trajectory, combine
from ddxval_drake import sap
from ddxval_drake.explain import explain
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import SIMULATOR as NAME
from ddxval_drake.simulate import drake_options, simulate

REFINEMENTS = (1, 2, 4)
"""The exact replicas run at dt, dt / 2 and dt / 4."""
RICHARDSON_WEIGHTS = (1.0 / 3.0, -2.0, 8.0 / 3.0)
"""Weights of y(dt), y(dt/2), y(dt/4) that cancel the dt and dt^2 error terms (they sum to 1)."""


def extrapolate(coarse: Trajectory, middle: Trajectory, fine: Trajectory
                ) -> tuple[Trajectory, float]:  # fmt: skip
    """Runs at dt, dt/2, dt/4 -> their extrapolation with orders 1 and 2 (module docstring)
    and the size of the order-2 term at the final position, m."""
    y1, y2, y4 = (level.final_position_m for level in (coarse, middle, fine))
    y0 = (y1 - 6.0 * y2 + 8.0 * y4) / 3.0
    converged = combine((coarse, middle, fine), RICHARDSON_WEIGHTS, simulator=NAME)
    return converged, float(np.linalg.norm(y0 - (2.0 * y4 - y2)))


def estimate(scenario: Scenario, run: Trajectory) -> Convergence:
    """The exact-solver dt -> 0 estimate of ``scenario`` and its uncertainty (module
    docstring), ``run`` Drake's own run at its dt. Raises ``SimulationError`` if the replica's
    solver fails."""
    options = drake_options(scenario)
    dt = options.time_step_s
    try:
        stopping = sap.replicate(scenario, options)
        levels = []
        for factor in REFINEMENTS:
            finer = dataclasses.replace(options, time_step_s=dt / factor)
            replica = sap.replicate(scenario, finer, sap.ROUND_OFF_TOLERANCE)
            levels.append(sap.trajectory(scenario, finer, replica))
    except RuntimeError as error:  # raised by the compiled solver
        raise SimulationError(NAME, float("nan"), f"{scenario.name}: replica: {error}") from error
    replica_run = sap.trajectory(scenario, options, stopping)
    apart = float(np.max(np.hypot(replica_run.x - run.x, replica_run.y - run.y)))
    y1, y2, y4 = (level.final_position_m for level in levels)
    converged, extrapolation = extrapolate(*levels)
    shift = replica_run.final_position_m - y1
    iterations = stopping.iterations
    info: dict[str, float | int | str] = {
        "timesteps_s": ", ".join(f"{dt / f:g}" for f in REFINEMENTS),
        "observed_order": observed_order(*levels),
        "replica_distance_m": apart,
        "sap_stopping_x_m": float(shift[0]),
        "sap_stopping_y_m": float(shift[1]),
        "newton_steps_mean": float(np.mean(iterations)),
        "single_newton_step_share": float(np.mean(iterations == 1)),
        "frozen_share": float(np.mean(iterations == 0)),
    }
    finals = {"stopping": replica_run.final_position_m, "exact": y1, "exact_dt2": y2,
              "exact_dt4": y4}  # fmt: skip
    for label, position in finals.items():
        info[f"final_x_{label}_m"] = float(position[0])
        info[f"final_y_{label}_m"] = float(position[1])
    converged = dataclasses.replace(converged, info={**run.info, **info})
    return Convergence(
        method="Richardson extrapolation (orders 1, 2) of Drake's step replicated and solved "
        "to round-off at dt, dt/2, dt/4",
        converged=converged,
        uncertainty_m=float(np.hypot(extrapolation, apart)),
        info=info,
    )


class DrakeSimulator(Simulator):
    """The Drake twin (``ddxval_drake``): planar chassis, SAP point contact, discrete motors."""

    name = NAME
    label = "Drake twin"
    options_type = DrakeOptions

    def simulate(self, scenario: Scenario) -> Trajectory:
        return simulate(scenario)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        out: list[Convergence | Failure] = []
        for scenario, run in zip(scenarios, trajectories, strict=True):
            try:
                out.append(estimate(scenario, run))
            except SimulationError as error:
                out.append(Failure.from_error(NAME, scenario.name, error))
        return out

    def explain(
        self,
        scenario: Scenario,
        run: Trajectory,
        estimate: Convergence,
        reference: Trajectory,
        reference_estimate: Convergence,
    ) -> Explanation | None:
        """Drake's own error budget (``ddxval_drake.explain``)."""
        return explain(scenario, run, estimate, reference, reference_estimate)


SIMULATOR = DrakeSimulator()
"""The instance the ``ddxval.simulators`` entry point names."""
