"""The Drake twin's divergence from the reference on a turning run, explained step by step.

With voltages U1(t), U2(t) (a scenario's profiles; U1 != U2 turns the robot) both models
reduce to one set of planar equations (wheel 1 at y = +l rolls over the ground at v - l w_z,
wheel 2 at v + l w_z, as in the readout; v, u the chassis' forward and lateral (left)
velocity in its own turning axes):

    L di_n/dt = U_n - R i_n - k w_n,        J dw_n/dt = k i_n - B w_n - r_c F_n,
    m (dv/dt - u w_z) = F_1 + F_2,          Iz dw_z/dt = l (F_2 - F_1),
    m (du/dt + v w_z) = G_1 + G_2           (side-slip; without it u = 0),

F_n, G_n the floor's forward and lateral force on wheel n, functions of its slip
s_n = r_c w_n - (v -/+ l w_z) and of u (the contact points lie on the axle through the centre
of mass, so they slide sideways at u):

- the reference on its ``coulomb`` law: F_n = mu N tanh(s_n / v_ref), r_c = r, u = 0 (its
  chassis has no lateral velocity);
- Drake: its regularised friction acts on each contact's whole sliding velocity (``contact``
  item 3, the soft norm plus eps being sqrt(|v_t|^2 + v_s^2)): (F_n, G_n) = mu N (s_n, -u) /
  sqrt(s_n^2 + u^2 + v_s^2), isotropic, slope mu N / v_s both ways at zero slip; r_c = r -
  sink / 2. In a steady turn (F_n ~ 0) the lateral row gives 2 mu N |u| / sqrt(u^2 + v_s^2)
  = m v w_z, so u = -v_s q / sqrt(1 - q^2), q = m v w_z / (2 mu N): the wheels creep outwards,
  2.53e-5 m/s at 10/15 V (v = 1.041 m/s, w_z = 1.388 rad/s; the linear slope alone gives
  -m v w_z / (2 mu N / v_s), 3% less).

What SAP's stopping test leaves is not a law of the equations but of the solver's iterates
(``sap``: the replica of Drake's step, checked against Drake's own steps to round-off). A
straight run freezes: near its steady state the step's momentum change falls below eps_r of
the momentum at the previous velocities, and SAP returns them (``contact`` item 4; the closed
form of ``budget``). A turning robot never freezes (the planar joint's velocities are
world-frame, so a steady turn still changes the chassis' momentum by m v w_z per second, far
above the tolerance) but, once one Newton step from the previous velocities lands within the
tolerance, SAP returns that iterate with what it keeps: up to eps_r of the momentum each step,
acting like a force of order eps_r / dt. In the replica it sets in where the exits turn from
two Newton steps to one (13.5, 11.3, 9.7 s at 2, 1, 0.5 ms at 10/15 V), after which the
chassis lags as if damped, by an amount growing as dt shrinks.

``turning_budget`` swaps one law or constant at a time: creep (the coulomb law -> Drake's
regularised law along the heading), rolling radius (r -> r_c), side-slip (u = 0 -> Drake's law
sideways), each run integrated again (a stiff solver at tight tolerances, so the steps' sizes
are the models', not the integrator's); the last is Drake's equations in continuous time. Then
``SAP's stopping``: the replica of Drake's run with Drake's stopping test minus the replica
with every step solved to round-off, both at Drake's dt. What remains between Drake's run and
the chain's end plus that step is the replica solved to round-off minus the continuous
equations: Drake's time stepping alone, first order in dt.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from ddxval.errors import ParameterError
from ddxval.parameters import RobotParameters
from ddxval.scenario import Scenario
from ddxval.voltage import Constant, VoltageProfile
from ddxval_drake import contact, sap
from ddxval_drake.options import DrakeOptions

Array = NDArray[np.float64]
WHERE = "turning budget"

Friction = Literal["coulomb", "drake"]
METHOD = "BDF"
"""The chain's stiff integrator. Radau, on a spin in place under Drake's law, takes minutes for
seconds (its finite-difference Jacobian's step factors overflow where columns have no effect,
and its steps collapse); BDF takes 0.2 s there and agrees with Radau to every printed digit on
a turn (10/15 V, 6 s)."""


@dataclass(frozen=True)
class TurnModel:
    """The laws and constants of the turning equations (module docstring), SI units.

    Attributes:
        friction: ``coulomb``, the reference's F = mu N tanh(slip / v); ``drake``, Drake's
            regularised law on each contact's whole sliding velocity s (along the heading and
            sideways), -mu N s / sqrt(|s|^2 + v^2) (``contact`` item 3: the soft norm plus
            eps is exactly that root).
        slip_scale_m_s: v of the law (the reference's v_ref, Drake's v_s).
        radius_m: the radius r_c the wheels roll on.
        side_slip: whether the chassis has a lateral velocity u (Drake's law only).
    """

    friction: Friction
    slip_scale_m_s: float
    radius_m: float
    side_slip: bool = False

    def __post_init__(self) -> None:
        if self.side_slip and self.friction != "drake":
            # The coulomb law has no lateral row: u would drift unresisted.
            raise ParameterError("side_slip", self.side_slip, "only with friction = drake", WHERE)


def _traction_N(p: RobotParameters, model: TurnModel, slip_m_s: Array, u_m_s: float) -> Array:
    """Each wheel's (forward, lateral) force from its slip r_c w - v_n and the chassis' u."""
    load, scale = p.friction_coefficient * p.wheel_normal_load_N, model.slip_scale_m_s
    if model.friction == "coulomb":
        return np.stack([load * np.tanh(slip_m_s / scale), np.zeros(2)])
    return (
        load * np.stack([slip_m_s, np.full(2, -u_m_s)]) / np.sqrt(slip_m_s**2 + u_m_s**2 + scale**2)
    )


@dataclass(frozen=True)
class TurningRun:
    """The turning equations' final state: position_m (x, y), path_m (the distance the
    centre of mass travelled), theta_rad, the chassis' v_m_s, u_m_s (forward, lateral),
    yaw_rate_rad_s and wheel_rad_s (w1, w2)."""

    position_m: Array
    path_m: float
    theta_rad: float
    v_m_s: float
    u_m_s: float
    yaw_rate_rad_s: float
    wheel_rad_s: Array


Voltages = tuple[VoltageProfile | float, VoltageProfile | float]
"""The left and right motors' voltages: profiles, or constants in volts."""


def _profiles(voltages: Voltages) -> tuple[VoltageProfile, VoltageProfile]:
    left, right = (Constant(float(u)) if isinstance(u, (int, float)) else u for u in voltages)
    return left, right  # type: ignore[return-value]


def _rates(p: RobotParameters, voltages_V: Array, model: TurnModel, state: Array) -> Array:
    """d/dt of (i1, i2, w1, w2, v, u, w_z, x, y, theta, path)."""
    i, w, (v, u, yaw_rate, _, _, theta, _) = state[0:2], state[2:4], state[4:]
    r_c, half_axle, m = model.radius_m, p.half_axle_m, p.mass_kg
    ground = v + np.array([-half_axle, half_axle]) * yaw_rate
    force, lateral = _traction_N(p, model, r_c * w - ground, u)
    k = p.motor_constant_Nm_per_A
    di = (voltages_V - p.resistance_ohm * i - k * w) / p.inductance_H
    dw = (k * i - p.viscous_friction_Nm_s_per_rad * w - r_c * force) / p.rotor_inertia_kg_m2
    dv = (force[0] + force[1]) / m + u * yaw_rate
    du = (lateral[0] + lateral[1]) / m - v * yaw_rate if model.side_slip else 0.0
    dyaw = half_axle * (force[1] - force[0]) / p.yaw_inertia_kg_m2
    dx = v * np.cos(theta) - u * np.sin(theta)
    dy = v * np.sin(theta) + u * np.cos(theta)
    return np.concatenate([di, dw, [dv, du, dyaw, dx, dy, yaw_rate, np.hypot(v, u)]])


def turning_run(
    parameters: RobotParameters, voltages: Voltages, duration_s: float, model: TurnModel,
) -> TurningRun:  # fmt: skip
    """Integrate the turning equations from rest, restarting at the voltages' breakpoints."""
    p = parameters
    left, right = _profiles(voltages)

    def rates(t: float, state: Array) -> Array:
        volts = np.array([float(left(t)), float(right(t))])
        return _rates(p, volts, model, state)

    inner = {t for u in (left, right) for t in u.breakpoints_s if 0.0 < t < duration_s}
    edges = [0.0, *sorted(inner), duration_s]
    state = np.zeros(11)
    for start, end in itertools.pairwise(edges):
        solution = solve_ivp(
            rates, (start, end), state, method=METHOD, rtol=1e-10, atol=1e-12,
        )  # fmt: skip
        state = solution.y[:, -1]
    v, u, yaw_rate, x, y, theta, path = state[4:]
    return TurningRun(
        position_m=np.array([x, y]),
        path_m=float(path),
        theta_rad=float(theta),
        v_m_s=float(v),
        u_m_s=float(u),
        yaw_rate_rad_s=float(yaw_rate),
        wheel_rad_s=state[2:4].copy(),
    )


@dataclass(frozen=True)
class TurningBudget:
    """The steps from the reference to Drake on a turning run: each step's move of the final
    (x, y), m; the chain's runs (``TurningRun``: reference, creep, rolling radius, side-slip)
    with the models they ran (``TurnModel``); and the replicas of Drake's run at its dt
    (``sap.ReplicaRun``) with Drake's stopping test (``stopping``) and with every step solved
    to round-off (``exact``), whose difference is SAP's stopping step."""

    creep_m: Array
    rolling_radius_m: Array
    side_slip_m: Array
    sap_stopping_m: Array
    runs: tuple[TurningRun, ...]
    models: tuple[TurnModel, ...]
    stopping: sap.ReplicaRun
    exact: sap.ReplicaRun

    @property
    def reference(self) -> TurningRun:
        """The reference's run (its coulomb law)."""
        return self.runs[0]

    @property
    def drake(self) -> TurningRun:
        """Drake's equations in continuous time, the end of the chain's runs."""
        return self.runs[-1]

    @property
    def end_m(self) -> Array:
        """Where the steps lead: the chain's end plus SAP's stopping step, (x, y), m."""
        return self.drake.position_m + self.sap_stopping_m


def budget_scenario(
    parameters: RobotParameters, options: DrakeOptions, voltages: Voltages, duration_s: float,
) -> Scenario:  # fmt: skip
    """The scenario the budget's replicas run (sampled at its start and end only)."""
    left, right = _profiles(voltages)
    return Scenario("turning_budget", duration_s, left, right, parameters=parameters,
                    sample_period_s=duration_s, options={"drake": options})  # fmt: skip


def turning_budget(
    parameters: RobotParameters, options: DrakeOptions, voltages: Voltages,
    duration_s: float, reference_slip_scale_m_s: float,
) -> TurningBudget:  # fmt: skip
    """The chain reference -> creep -> rolling radius -> side-slip -> SAP's stopping."""
    p = parameters
    v_s, r = options.stiction_tolerance_m_s, p.wheel_radius_m
    r_e = contact.rolling_radius_m(p, options)
    models = (
        TurnModel("coulomb", reference_slip_scale_m_s, r),
        TurnModel("drake", v_s, r),
        TurnModel("drake", v_s, r_e),
        TurnModel("drake", v_s, r_e, side_slip=True),
    )
    runs = tuple(turning_run(p, voltages, duration_s, model) for model in models)
    steps = [after.position_m - before.position_m for before, after in itertools.pairwise(runs)]
    scenario = budget_scenario(p, options, voltages, duration_s)
    stopping = sap.replicate(scenario, options)
    exact = sap.replicate(scenario, options, sap.ROUND_OFF_TOLERANCE)
    shift = stopping.final_position_m - exact.final_position_m
    return TurningBudget(*steps, shift, runs=runs, models=models, stopping=stopping, exact=exact)
