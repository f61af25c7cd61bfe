"""The simulator interface: what every engine the comparison suite runs must provide.

A simulator is one object with a ``name`` (the key of its options in scenarios and scenario
files, and of its results), a human ``label``, an ``options_type`` (a frozen dataclass whose
defaults are a valid configuration), and three methods:

- ``simulate(scenario) -> Trajectory``, raising ``SimulationError`` when it cannot produce a
  trustworthy trajectory;
- ``simulate_batch(scenarios) -> list[Trajectory | Failure]``, the same for many scenarios, a
  failed one recorded as a ``Failure`` in its place (the default loops over ``simulate``;
  engines with a faster batched path override it);
- ``convergence(scenarios, trajectories) -> list[Convergence | Failure]``, its own numerical
  uncertainty: an estimate of the exact solution of its equations for each scenario, so that a
  divergence between two simulators can be set beside each one's numerical error. A simulator
  that cannot estimate it for a scenario returns a ``Failure`` in its place (with the reason):
  the run goes on, the report says why the uncertainty is missing, the exit code is 4.

A simulator may also explain itself: ``explain(scenario, run, estimate, reference,
reference_estimate) -> Explanation | None`` (``ddxval.explanation``), its divergence from the
reference step by step, for the scenarios with a ``budget`` role (the default: None, no
explanation). It knows its own equations; the reference's are in the scenario's reference options
and its run.

Whatever these methods raise (not only ``SimulationError``) or return in the wrong shape is
recorded by the suite as a ``Failure`` of that scenario (of its explanation, for ``explain``),
never the end of the run.

``run_key(scenario)`` says what a result depends on (by default the physics of the scenario and
this simulator's own options, not its name or the other simulators' options), so that the
suite simulates scenarios that differ only elsewhere once.

Adding a simulator to the suite is one module defining such a class, and an entry point of
the group ``ddxval.simulators`` naming an instance (or ``--simulator module:attribute``): see
``ddxval.compare.simulators`` and ``docs/adding-a-simulator.md``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Hashable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from ddxval.errors import SimulationError
from ddxval.explanation import Explanation
from ddxval.scenario import Scenario
from ddxval.trajectory import Trajectory

THREADS_VARIABLE = "DDXVAL_MUJOCO_THREADS"
"""Environment variable: the threads a simulator's batch may use in this process (default: the
CPU count); a process that shares the machine with others (a Dask worker) sets it to its own
share. Named after the MuJoCo twin, the first simulator to read it."""


@dataclass(frozen=True)
class Failure:
    """A scenario a simulator could not simulate: recorded as a result, not raised.

    Attributes:
        simulator: the simulator's name.
        scenario: the scenario's name.
        time_s: simulated time reached when it failed, s (NaN if it never started).
        message: why, one line.
    """

    simulator: str
    scenario: str
    time_s: float
    message: str

    @classmethod
    def from_error(cls, simulator: str, scenario: str, error: SimulationError) -> Failure:
        """The record of a ``SimulationError``."""
        return cls(simulator, scenario, float(error.time_s), error.reason)

    def __str__(self) -> str:
        return (
            f"{self.simulator} failed on {self.scenario} at t = {self.time_s:.6g} s: {self.message}"
        )


@dataclass(frozen=True)
class Convergence:
    """A simulator's estimate of the exact solution of its own equations for one scenario.

    Attributes:
        method: one line saying how it was obtained (e.g. "Richardson, dt, dt/2, dt/4").
        converged: the estimate, on the scenario's sample times.
        uncertainty_m: how far ``converged`` itself may still be from the exact solution, as a
            final centre-of-mass position distance, m.
        info: facts about the estimate (observed order of convergence, tolerances...).
    """

    method: str
    converged: Trajectory
    uncertainty_m: float
    info: Mapping[str, float | int | str] = field(default_factory=dict)


def observed_order(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> float:
    """The observed order of convergence of runs at h, h/2, h/4: log2 of the ratio of their
    successive final-position changes (NaN where a change is exactly 0)."""
    first = np.linalg.norm(coarse.final_position_m - middle.final_position_m)
    second = np.linalg.norm(middle.final_position_m - fine.final_position_m)
    if first == 0.0 or second == 0.0:
        return math.nan
    return float(np.log2(first / second))


class Simulator(ABC):
    """Base class of the simulators the suite compares (see the module docstring)."""

    name: ClassVar[str]
    """Identifier: letters, digits and ``_``; key of its options and results."""
    label: ClassVar[str]
    """For legends, reports and the viewer, e.g. "MuJoCo twin"."""
    options_type: ClassVar[type]
    """Its options record: a frozen dataclass whose defaults are a valid configuration."""
    models_robots: ClassVar[bool] = False
    """Whether it simulates a user's own robot (``Scenario.robot``); the suite records a
    ``Failure`` of one that does not on such a scenario, instead of its run of the paper's."""

    def options(self, scenario: Scenario) -> object:
        """This simulator's options for ``scenario`` (its defaults if the scenario has none)."""
        return scenario.options_for(self.name, self.options_type)

    def run_key(self, scenario: Scenario) -> Hashable:
        """Everything this simulator's result depends on: two scenarios with equal keys give
        equal trajectories (but for their names), so a batch simulates each key once."""
        return (
            scenario.parameters,
            scenario.left_voltage,
            scenario.right_voltage,
            scenario.duration_s,
            scenario.sample_period_s,
            self.options(scenario),
            scenario.robot,
        )

    @abstractmethod
    def simulate(self, scenario: Scenario) -> Trajectory:
        """The trajectory on ``scenario.sample_times_s``; raises ``SimulationError`` on failure."""

    def simulate_batch(self, scenarios: Sequence[Scenario]) -> list[Trajectory | Failure]:
        """``simulate`` for each scenario, a ``Failure`` in place of each that raised."""
        return [self._attempt(scenario) for scenario in scenarios]

    @abstractmethod
    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        """For each scenario and its trajectory, the estimate of the exact solution."""

    def explain(
        self,
        scenario: Scenario,
        run: Trajectory,
        estimate: Convergence,
        reference: Trajectory,
        reference_estimate: Convergence,
    ) -> Explanation | None:
        """This simulator's divergence from the reference on ``scenario``, step by step, or None
        where it has no explanation (the default)."""
        return None

    def _attempt(self, scenario: Scenario) -> Trajectory | Failure:
        try:
            return self.simulate(scenario)
        except SimulationError as error:
            return Failure.from_error(self.name, scenario.name, error)
