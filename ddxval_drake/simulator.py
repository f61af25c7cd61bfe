"""The Drake twin as a simulator of the suite, and its numerical uncertainty.

Drake's discrete plant steps with a fixed dt: SAP solves for the velocities at the end of the
step with the configuration-dependent terms at its start (first order), and the motors' current
update sees the wheel speed of the step's start (first order again). So, as for MuJoCo, the
trajectory at dt is y(dt) = y0 + C dt + D dt^2 + O(dt^3), and ``convergence`` runs each
scenario again at dt/2 and dt/4 and eliminates both terms:

    y0 ~ (8 y(dt/4) - 6 y(dt/2) + y(dt)) / 3,

reporting the observed order log2(|y(dt) - y(dt/2)| / |y(dt/2) - y(dt/4)|) of the final
position, and as the estimate's own uncertainty the size of its second-order correction,
|y0 - (2 y(dt/4) - y(dt/2))|.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ddxval.errors import SimulationError
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory, combine
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import SIMULATOR as NAME
from ddxval_drake.simulate import drake_options, simulate

REFINEMENTS = (2, 4)
"""The convergence runs use dt / 2 and dt / 4."""
RICHARDSON_WEIGHTS = (1.0 / 3.0, -2.0, 8.0 / 3.0)
"""Weights of y(dt), y(dt/2), y(dt/4) that cancel the dt and dt^2 error terms (they sum to 1)."""


def observed_order(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> float:
    """log2 of the ratio of successive final-position changes under time-step halving."""
    first = np.linalg.norm(coarse.final_position_m - middle.final_position_m)
    second = np.linalg.norm(middle.final_position_m - fine.final_position_m)
    if first == 0.0 or second == 0.0:
        return math.nan
    return float(np.log2(first / second))


def richardson(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> Convergence:
    """The dt -> 0 estimate from runs at dt, dt/2, dt/4 (module docstring)."""
    levels = (coarse, middle, fine)
    info: dict[str, float | int | str] = {
        "timesteps_s": ", ".join(f"{float(level.info['timestep_s']):g}" for level in levels),
        "observed_order": observed_order(*levels),
    }
    converged = combine(levels, RICHARDSON_WEIGHTS, simulator=NAME, info={**coarse.info, **info})
    one_term = 2.0 * fine.final_position_m - middle.final_position_m
    return Convergence(
        method="Richardson extrapolation of dt, dt/2, dt/4 (error terms of order 1 and 2)",
        converged=converged,
        uncertainty_m=float(np.linalg.norm(converged.final_position_m - one_term)),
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
        for scenario, coarse in zip(scenarios, trajectories, strict=True):
            dt = drake_options(scenario).time_step_s
            try:
                finer = [simulate(scenario, time_step_s=dt / f) for f in REFINEMENTS]
            except SimulationError as error:
                out.append(Failure.from_error(NAME, scenario.name, error))
                continue
            out.append(richardson(coarse, *finer))
        return out


SIMULATOR = DrakeSimulator()
"""The instance the ``ddxval.simulators`` entry point names."""
