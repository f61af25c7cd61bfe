"""The bond-graph reference as a simulator of the suite: scenario in, ``Trajectory`` out.

``simulate_reference`` integrates the robot's derived state equations (``reference.robot``) with
``solve_ivp`` at the scenario's reference options; its numerical uncertainty
(``ReferenceSimulator.convergence``) is a second solve at tolerances ``TIGHTENING`` times tighter,
the error of a tolerance-controlled solve scaling with its tolerance.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from bgmodel.errors import SimulationFailedError
from bgmodel.expr import Expr
from bgmodel.simulate import simulate
from ddxval.errors import SimulationError
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.soft_contact import soft_contact
from ddxval.trajectory import Array, Trajectory
from ddxval.voltage import Constant, VoltageProfile
from reference.options import ReferenceOptions
from reference.robot import SIDES, model_key, parameter_values, robot_model

NAME = "reference"
TRAJECTORY_SIGNALS: dict[str, str] = {
    "v": "chassis.v",
    "theta_dot": "chassis.theta_dot",
    "w1": "left.w",
    "w2": "right.w",
    "i1": "left.i",
    "i2": "right.i",
    "F1": "F1",
    "F2": "F2",
}
"""Trajectory series -> the robot graph's detector signal (``reference.robot``)."""
INPUTS = {"left_voltage": "left.U", "right_voltage": "right.U"}
"""Scenario voltage profile -> the robot graph's input (the motor parts' effort sources)."""
TIGHTENING = 100.0
"""The convergence solve runs at rtol / TIGHTENING and atol / TIGHTENING."""
TIGHTEST_RTOL = 1e-13
"""solve_ivp cannot go much below 100 machine epsilons; tighter requests stop here."""


def reference_options(scenario: Scenario) -> ReferenceOptions:
    """The scenario's reference options (defaults if it has none)."""
    return scenario.options_for(NAME, ReferenceOptions)


def simulate_reference(scenario: Scenario) -> Trajectory:
    """Simulate a scenario with the bond-graph reference; raises SimulationError on failure."""
    options = reference_options(scenario)
    model = robot_model(*model_key(options))
    eq = model.equations
    breakpoints = sorted(
        {*scenario.left_voltage.breakpoints_s, *scenario.right_voltage.breakpoints_s}
    )
    t = scenario.sample_times_s
    inputs = {name: _engine_input(getattr(scenario, profile)) for profile, name in INPUTS.items()}
    try:
        result = simulate(
            model,
            (0.0, scenario.duration_s),
            parameters=parameter_values(scenario.parameters, options),
            inputs=inputs,
            t_eval=t,
            method=options.method,
            rtol=options.rtol,
            atol=options.atol,
            breakpoints=breakpoints,
        )
        result.raise_for_status()
    except SimulationFailedError as error:  # the engine's own error, in the suite's words
        raise SimulationError(NAME, error.time_s, error.reason) from error
    outputs: dict[str, Expr] = {key: eq.signals[name] for key, name in TRAJECTORY_SIGNALS.items()}
    lateral = "chassis.u" in eq.signals
    if lateral:
        outputs["lateral_velocity_m_s"] = eq.signals["chassis.u"]
        for side in SIDES:
            outputs[f"lateral{side}_N"] = _lateral_force(eq.efforts, side)
    values = dict(zip(outputs, result.evaluate(list(outputs.values())), strict=True))
    p = scenario.parameters
    normal = p.wheel_normal_load_N * np.ones_like(t)
    extras = {name: values[name] for name in outputs if name not in TRAJECTORY_SIGNALS}
    if options.contact_law == "soft":
        contact = soft_contact(p, options.soft)
        radius = parameter_values(p, options)["rho"]
        for side in SIDES:
            extras[f"sink{side}_m"] = contact.sink_m * np.ones_like(t)
            extras[f"rolling_radius{side}_m"] = radius * np.ones_like(t)
    v, theta_dot = values["v"], values["theta_dot"]
    return Trajectory(
        simulator=NAME,
        scenario=scenario.name,
        t=t,
        x=result.state("chassis.x"),
        y=result.state("chassis.y"),
        theta=result.state("chassis.theta"),
        v=v,
        theta_dot=theta_dot,
        w1=values["w1"],
        w2=values["w2"],
        i1=values["i1"],
        i2=values["i2"],
        F1=values["F1"],
        F2=values["F2"],
        slip1=_slip(p.wheel_radius_m, values["w1"], v - p.half_axle_m * theta_dot),
        slip2=_slip(p.wheel_radius_m, values["w2"], v + p.half_axle_m * theta_dot),
        N1=normal,
        N2=normal.copy(),
        extras=extras,
        info={
            "contact_law": options.contact_law,
            "soft_effects": ", ".join(options.soft_effects)
            if options.contact_law == "soft"
            else "",
            "method": options.method,
            "rtol": options.rtol,
            "atol": options.atol,
            "nfev": result.nfev,
        },
    )


def _engine_input(profile: VoltageProfile) -> float | VoltageProfile:
    """A constant voltage as the number it is (the engine then builds no input function)."""
    return float(profile.voltage_V) if isinstance(profile, Constant) else profile


def _slip(radius_m: float, w: Array, wheel_centre_speed: Array) -> Array:
    """The shared convention: r w - (forward speed of the wheel centre), nominal r, m/s."""
    return radius_m * w - wheel_centre_speed


def _lateral_force(efforts: dict[str, Expr], side: str) -> Expr:
    """Ground force on a wheel along the chassis' left axis: jdot source - creep - inertia."""
    force = -efforts[f"lat_c{side}"]
    if f"lat_j{side}" in efforts:
        force = force + efforts[f"lat_j{side}"] - efforts[f"lat_m{side}"]
    return force


def tightened(options: ReferenceOptions) -> ReferenceOptions:
    """The options of the convergence solve: tolerances TIGHTENING times tighter."""
    rtol = max(options.rtol / TIGHTENING, TIGHTEST_RTOL)
    factor = options.rtol / rtol
    return replace(options, rtol=rtol, atol=options.atol / factor)


class ReferenceSimulator(Simulator):
    """The bond-graph reference (``reference.robot`` on ``bgmodel``)."""

    name = NAME
    label = "bond-graph reference"
    options_type = ReferenceOptions

    def simulate(self, scenario: Scenario) -> Trajectory:
        return simulate_reference(scenario)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        """A solve at tighter tolerances; its own error is estimated as the nominal solve's
        error (the difference) scaled down by the tightening, error being proportional to the
        tolerance for these error-controlled methods."""
        out: list[Convergence | Failure] = []
        for scenario, nominal in zip(scenarios, trajectories, strict=True):
            options = reference_options(scenario)
            tight = tightened(options)
            converged = self._attempt(scenario.with_options(NAME, tight))
            if isinstance(converged, Failure):
                out.append(converged)
                continue
            factor = options.rtol / tight.rtol
            gap = float(np.linalg.norm(converged.final_position_m - nominal.final_position_m))
            out.append(
                Convergence(
                    method=f"solve at rtol {tight.rtol:g}, atol {tight.atol:g}",
                    converged=converged,
                    uncertainty_m=gap / factor if factor > 1 else gap,
                    info={"rtol": tight.rtol, "atol": tight.atol, "tightening": factor},
                )
            )
        return out


SIMULATOR = ReferenceSimulator()
