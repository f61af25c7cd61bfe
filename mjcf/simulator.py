"""The MuJoCo twin as a simulator of the suite, and its numerical uncertainty.

MuJoCo's integrators step with a fixed dt and are first order here (the dcmotor current is
integrated by Euler whatever the integrator), so the trajectory at dt is
y(dt) = y0 + C dt + D dt^2 + O(dt^3). ``convergence`` runs every scenario again at dt/2 and
dt/4 (batched on rollout threads) and eliminates both terms, Richardson's extrapolation with
the orders 1 and 2 of that expansion:

    y0 ~ (8 y(dt/4) - 6 y(dt/2) + y(dt)) / 3.

The leading-order error of the run at dt, 2 (y(dt) - y(dt/2)) from the first-order term alone,
is reported (``leading_error_x_m``, ``_y_m``) as the a-priori estimate of what extrapolating
does. The observed order log2(|y(dt) - y(dt/2)| / |y(dt/2) - y(dt/4)|), reported beside it, is
close to but not exactly 1 because of the D term (0.998 at the paper's 10/15 V case); a
one-term extrapolation with that order leaves the D term in. The estimate's own uncertainty is
taken as the size of its second-order correction, |y0 - (2 y(dt/4) - y(dt/2))| at the final
position: the neglected O(dt^3) remainder is smaller than that by a further factor of order dt.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np

from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.readout import SIMULATOR as NAME
from ddxval.mjcf.simulate import mujoco_options, simulate, simulate_batch
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory, combine

REFINEMENTS = (2, 4)
"""The convergence runs use dt / 2 and dt / 4."""
RICHARDSON_WEIGHTS = (1.0 / 3.0, -2.0, 8.0 / 3.0)
"""Weights of y(dt), y(dt/2), y(dt/4) that cancel the dt and dt^2 error terms (they sum to 1)."""


def refined(scenario: Scenario, factor: int) -> Scenario:
    """The scenario with MuJoCo's timestep divided by ``factor``."""
    options = mujoco_options(scenario)
    finer = dataclasses.replace(options, timestep_s=options.timestep_s / factor)
    return scenario.with_options(NAME, finer)


def observed_order(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> float:
    """log2 of the ratio of successive final-position changes under timestep halving."""
    first = np.linalg.norm(coarse.final_position_m - middle.final_position_m)
    second = np.linalg.norm(middle.final_position_m - fine.final_position_m)
    if first == 0.0 or second == 0.0:
        return math.nan
    return float(np.log2(first / second))


def richardson(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> Convergence:
    """The dt -> 0 estimate from runs at dt, dt/2, dt/4 (module docstring)."""
    levels = (coarse, middle, fine)
    timesteps = [float(level.info["timestep_s"]) for level in levels]
    order = observed_order(*levels)
    leading = 2.0 * (coarse.final_position_m - middle.final_position_m)
    info: dict[str, float | int | str] = {
        "timesteps_s": ", ".join(f"{dt:g}" for dt in timesteps),
        "observed_order": order,
        "leading_error_x_m": float(leading[0]),
        "leading_error_y_m": float(leading[1]),
    }
    converged = combine(levels, RICHARDSON_WEIGHTS, simulator=NAME, info={**coarse.info, **info})
    one_term = 2.0 * fine.final_position_m - middle.final_position_m
    return Convergence(
        method="Richardson extrapolation of dt, dt/2, dt/4 (error terms of order 1 and 2)",
        converged=converged,
        uncertainty_m=float(np.linalg.norm(converged.final_position_m - one_term)),
        info=info,
    )


class MujocoSimulator(Simulator):
    """The MuJoCo twin (``mjcf``): planar or free chassis, dcmotor wheels."""

    name = NAME
    label = "MuJoCo twin"
    options_type = MujocoOptions

    def simulate(self, scenario: Scenario) -> Trajectory:
        return simulate(scenario)

    def simulate_batch(self, scenarios: Sequence[Scenario]) -> list[Trajectory | Failure]:
        return simulate_batch(scenarios)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        # Every level in one batch, so that its threads share out all the work at once.
        batch = simulate_batch([refined(s, factor) for factor in REFINEMENTS for s in scenarios])
        levels = [
            batch[k * len(scenarios) : (k + 1) * len(scenarios)] for k in range(len(REFINEMENTS))
        ]
        out: list[Convergence | Failure] = []
        for index, coarse in enumerate(trajectories):
            finer = [level[index] for level in levels]
            failed = [run for run in finer if isinstance(run, Failure)]
            out.append(failed[0] if failed else richardson(coarse, *finer))  # type: ignore[arg-type]
        return out


SIMULATOR = MujocoSimulator()
