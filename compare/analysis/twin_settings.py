"""What the twin's noslip and solver settings do to the robot, measured by its budget.

A budget's steps measure them: "noslip" (the reference moved onto the hard rows MuJoCo's
converged noslip makes), "noslip stopping" (the sweeps stopping short of that) and "MuJoCo
solver stopping" (the main solver stopping short of every step solved exactly). These records
put those sizes beside the settings and the closed forms of ``ddxval.noslip``, for the
findings to say in words.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ddxval.compare.analysis.budget import Budget
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import mujoco_options
from ddxval.noslip import noslip_rows
from ddxval.scenario import Scenario

SOLVER_SETTINGS = ("solver", "iterations", "ls_iterations", "tolerance")
"""The main solver's settings, compared with MuJoCo's defaults (``MujocoOptions()``)."""


@dataclass(frozen=True)
class NoslipEffect:
    """The twin's noslip on one scenario.

    Attributes:
        iterations, tolerance: its ``noslip_iterations`` and ``noslip_tolerance``.
        damping_1_s: B, the rate at which a contact point's sliding decays under hard rows.
        sweep_contraction: (b/a)^2, the share of the wheels' longitudinal error a sweep leaves.
        hard_rows_m: the budget's "noslip" step, m.
        stopping_m: its "noslip stopping" step, m (None if it has none).
        outward_creep_m_s: the largest lateral creep v omega / B of the noslip law's run, m/s.
    """

    iterations: int
    tolerance: float
    damping_1_s: float
    sweep_contraction: float
    hard_rows_m: float
    stopping_m: float | None
    outward_creep_m_s: float | None


@dataclass(frozen=True)
class SolverEffect:
    """The twin's main-solver settings (those not MuJoCo's defaults) on one scenario.

    Attributes:
        settings: (name, value) of each setting that is not the default.
        stopping_m: the budget's "MuJoCo solver stopping" step, m.
        divergence_m: the budget's divergence, m.
    """

    settings: tuple[tuple[str, object], ...]
    stopping_m: float
    divergence_m: float


def _shift(budget: Budget, name: str) -> float | None:
    step = next((s for s in budget.steps if s.name == name), None)
    return None if step is None else step.modelled_m


def noslip_effect(scenario: Scenario, budget: Budget) -> NoslipEffect | None:
    """The noslip's effect, or None where the twin runs none or its budget has no noslip step."""
    options = mujoco_options(scenario)
    hard = _shift(budget, "noslip")
    if options.noslip_iterations == 0 or hard is None:
        return None
    constraint = options.soft_constraint
    lateral = budget.aligned.extras.get("lateral_velocity_m_s")
    return NoslipEffect(
        iterations=options.noslip_iterations,
        tolerance=options.noslip_tolerance,
        damping_1_s=constraint.damping_1_s,
        sweep_contraction=noslip_rows(scenario.parameters, constraint).sweep_contraction,
        hard_rows_m=hard,
        stopping_m=_shift(budget, "noslip stopping"),
        outward_creep_m_s=None if lateral is None else float(np.max(np.abs(lateral))),
    )


def solver_effect(scenario: Scenario, budget: Budget) -> SolverEffect | None:
    """The main solver's effect where its settings are not MuJoCo's defaults, else None."""
    options, defaults = mujoco_options(scenario), MujocoOptions()
    changed = tuple((key, getattr(options, key)) for key in SOLVER_SETTINGS
                    if getattr(options, key) != getattr(defaults, key))  # fmt: skip
    stopping = _shift(budget, "MuJoCo solver stopping")
    if not changed or stopping is None:
        return None
    return SolverEffect(changed, stopping, float(np.hypot(*budget.divergence_m)))
