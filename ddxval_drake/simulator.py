"""The Drake twin as a simulator of the suite, and its numerical uncertainty.

Drake's discrete plant steps with a fixed dt: SAP solves for the velocities at the end of the
step with the configuration-dependent terms at its start (first order), and the motors' current
update holds the wheel speed of the step's end over the step (first order again): an error C dt. Unlike
MuJoCo's, Drake's solver adds an error that grows as dt shrinks: SAP stops iterating when the
momentum residual falls below a fixed fraction of the momentum, and the step's own momentum
change scales with dt, so near a steady state the robot freezes at an error of order S / dt
(``ddxval_drake.contact``, item 4). ``convergence`` runs each scenario again at dt/2 and dt/4 and
eliminates both terms of y(h) = y0 + C h + S / h:

    y0 ~ -2 y(dt) + 5 y(dt/2) - 2 y(dt/4),

reporting the observed order log2(|y(dt) - y(dt/2)| / |y(dt/2) - y(dt/4)|) of the final
position (1 for a pure first-order error, below 0 where the 1/h term dominates) and both fitted
terms at dt, C dt = 2 (y(dt) - y(dt/2)) + 2 S / dt and S / dt = (y(dt) - 3 y(dt/2) + 2 y(dt/4)) / 3
(``time_step_error_*_m``, ``solver_error_*_m``), and the final positions of the finer runs
(``final_*_dt2_m``, ``final_*_dt4_m``, for ``ddxval_drake.explain``). Three runs fit three
unknowns with nothing to spare, so the estimate's own uncertainty is taken as the smaller of
the two fitted terms at the finest run, min(|C dt| / 4, 4 |S / dt|): an unmodelled term (dt^2,
or the freeze not being exactly S / h) of that size would move the estimate by about as much.
The estimate is the limit of Drake's equations with an exact solver; no run of Drake at any dt
reaches it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ddxval.errors import SimulationError
from ddxval.explanation import Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator, observed_order
from ddxval.trajectory import Trajectory, combine
from ddxval_drake.explain import explain
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import SIMULATOR as NAME
from ddxval_drake.simulate import drake_options, simulate

REFINEMENTS = (2, 4)
"""The convergence runs use dt / 2 and dt / 4."""
RICHARDSON_WEIGHTS = (-2.0, 5.0, -2.0)
"""Weights of y(dt), y(dt/2), y(dt/4) that cancel the dt and 1/dt error terms (they sum to 1):
the solution of y(h) = y0 + C h + S / h at h = dt, dt/2, dt/4 for y0."""


def richardson(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> Convergence:
    """The exact-solver dt -> 0 estimate from runs at dt, dt/2, dt/4 (module docstring)."""
    levels = (coarse, middle, fine)
    y1, y2, y4 = (level.final_position_m for level in levels)
    solver = (y1 - 3.0 * y2 + 2.0 * y4) / 3.0
    time_step = 2.0 * (y1 - y2) + 2.0 * solver
    info: dict[str, float | int | str] = {
        "timesteps_s": ", ".join(f"{float(level.info['timestep_s']):g}" for level in levels),
        "observed_order": observed_order(*levels),
        "time_step_error_x_m": float(time_step[0]),
        "time_step_error_y_m": float(time_step[1]),
        "solver_error_x_m": float(solver[0]),
        "solver_error_y_m": float(solver[1]),
        "final_x_dt2_m": float(y2[0]),
        "final_y_dt2_m": float(y2[1]),
        "final_x_dt4_m": float(y4[0]),
        "final_y_dt4_m": float(y4[1]),
    }
    converged = combine(levels, RICHARDSON_WEIGHTS, simulator=NAME, info={**coarse.info, **info})
    uncertainty = min(np.linalg.norm(time_step) / 4.0, 4.0 * np.linalg.norm(solver))
    return Convergence(
        method="Richardson extrapolation of dt, dt/2, dt/4 (error terms dt and 1/dt)",
        converged=converged,
        uncertainty_m=float(uncertainty),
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
