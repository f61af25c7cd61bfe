"""The kinematic unicycle: a third simulator for ddxval, small on purpose (what a plugin takes).

No slip and no chassis dynamics: each wheel's speed relaxes towards its motor's free-running
speed U k / (R B + k^2) with a first-order lag of ``time_constant_s``, solved exactly for the
voltage held over each output interval; then v = r (w1 + w2) / 2, theta_dot = r (w2 - w1) / (2 l),
and the pose by the trapezoidal rule. Its numerical uncertainty (``convergence``) is the same
model on a grid ten times finer.

ddxval finds it through the entry point ``unicycle = "ddxval_unicycle:SIMULATOR"`` of the group
``ddxval.simulators`` (this distribution's ``pyproject.toml``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.integrate import cumulative_trapezoid

from ddxval.errors import ParameterError
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory

REFINEMENT = 10
"""How many times finer the grid of the convergence estimate is."""


@dataclass(frozen=True)
class UnicycleOptions:
    """The unicycle's options (a scenario's ``unicycle = { ... }`` table).

    Attributes:
        time_constant_s: the wheels' first-order lag, s (> 0).
    """

    time_constant_s: float = 1.7

    def __post_init__(self) -> None:
        if not self.time_constant_s > 0:
            raise ParameterError("time_constant_s", self.time_constant_s, "> 0", "unicycle")


class UnicycleSimulator(Simulator):
    """The kinematic unicycle (module docstring)."""

    name = "unicycle"
    label = "kinematic unicycle"
    options_type = UnicycleOptions

    def simulate(self, scenario: Scenario) -> Trajectory:
        return self._run(scenario, scenario.sample_times_s)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        out: list[Convergence | Failure] = []
        for scenario, nominal in zip(scenarios, trajectories, strict=True):
            fine = np.linspace(0.0, scenario.duration_s, REFINEMENT * (nominal.t.size - 1) + 1)
            converged = self._run(scenario, fine).resample(nominal.t)
            gap = float(np.linalg.norm(converged.final_position_m - nominal.final_position_m))
            # The trapezoidal rule's error falls as h^2: the finer grid's own is ~1/100 of the
            # gap; 1/REFINEMENT is a generous bound on it.
            out.append(Convergence(f"{REFINEMENT} x finer grid", converged, gap / REFINEMENT))
        return out

    def _run(self, scenario: Scenario, t: np.ndarray) -> Trajectory:
        p = scenario.parameters
        tau = self.options(scenario).time_constant_s  # type: ignore[attr-defined]
        k, resistance, b = (
            p.motor_constant_Nm_per_A,
            p.resistance_ohm,
            p.viscous_friction_Nm_s_per_rad,
        )
        gain = k / (resistance * b + k * k)
        decay = np.exp(-np.diff(t) / tau)
        speeds = []
        for profile in (scenario.left_voltage, scenario.right_voltage):
            target = gain * profile(t[:-1])
            w = np.zeros_like(t)
            for j, (a, goal) in enumerate(zip(decay, target, strict=True)):
                w[j + 1] = goal + (w[j] - goal) * a
            speeds.append(w)
        w1, w2 = speeds
        r, half_axle = p.wheel_radius_m, p.half_axle_m
        v, theta_dot = r * (w1 + w2) / 2, r * (w2 - w1) / (2 * half_axle)
        theta = cumulative_trapezoid(theta_dot, t, initial=0.0)
        x = cumulative_trapezoid(v * np.cos(theta), t, initial=0.0)
        y = cumulative_trapezoid(v * np.sin(theta), t, initial=0.0)
        zero, load = np.zeros_like(t), np.full_like(t, p.wheel_normal_load_N)
        currents = [
            (profile(t) - k * w) / resistance
            for profile, w in ((scenario.left_voltage, w1), (scenario.right_voltage, w2))
        ]
        return Trajectory(self.name, scenario.name, t, x, y, theta, v, theta_dot, w1, w2,
                          currents[0], currents[1], zero, zero, zero, zero, load, load)  # fmt: skip


SIMULATOR = UnicycleSimulator()
"""The instance the entry point names."""
