"""The Drake twin's divergence from the reference on a straight run, explained step by step.

With equal constant voltages U the robot drives straight and both models reduce to the same
three linear equations per side (wheel 1 = wheel 2), differing only in their constants:

    L di/dt = U - R i - k w,   J dw/dt = k i - B w - r_c F,   m dv/dt = 2 F,   F = c (r_c w - v)

- the reference on its ``coulomb`` law F = mu N tanh(slip / v_ref), linear for the slips of a
  straight run (|slip| << v_ref): c = mu N / v_ref, r_c = r;
- Drake: c = mu N / v_s (``contact`` item 3), r_c = r - sink / 2 (items 1, 2), and SAP's
  stopping tolerance (item 4): the velocities freeze at the first instant t_f where the step's
  scaled momentum change dt |A^(1/2) a| falls to eps_r |A^(1/2) v| (A = diag(J + dt B, J + dt B,
  m) on the two wheels and the chassis' forward motion), after which v stays at v(t_f).

Each step swaps one of these and integrates the equations again (a stiff solver at tight
tolerances, so the steps' sizes are the models', not the integrator's): creep (c_ref -> c_drake),
rolling radius (r -> r_e), SAP's tolerance (the freeze). What remains between Drake's run and
their sum is Drake's own time discretisation, of order dt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp

from ddxval.parameters import RobotParameters
from ddxval_drake import contact
from ddxval_drake.options import DrakeOptions

SETTLED_S = 0.5
"""The freeze is looked for after this time, s (at rest the criterion holds trivially)."""


@dataclass(frozen=True)
class StraightRun:
    """The linear straight-run model's final state: x_m travelled, w_rad_s, v_m_s, freeze_s."""

    x_m: float
    w_rad_s: float
    v_m_s: float
    freeze_s: float


@dataclass(frozen=True)
class StraightBudget:
    """The steps from the reference to Drake on a straight run, m of final x.

    Attributes:
        reference: the reference's straight run (its coulomb law, linearised).
        creep_m, rolling_radius_m, sap_tolerance_m: what each step moves the final x.
        drake: the end of the chain, Drake's equations with SAP's freeze.
    """

    reference: StraightRun
    creep_m: float
    rolling_radius_m: float
    sap_tolerance_m: float
    drake: StraightRun


def straight_run(
    parameters: RobotParameters,
    voltage_V: float,
    duration_s: float,
    creep_N_s_per_m: float,
    radius_m: float,
    freeze_time_step_s: float | None = None,
) -> StraightRun:
    """Integrate the straight-run equations (module docstring); freeze as SAP does if asked."""
    p = parameters
    k, resistance, inductance = p.motor_constant_Nm_per_A, p.resistance_ohm, p.inductance_H
    inertia, damping, mass = p.rotor_inertia_kg_m2, p.viscous_friction_Nm_s_per_rad, p.mass_kg

    def rates(_: float, state: np.ndarray) -> list[float]:
        i, w, v, _x = state
        force = creep_N_s_per_m * (radius_m * w - v)
        return [
            (voltage_V - resistance * i - k * w) / inductance,
            (k * i - damping * w - radius_m * force) / inertia,
            2.0 * force / mass,
            v,
        ]

    events = []
    if freeze_time_step_s is not None:
        dt = freeze_time_step_s
        wheel = inertia + dt * damping

        def freeze(t: float, state: np.ndarray) -> float:
            if t < SETTLED_S:
                return 1.0
            _, dw, dv, _ = rates(t, state)
            step = dt * np.sqrt(2.0 * wheel * dw * dw + mass * dv * dv)
            scale = np.sqrt(2.0 * wheel * state[1] ** 2 + mass * state[2] ** 2)
            return float(step - contact.SAP_RELATIVE_TOLERANCE * scale)

        freeze.terminal = True  # type: ignore[attr-defined]
        freeze.direction = -1  # type: ignore[attr-defined]
        events.append(freeze)
    solution = solve_ivp(
        rates, (0.0, duration_s), [0.0] * 4, method="Radau", rtol=1e-10, atol=1e-12, events=events
    )
    t_end = float(solution.t[-1])
    _, w, v, x = solution.y[:, -1]
    return StraightRun(float(x + v * (duration_s - t_end)), float(w), float(v), t_end)


def straight_budget(
    parameters: RobotParameters,
    options: DrakeOptions,
    voltage_V: float,
    duration_s: float,
    reference_slip_scale_m_s: float,
) -> StraightBudget:
    """The chain reference -> creep -> rolling radius -> SAP tolerance (module docstring)."""
    p = parameters
    load = p.friction_coefficient * p.wheel_normal_load_N
    r, r_e = p.wheel_radius_m, contact.rolling_radius_m(p, options)
    c_drake = contact.creep_damping_N_s_per_m(p, options)
    reference = straight_run(p, voltage_V, duration_s, load / reference_slip_scale_m_s, r)
    creep = straight_run(p, voltage_V, duration_s, c_drake, r)
    radius = straight_run(p, voltage_V, duration_s, c_drake, r_e)
    drake = straight_run(p, voltage_V, duration_s, c_drake, r_e, options.time_step_s)
    return StraightBudget(
        reference=reference,
        creep_m=creep.x_m - reference.x_m,
        rolling_radius_m=radius.x_m - creep.x_m,
        sap_tolerance_m=drake.x_m - radius.x_m,
        drake=drake,
    )
