"""A third simulator, small on purpose: what adding one to the suite takes (one module like this,
plus ``ddxval.compare.simulators.register``).

The kinematic unicycle: no slip, no chassis dynamics; each wheel's speed relaxes towards its
motor's free-running speed U k / (R B + k^2) with a first-order lag of ``time_constant_s``,
solved exactly for voltages held over each output interval; then v = r (w1 + w2) / 2,
theta_dot = r (w2 - w1) / (2 l), and the pose by the trapezoidal rule.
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


@dataclass(frozen=True)
class KinematicOptions:
    """Attributes: time_constant_s: the wheels' lag, s (> 0)."""

    time_constant_s: float = 1.7

    def __post_init__(self) -> None:
        if not self.time_constant_s > 0:
            raise ParameterError("time_constant_s", self.time_constant_s, "> 0", "kinematic")


class KinematicSimulator(Simulator):
    name = "kinematic"
    label = "kinematic unicycle"
    options_type = KinematicOptions

    def simulate(self, scenario: Scenario) -> Trajectory:
        return self._run(scenario, scenario.sample_times_s)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        out: list[Convergence | Failure] = []
        for scenario, nominal in zip(scenarios, trajectories, strict=True):
            fine = np.linspace(0.0, scenario.duration_s, 10 * (nominal.t.size - 1) + 1)
            converged = self._run(scenario, fine).resample(nominal.t)
            gap = float(np.linalg.norm(converged.final_position_m - nominal.final_position_m))
            out.append(Convergence("10 x finer grid", converged, gap / 10))
        return out

    def _run(self, scenario: Scenario, t: np.ndarray) -> Trajectory:
        p = scenario.parameters
        tau = scenario.options_for(self.name, KinematicOptions).time_constant_s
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
        r, l = p.wheel_radius_m, p.half_axle_m  # noqa: E741
        v, theta_dot = r * (w1 + w2) / 2, r * (w2 - w1) / (2 * l)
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


SIMULATOR = KinematicSimulator()
