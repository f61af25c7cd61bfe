"""A simulator's own error budget: its divergence from the reference, explained step by step.

The suite's error budget (``ddxval.compare.analysis.budget``) explains the MuJoCo twin, the one
simulator ``compare`` knows from the inside. Any other simulator knows its own equations best,
so it may explain itself: ``Simulator.explain`` is given the scenario, its run and converged
estimate, and the reference's run and estimate, and returns an ``Explanation`` (or None where it
has none: a contact law or a voltage profile its steps do not model).

An explanation walks from the reference's final position to the simulator's, each step moving
the gap G = simulator - reference (final (x, y), m) by its ``shift_m``: a step on the
reference's side changes the model the reference is solved with, ``shift`` = the model's move;
a step on the simulator's side (its time step, its solver) removes an error of its run,
``shift`` = the run minus the corrected run. So the shifts add up to the divergence minus the
residual, and the explanation is closed when the residual is within ``tolerance_m`` =
max(``CLOSURE_FLOOR_M``, ``CLOSURE_FACTOR`` x ``uncertainty_m``), the suite's budget rule (one
source of truth for both), with an uncertainty of at most ``MAX_UNCERTAINTY_M``: ten times a
loose estimate would otherwise close anything (a residual of 19 cm, ten times the divergence it
should explain, beside an uncertainty of 2 cm). The twin's own estimate refines itself below
that ceiling (``ddxval.mjcf.simulator.TARGET_UNCERTAINTY_M``); a plugin's need not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

CLOSURE_FLOOR_M = 1e-6
"""A closed budget may always leave a micrometre ..."""
CLOSURE_FACTOR = 10.0
"""... or this many times the comparison's own numerical uncertainty ..."""
MAX_UNCERTAINTY_M = 1e-4
"""... if that uncertainty is at most 100 um (the budgets' ceiling)."""


@dataclass(frozen=True)
class ExplainedStep:
    """One step of an explanation.

    Attributes:
        name: a few words, e.g. "creep".
        cause: what the step aligns, one line.
        shift_m: how far the step moves the gap simulator - reference, final (x, y), m.
    """

    name: str
    cause: str
    shift_m: tuple[float, float]

    @property
    def shift_norm_m(self) -> float:
        return math.hypot(*self.shift_m)


@dataclass(frozen=True)
class Explanation:
    """A simulator's divergence from the reference, step by step (module docstring).

    Attributes:
        simulator: the simulator explained.
        method: how the steps were obtained, one line.
        divergence_m: the gap simulator - reference at the start, final (x, y), m.
        steps: in order.
        uncertainty_m: the comparison's own numerical uncertainty (both estimates), m.
        left_out: what the steps are known not to model, one line ("" if nothing is known).
    """

    simulator: str
    method: str
    divergence_m: tuple[float, float]
    steps: tuple[ExplainedStep, ...]
    uncertainty_m: float
    left_out: str = ""

    @property
    def residual_xy_m(self) -> tuple[float, float]:
        """The gap no step explains: the divergence minus every shift, (x, y), m."""
        x = self.divergence_m[0] - sum(step.shift_m[0] for step in self.steps)
        y = self.divergence_m[1] - sum(step.shift_m[1] for step in self.steps)
        return (x, y)

    @property
    def residual_m(self) -> float:
        return math.hypot(*self.residual_xy_m)

    @property
    def tolerance_m(self) -> float:
        """The residual a closed explanation may leave: max(floor, factor x uncertainty)."""
        return max(CLOSURE_FLOOR_M, CLOSURE_FACTOR * self.uncertainty_m)

    @property
    def closed(self) -> bool:
        return self.residual_m <= self.tolerance_m and self.uncertainty_m <= MAX_UNCERTAINTY_M
