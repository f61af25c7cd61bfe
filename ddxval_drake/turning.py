"""The Drake twin's divergence from the reference on a turning run, explained step by step.

With constant voltages U1 != U2 the robot turns, and both models reduce to one set of planar
equations (wheel 1 at y = +l rolls over the ground at v - l w_z, wheel 2 at v + l w_z, as in
the readout; v, u the chassis' forward and lateral (left) velocity in its own turning axes):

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

SAP's stopping tolerance (``contact`` item 4) does not freeze a turning robot. SAP checks its
criterion first at the previous step's velocities, where the residual is the step's momentum
change, dt |A^(1/2) a| over Drake's generalised velocities, and returns them unchanged if that
is <= eps_r |A^(1/2) v|. The planar joint's translational velocities are world-frame, so a
turning chassis' momentum keeps changing in a steady turn, by m v w_z per second (centripetal),
and the criterion would need w_z <= eps_r |A^(1/2) v| / (dt sqrt(m) v): 5.9e-3 rad/s at 10/15 V
and 1 ms, 235x less than the turn's. ``freeze_margin`` is that test (on a straight run
``budget.straight_run``'s), and it never passes in a turn: the chain's SAP step is zero.

What SAP does leave in a turn has no closed form: it must iterate every step, and it stops at
the first Newton iterate whose residual is below the tolerance, so each step keeps an error
up to that size whose direction and size depend on where the iterates land, not on the
equations. The runs show it along the chassis' forward and yaw velocities (the centripetal
part, far above the tolerance, is resolved), with the wheels' traction jumping between levels
from sample to sample (presumably as the number of iterations changes; pydrake does not report
it). Measured on the Drake twin (README): it sets in within 0.5 s of the time the momentum change
without its centripetal part falls to the tolerance (``leftover_onset_s``: 11.6 s at 10/15 V
and 1 ms, seen at 11.3 s), after which the chassis lags as if damped, by an amount growing as
dt shrinks; before it, the chain closes Drake's run to its first-order time-step error.

``turning_budget`` swaps one law or constant at a time: creep (the coulomb law -> Drake's
regularised law along the heading), rolling radius (r -> r_c), side-slip (u = 0 -> Drake's law
sideways), SAP's tolerance (the freeze test), each run integrated again (a stiff solver at
tight tolerances, so the steps' sizes are the models', not the integrator's).
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from ddxval.errors import ParameterError
from ddxval.parameters import RobotParameters
from ddxval_drake import contact
from ddxval_drake.budget import SETTLED_S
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
        freeze_time_step_s: the dt of SAP's freeze test; None: no freeze.
    """

    friction: Friction
    slip_scale_m_s: float
    radius_m: float
    side_slip: bool = False
    freeze_time_step_s: float | None = None

    def with_time_step(self, time_step_s: float) -> TurnModel:
        """The same model with SAP's freeze test at ``time_step_s``."""
        return dataclasses.replace(self, freeze_time_step_s=time_step_s)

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
    yaw_rate_rad_s, wheel_rad_s (w1, w2), and freeze_s (when SAP's freeze set in; the
    duration if it never did)."""

    position_m: Array
    path_m: float
    theta_rad: float
    v_m_s: float
    u_m_s: float
    yaw_rate_rad_s: float
    wheel_rad_s: Array
    freeze_s: float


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


def freeze_margin(
    p: RobotParameters, dt: float, state: Array, rates: Array, centripetal: bool = True
) -> float:
    """dt |A^(1/2) a| - eps_r |A^(1/2) v| over Drake's generalised velocities (the planar
    joint's world-frame ones): SAP returns the previous velocities where it is <= 0. Without
    ``centripetal`` the momentum change leaves out the turn's m v w_z (``leftover_onset_s``)."""
    wheel = p.rotor_inertia_kg_m2 + dt * p.viscous_friction_Nm_s_per_rad
    w, (v, u, yaw_rate) = state[2:4], state[4:7]
    dw, (dv, du, dyaw) = rates[2:4], rates[4:7]
    # World-frame acceleration, resolved on the heading and the left axis.
    heading, left = dv - u * yaw_rate, du + (v * yaw_rate if centripetal else 0.0)
    step = np.sqrt(
        p.mass_kg * (heading**2 + left**2) + p.yaw_inertia_kg_m2 * dyaw**2 + wheel * dw @ dw
    )
    scale = np.sqrt(p.mass_kg * (v * v + u * u) + p.yaw_inertia_kg_m2 * yaw_rate**2 + wheel * w @ w)
    return float(dt * step - contact.SAP_RELATIVE_TOLERANCE * scale)


def turning_run(
    parameters: RobotParameters, voltages_V: tuple[float, float], duration_s: float,
    model: TurnModel,
) -> TurningRun:  # fmt: skip
    """Integrate the turning equations from rest; freeze as SAP does if the model says so."""
    p, volts = parameters, np.asarray(voltages_V, dtype=float)

    def rates(_: float, state: Array) -> Array:
        return _rates(p, volts, model, state)

    events = []
    if model.freeze_time_step_s is not None:
        dt = model.freeze_time_step_s

        def freeze(t: float, state: Array) -> float:
            return 1.0 if t < SETTLED_S else freeze_margin(p, dt, state, rates(t, state))

        freeze.terminal = True  # type: ignore[attr-defined]
        freeze.direction = -1  # type: ignore[attr-defined]
        events.append(freeze)
    solution = solve_ivp(
        rates, (0.0, duration_s), np.zeros(11), method=METHOD, rtol=1e-10, atol=1e-12,
        events=events,
    )  # fmt: skip
    t_end, state = float(solution.t[-1]), solution.y[:, -1]
    v, u, yaw_rate, x, y, theta, path = state[4:]
    # Frozen, Drake keeps its generalised velocities: the world-frame ones and the yaw rate.
    held = duration_s - t_end
    world = np.array([v * np.cos(theta) - u * np.sin(theta), v * np.sin(theta) + u * np.cos(theta)])
    return TurningRun(
        position_m=np.array([x, y]) + world * held,
        path_m=float(path + np.hypot(v, u) * held),
        theta_rad=float(theta + yaw_rate * held),
        v_m_s=float(v),
        u_m_s=float(u),
        yaw_rate_rad_s=float(yaw_rate),
        wheel_rad_s=state[2:4].copy(),
        freeze_s=t_end,
    )


@dataclass(frozen=True)
class TurningBudget:
    """The steps from the reference to Drake on a turning run: each step's move of the final
    (x, y), m, and the chain's runs (``TurningRun``: reference, creep, rolling radius,
    side-slip, Drake with SAP's freeze test) with the models they ran (``TurnModel``)."""

    creep_m: Array
    rolling_radius_m: Array
    side_slip_m: Array
    sap_tolerance_m: Array
    runs: tuple[TurningRun, ...]
    models: tuple[TurnModel, ...]

    @property
    def reference(self) -> TurningRun:
        """The reference's run (its coulomb law)."""
        return self.runs[0]

    @property
    def drake(self) -> TurningRun:
        """Drake's equations with SAP's freeze test, the end of the chain."""
        return self.runs[-1]


def turning_budget(
    parameters: RobotParameters, options: DrakeOptions, voltages_V: tuple[float, float],
    duration_s: float, reference_slip_scale_m_s: float,
) -> TurningBudget:  # fmt: skip
    """The chain reference -> creep -> rolling radius -> side-slip -> SAP tolerance."""
    p = parameters
    v_s, r = options.stiction_tolerance_m_s, p.wheel_radius_m
    r_e = contact.rolling_radius_m(p, options)
    models = (
        TurnModel("coulomb", reference_slip_scale_m_s, r),
        TurnModel("drake", v_s, r),
        TurnModel("drake", v_s, r_e),
        TurnModel("drake", v_s, r_e, side_slip=True),
        TurnModel("drake", v_s, r_e, side_slip=True, freeze_time_step_s=options.time_step_s),
    )
    runs = tuple(turning_run(p, voltages_V, duration_s, model) for model in models)
    steps = [after.position_m - before.position_m for before, after in itertools.pairwise(runs)]
    return TurningBudget(*steps, runs=runs, models=models)


def leftover_onset_s(
    parameters: RobotParameters, options: DrakeOptions, voltages_V: tuple[float, float],
    duration_s: float,
) -> float:  # fmt: skip
    """When the turn's momentum change without its centripetal part falls to SAP's tolerance
    (``freeze_margin`` without it), s; the duration if it never does. Measured: SAP's
    leftover sets in within 0.5 s of it (module docstring)."""
    p, dt = parameters, options.time_step_s
    model = TurnModel(
        "drake", options.stiction_tolerance_m_s, contact.rolling_radius_m(p, options), True
    )
    volts = np.asarray(voltages_V, dtype=float)

    def rates(_: float, state: Array) -> Array:
        return _rates(p, volts, model, state)

    def onset(t: float, state: Array) -> float:
        if t < SETTLED_S:
            return 1.0
        return freeze_margin(p, dt, state, rates(t, state), centripetal=False)

    onset.terminal = True  # type: ignore[attr-defined]
    onset.direction = -1  # type: ignore[attr-defined]
    solution = solve_ivp(
        rates, (0.0, duration_s), np.zeros(11), method=METHOD, rtol=1e-10, atol=1e-12,
        events=[onset],
    )  # fmt: skip
    return float(solution.t[-1])
