"""Closed-form predictions of the planar robot's path under each contact model of the budget.

The error budget (``budget``) re-simulates the bond-graph reference with one more
modelling difference aligned to MuJoCo at each step; before that, this module *predicts* what
each step will do, from hand-derived linear equations solved in closed form, independently of
the bond-graph engine. A step whose prediction and re-simulation disagree has a cause nobody
understood.

The model (planar, chassis axes turning with the heading theta, wheel 1 on the left at +l):
generalised velocities nu = (v, omega, w1, w2, u): forward and lateral chassis speed v, u, yaw
rate omega, wheel speeds w1, w2; M = diag(m, Iz, J, J, m). Each wheel contact has a
longitudinal row J_j nu = v -+ l omega - rho w_j (the contact point's forward sliding velocity,
minus the slip) and, with side-slip, a lateral row J nu = u. A row's friction force is

    f = -c (J nu) - m_c (J nu' + kappa),   kappa = -u omega (longitudinal), +v omega (lateral),

c the creep damping, m_c the contact mass (MuJoCo's J qacc in chassis axes, see
``ddxval.reference.robot``; m_c = 0 without contact inertia). The chassis' own rotating-frame
terms are
g = (m u omega, 0, 0, 0, -m v omega). MuJoCo's torsional and rolling rows (condim 4 and 6) are
rows of the same law (``ddxval.rotational_friction``): each wheel's torsional row J nu = l_s omega
and rolling row J nu = l_r w_j, l_j = mu_j / mu, with kappa = 0. With the motors' torques
tau = k i - B w on w1, w2:

    (M + m_c sum J^T J) nu' = tau - c sum J^T J nu + g - m_c sum J^T kappa,
    L i' = U - R i - k w.

A user's robot driven by torque motors or velocity servos has no currents: its wheels' torques
are tau = g_u U - (B + g_w) w, U its commands clamped as MuJoCo clamps them (``DriveLaw``).

Without side-slip u is held at 0 (the paper's no-side-slip kinematics); with the rigid law the
longitudinal rows are constraints J nu = 0 and nu lives in their null space; with the noslip law
(MuJoCo's converged noslip, R_f -> 0 at c / m_c = B) every friction row is a constraint on the
acceleration, J nu' + kappa = -B J nu, and M nu' = Q + J^T lam solves for both
(``_hard_rows``). The coulomb law F = mu N tanh(s / v_s) is its slope at zero slip,
c = mu N / v_s, plus the remainder d = mu N tanh(s / v_s) - c s acting on each wheel's
longitudinal row. What remains is linear in
(i, nu) with inputs U1, U2, the two products q = (u omega, v omega) and the remainders d1, d2:
the exact response of the linear part to inputs interpolated linearly between samples
(first-order hold, restarting at voltage jumps) is a matrix exponential per interval. The
products and remainders are evaluated on the previous solution and the solve repeated until the
final position moves by less than ``TOLERANCE_M`` (Picard iteration: each is a small correction
while friction stays well inside saturation; a skid, where tanh saturates, converges slowly or
not at all, and is not a case the budget claims to explain). The path follows by integrating
x' = v cos(theta) - u sin(theta), y' = v sin(theta) + u cos(theta), theta' = omega with
Simpson's rule on the sample grid.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import cumulative_simpson
from scipy.linalg import expm, null_space

from ddxval.compare.analysis.recurrence import Transition, affine_recurrence
from ddxval.parameters import RobotParameters
from ddxval.reference.actuators import command_input
from ddxval.reference.attitude import ATTITUDE_PARAMETERS, attitude_values
from ddxval.reference.casters import (
    BALL_CREEP_PARAMETERS,
    BALL_LOAD_PARAMETERS,
    ChassisInertia,
    ball_creep_values,
    ball_load_values,
    chassis_inertia,
    composes_inertia,
    inertial_parameters,
)
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.robot import PITCH_PARAMETERS, ROLL_PARAMETERS, pitch_values, roll_values
from ddxval.rotational_friction import row_lever_m
from ddxval.scenario import Scenario
from ddxval.soft_contact import creep_load_coefficients, soft_contact

Array = NDArray[np.float64]
TOLERANCE_M = 1e-10
"""Picard iteration stops when the predicted final position moves by less than this (a tenth
of a nanometre: the predictions are held to 5% of steps above 0.1 mm)."""
WIDTH_DECIMALS = 12
"""Step widths are told apart to 1e-12 s (``step_widths``): far above the round-off of sample
times (ulp(20 s) = 3.6e-15 s), far below any step a scenario samples or a breakpoint cuts."""
MAX_PASSES = 12
"""Picard passes before the iteration must contract to go on ..."""
MAX_CONTRACTING_PASSES = 30
"""... and the most it takes while each pass moves the final position less than half the last
one did (the centre of mass ahead of the axle couples the yaw to v omega strongly: even with
the speed's share of it in the linear system, ``_with_speed``, its passes need ~18)."""


@dataclass(frozen=True)
class ContactModel:
    """One planar contact model of the budget's chain.

    Attributes:
        creep_N_s_per_m: longitudinal (and lateral) creep damping c; None: rigid, no slip.
        lever_m: the wheel's lever arm rho (r, or the rolling radius r - sink/2).
        side_slip: whether the chassis may move sideways (lateral rows active).
        contact_mass_kg: m_c, the friction rows' weight on J qacc (0: none).
        saturation_N: the coulomb law's mu N (the longitudinal force saturates there as
            mu N tanh(s / v_s), v_s = saturation_N / creep); None: linear.
        roll: the roll load transfer's coefficients (rho_N, rho_NN, rho_NNN, k_v, k_u, k_w of
            ``ddxval.reference.robot.rolling_levers``), or None: each wheel's lever arm is then
            rho + rho_N dN_j + rho_NN dN_j^2 + rho_NNN dN_j^3,
            dN_j = -+((k_v v + k_w (w1 + w2)) omega + k_u u) / 2.
        cm_offset_m: the centre of mass ahead of the axle, where the path is reported
            (``_mass_matrix`` without ball casters).
        inertia: the chassis as it resists acceleration where ball casters' rolling masses add
            to it (``ddxval.reference.casters``), or None: the parameters' m and Iz at
            ``cm_offset_m``.
        ball_creep: the ball casters' creep (``ddxval.reference.casters``) as (sum m_k, kg;
            sum m_k x_k, kg m; B, 1/s), or None: none (``_with_ball_creep``).
        attitude: the chassis' attitude (``ddxval.reference.attitude``) as its coefficients
            ``ATTITUDE_PARAMETERS`` and the inertial mass and centre ahead of the axle, or
            None: none (``_with_attitude``).
        ball_load: the one ball caster's rolling mass following its load
            (``ddxval.reference.casters.ball_load``) as (m_r, kg; x_c, m; rho_0, m; s', m/N;
            s'', m/N^2), or None: none (``_with_ball_load``; with ``attitude``).
        half_axle_m: l, where ``ball_creep`` or ``attitude`` needs it (0 otherwise).
        sink_lag_s: each lever's load dN_j through a first-order lag of this time constant
            (``ReferenceOptions.sink_lag_s``; 0: at once).
        lever_rate: whether the contact inertia resists d(drho_j w_j)/dt (the graph's slip
            derivative) or drho_j dw_j/dt alone (MuJoCo's J qacc).
        creep_root: (f_N, f_NN) of the load-following creep, or None: each wheel's friction
            rows (creep and contact mass) then scale by g_j = (1 + f_N q_j + f_NN q_j^2)^2,
            q_j its lagged load dN_j (``ddxval.soft_contact.creep_load_coefficients``).
        acceleration_loads: the loads' terms in accelerations, (-k_f m, k_p m, k_pw J) of
            ``ddxval.reference.robot.pitch_values``, or None: with the first (not 0) the roll
            transfer takes the lateral ground force F_lat = m (u' + d omega' + v omega) (the
            centre of mass' lateral acceleration) in place of k_u u, and each wheel's load
            carries k_p m a_x + k_pw J (w1' + w2'), a_x = v' - (u + d omega) omega the centre
            of mass' longitudinal acceleration (F1 + F2 = m a_x).
        roll_heave_1_N: each wheel's load carries k_h dN^2 more (dN the roll transfer).
        point_offsets_m: each wheel's contact points, by their lateral offsets from its centre
            plane (outwards; ``ReferenceOptions.contact_offsets_m``): every point has its own
            longitudinal row v -+ (l + offset) omega - rho w_j and lateral row u, each with
            the creep and contact mass above (a point's own). A turning wheel's points slide
            against each other by their offsets' difference times omega, and their rows'
            creep damps the yaw by c sum (l + offset)^2 instead of c l^2 per point: the scrub.
        spin_lever_m, roll_lever_m: the torsional and rolling rows' levers l_s, l_r (module
            docstring; 0: no such row).
        noslip_damping_1_s: B of the noslip law's hard rows (``ddxval.reference.noslip_rows``),
            or 0: the rows' law above. With B > 0 every friction row holds
            J nu' + kappa = -B J nu, its force whatever that needs (``_hard_rows``).
        attitude_rates: whether the attitude's pitch and roll rates act
            (``_with_attitude_rates``; with ``attitude``), the wheels' own spin inertia
            ``wheel_spin_inertia_kg_m2`` tilting with the roll.
        caster_pitch: on two or more casters, the chassis' pitch per the acceleration's
            moment (``ddxval.reference.attitude.caster_pitch``) as (C_p h M, kg m; C_p I_spin,
            s^2), M the inertial mass: dphi_c lags -(C_p h M a_x + C_p I_spin (dw1/dt +
            dw2/dt)) by the sink's lag (``_caster_pitch``); or None: none.
    """

    creep_N_s_per_m: float | None
    lever_m: float
    side_slip: bool = False
    contact_mass_kg: float = 0.0
    saturation_N: float | None = None
    roll: tuple[float, float, float, float, float, float] | None = None
    cm_offset_m: float = 0.0
    inertia: ChassisInertia | None = None
    ball_creep: tuple[float, float, float] | None = None
    attitude: tuple[float, float, float, float, float, float, float] | None = None
    ball_load: tuple[float, float, float, float, float] | None = None
    half_axle_m: float = 0.0
    sink_lag_s: float = 0.0
    lever_rate: bool = True
    creep_root: tuple[float, float] | None = None
    acceleration_loads: tuple[float, float, float] | None = None
    roll_heave_1_N: float = 0.0
    point_offsets_m: tuple[float, ...] = (0.0,)
    spin_lever_m: float = 0.0
    roll_lever_m: float = 0.0
    noslip_damping_1_s: float = 0.0
    attitude_rates: bool = False
    wheel_spin_inertia_kg_m2: float = 0.0
    caster_pitch: tuple[float, float] | None = None

    @property
    def inertial_ahead_m(self) -> float:
        """Where the chassis' inertia centres, ahead of the axle (``inertia``)."""
        return self.cm_offset_m if self.inertia is None else self.inertia.ahead_of_axle_m

    @property
    def noslip(self) -> bool:
        """Whether the friction rows are hard (``noslip_damping_1_s``)."""
        return self.noslip_damping_1_s > 0.0


def contact_model(parameters: RobotParameters, options: ReferenceOptions) -> ContactModel:
    """The linear(ised) contact model of the reference's options, for ``predicted_path``."""
    p, offset = parameters, options.cm_ahead_of_axle_m
    inertia = chassis_inertia(p, options) if composes_inertia(options) else None
    if options.contact_law == "rigid":
        return ContactModel(None, p.wheel_radius_m, cm_offset_m=offset, inertia=inertia)
    if options.contact_law == "paper":
        return ContactModel(p.paper_contact_coefficient, p.wheel_radius_m, cm_offset_m=offset,
                            inertia=inertia)  # fmt: skip
    if options.contact_law == "coulomb":  # slope d/ds mu N tanh(s / v_s) at s = 0, + remainder
        load = p.wheel_normal_load_N if options.wheel_support is None else options.wheel_load_N
        saturation = p.friction_coefficient * load
        slope = saturation / options.slip_scale_m_s
        return ContactModel(slope, p.wheel_radius_m, saturation_N=saturation, cm_offset_m=offset,
                            inertia=inertia)  # fmt: skip
    contact = soft_contact(p, options.soft, options.wheel_support, options.points_per_wheel)
    effects = options.soft_effects
    roll = roll_values(inertial_parameters(p, options), options) if options.roll_transfer else None
    accelerations: tuple[float, float, float] | None = None
    if options.pitch_arm_m != 0.0 or options.roll_lateral_force:
        values = pitch_values(p, options)
        k_f, k_p, k_pw = (values.get(name, 0.0) for name in PITCH_PARAMETERS)
        mass = inertial_parameters(p, options).mass_kg  # the ground's forces carry it all
        accelerations = (-k_f * mass, k_p * mass, k_pw * p.rotor_inertia_kg_m2)
    creep = None
    if options.ball_creep:
        values = ball_creep_values(options)
        creep = tuple(values[name] for name in BALL_CREEP_PARAMETERS)
    attitude, ball_load = _attitude_terms(p, options)
    root = None
    if options.load_following_creep and options.wheel_support is not None:
        root = creep_load_coefficients(options.soft, options.wheel_support, p.wheel_radius_m,
                                       p.friction_coefficient,
                                       options.points_per_wheel)  # fmt: skip
    return ContactModel(
        creep_N_s_per_m=contact.creep_damping_N_s_per_m,
        lever_m=contact.rolling_radius_m if "rolling_radius" in effects else p.wheel_radius_m,
        side_slip="side_slip" in effects,
        contact_mass_kg=contact.contact_mass_kg if "contact_inertia" in effects else 0.0,
        roll=None if roll is None else tuple(roll[name] for name in ROLL_PARAMETERS),  # type: ignore[arg-type]
        cm_offset_m=offset,
        inertia=inertia,
        ball_creep=creep,
        attitude=attitude,
        ball_load=ball_load,
        half_axle_m=p.half_axle_m if creep is not None or attitude is not None else 0.0,
        sink_lag_s=options.sink_lag_s,
        lever_rate=options.lever_rate,
        creep_root=root,
        acceleration_loads=accelerations,
        roll_heave_1_N=options.roll_heave_1_N,
        point_offsets_m=options.contact_offsets_m,
        spin_lever_m=row_lever_m(options.torsional_friction_m, p.friction_coefficient),
        roll_lever_m=row_lever_m(options.rolling_friction_m, p.friction_coefficient),
        noslip_damping_1_s=contact.damping_1_s if options.noslip else 0.0,
        attitude_rates=options.attitude_rates,
        wheel_spin_inertia_kg_m2=options.wheel_spin_inertia_kg_m2,
        caster_pitch=_caster_pitch_terms(p, options),
    )


def _caster_pitch_terms(p: RobotParameters,
                        options: ReferenceOptions) -> tuple[float, float] | None:  # fmt: skip
    """``ContactModel.caster_pitch`` of the options (None: none)."""
    compliance = options.caster_pitch_compliance_rad_per_N_m
    if compliance == 0.0:
        return None
    mass = inertial_parameters(p, options).mass_kg  # the ground's forces carry it all
    return (compliance * options.roll_lever_m * mass,
            compliance * options.wheel_spin_inertia_kg_m2)  # fmt: skip


@dataclass(frozen=True)
class PredictedPath:
    """The predicted motion on the scenario's sample times: pose and chassis velocities."""

    t: Array
    x: Array
    y: Array
    theta: Array
    v: Array
    omega: Array
    u: Array
    converged: bool = True
    """Whether the Picard passes on the products and the coulomb remainder converged (they do
    not where the coulomb law saturates: a skid)."""
    linear: bool = True
    """Whether the drive's law stayed linear along the path: a velocity servo's force inside
    its force range (``DriveLaw.force_range``; where it leaves it the path is not the
    robot's)."""

    @property
    def final_position_m(self) -> Array:
        return np.array([self.x[-1], self.y[-1]])


V, OMEGA, W1, W2, U = range(5)


@dataclass(frozen=True)
class DriveLaw:
    """The wheels' drive as the predictions take it, each wheel in its forward sense.

    Attributes:
        currents: whether the drive is a DC motor with its current a state (L i' = U - R i -
            k w, torque k i: the paper's, and a robot's ``dcmotor`` with k its motor constant
            times the gear, ``Robot.parameters``); else a drive without states, its torque on
            the wheel ``command_gain`` u - ``speed_gain`` w.
        command_gain: g_u, N m per command unit: G gain for a torque motor and a velocity
            servo (its force gain u at the actuator, through the gear G).
        speed_gain: g_w, N m s: 0 for a torque motor, G^2 kv for a velocity servo (its bias
            -kv on the actuator's velocity G w, through the gear again).
        force_range: a velocity servo's force range (at the actuator, as the file gives it),
            or None: outside it the law is clamped, and no linear solution holds
            (``predicted_path`` then marks its path not ``linear``).
    """

    currents: bool = True
    command_gain: float = 0.0
    speed_gain: float = 0.0
    force_range: tuple[float, float] | None = None


DC_MOTOR = DriveLaw()


def _attitude_terms(p: RobotParameters, options: ReferenceOptions) -> tuple[
        tuple[float, float, float, float, float, float, float] | None,
        tuple[float, float, float, float, float] | None]:  # fmt: skip
    """``ContactModel.attitude`` and ``ContactModel.ball_load`` of the options (None: none)."""
    if not options.attitude:
        return None, None
    values = attitude_values(p, options)
    centre = chassis_inertia(p, options)
    attitude = (*(values[name] for name in ATTITUDE_PARAMETERS), centre.mass_kg,
                centre.ahead_of_axle_m)  # fmt: skip
    if not options.ball_rolling_radius_m:
        return attitude, None
    (mass,), (ahead,) = options.caster_rolling_masses_kg, options.caster_centres_ahead_m
    load = ball_load_values(options)
    return attitude, (mass, ahead, *(load[name] for name in BALL_LOAD_PARAMETERS))


def drive_law(scenario: Scenario) -> DriveLaw:
    """The scenario's drive (``DriveLaw``), from its robot's actuator (the paper's DC motor
    without a robot). A torque motor's force range clamps its command (``command_input``),
    outside the linear law; a velocity servo's clamps the law itself."""
    if scenario.robot is None or scenario.robot.robot.actuator.kind == "dcmotor":
        return DC_MOTOR
    a = scenario.robot.robot.actuator
    gear = abs(a.gear)
    if a.kind == "motor":
        return DriveLaw(False, gear * a.gain, 0.0)
    return DriveLaw(False, gear * a.gain, gear * gear * a.damping_gain_Nm_s_per_rad,
                    a.force_range)


def _system(p: RobotParameters, model: ContactModel,
            drive: DriveLaw = DC_MOTOR) -> tuple[Array, Array, Array, Array]:  # fmt: skip
    """(A, B, N, rows): z' = A z + B (U1, U2, u omega, v omega, d1, d2, t1, t2, omega^2, e),
    z = (i1, i2, eta) (a DC motor's; z = eta for a drive without states, ``DriveLaw``),
    nu = N eta, and the longitudinal rows (the wheel centres' sliding velocities J nu); U_j
    are the commands, d_j forces on the longitudinal rows, t_j torques on the wheels, e a
    force on the lateral rows (both wheels' together). The friction rows are each contact
    point's (``ContactModel.point_offsets_m``), at the wheel centre for the point contact."""
    half_axle, rho = p.half_axle_m, model.lever_m
    rows_long = _longitudinal_rows(half_axle, rho, (0.0,))
    point_rows = _longitudinal_rows(half_axle, rho, model.point_offsets_m)
    row_lat = np.zeros((1, 5))
    row_lat[0, U] = 1.0
    free = np.eye(5) if model.side_slip else np.eye(5)[:, :U]  # u = 0 without side-slip
    if model.creep_N_s_per_m is None:  # rigid: nu in the null space of the longitudinal rows
        free = free @ null_space(rows_long @ free)
    friction_rows = [] if model.creep_N_s_per_m is None else [point_rows]
    if model.side_slip:  # one lateral row per point, each J nu = u
        friction_rows += [row_lat] * len(point_rows)
    friction_rows += _rotational_rows(model)
    rows = np.vstack(friction_rows) if friction_rows else np.zeros((0, 5))
    c = model.creep_N_s_per_m or 0.0
    m_c = model.contact_mass_kg
    mass = _mass_matrix(p, model)
    gram = rows.T @ rows
    select_w = np.zeros((2, 5))
    select_w[0, W1] = select_w[1, W2] = 1.0
    k, b = p.motor_constant_Nm_per_A, p.viscous_friction_Nm_s_per_rad
    b = b + drive.speed_gain  # a servo's bias damps the wheel as the joint's damping does
    products = _product_columns(p, model, point_rows, row_lat)
    if model.noslip:  # one point per wheel: the noslip law is a sphere wheel's
        response, feedback, cross = _hard_rows(model, mass, np.vstack([rows_long, row_lat]))
        feedback = feedback - response @ (b * select_w.T @ select_w)
        cross = cross + response @ products[:, :2]
    else:  # each row's force -c J nu - m_c (J nu' + kappa), in the reduced mass and damping
        response = np.linalg.inv(free.T @ (mass + m_c * gram) @ free) @ free.T
        feedback = -response @ (b * select_w.T @ select_w + c * gram) @ free
        cross = response @ products[:, :2]
    n, s = free.shape[1], 2 if drive.currents else 0
    a = np.zeros((s + n, s + n))
    bmat = np.zeros((s + n, 10))
    if drive.currents:
        a[:2, :2] = -p.resistance_ohm / p.inductance_H * np.eye(2)
        a[:2, 2:] = -k / p.inductance_H * select_w @ free
        bmat[:2, :2] = np.eye(2) / p.inductance_H
        a[2:, :2] = response @ (k * select_w.T)
    else:  # the command's torque g_u U_j on each wheel
        bmat[:, :2] = response @ (drive.command_gain * select_w.T)
    a[s:, s:] = feedback
    bmat[s:, 2:4] = cross
    bmat[s:, 4:6] = response @ rows_long.T  # remainder forces on each row
    bmat[s:, 6:8] = response @ select_w.T  # remainder torques on each wheel
    bmat[s:, 8] = response @ products[:, 2]
    bmat[s:, 9] = response @ row_lat[0]  # remainder force on the lateral rows
    return a, bmat, free, rows_long


def _longitudinal_rows(half_axle: float, rho: float, offsets: tuple[float, ...]) -> Array:
    """Each contact point's longitudinal row, v - s_j (l + offset) omega - rho w_j (wheel 1's
    points first, s_1 = +1 left, s_2 = -1 right), shape (2 len(offsets), 5)."""
    rows = np.zeros((2 * len(offsets), 5))
    for k, (sign, wheel, offset) in enumerate((s, w, o) for s, w in ((1.0, W1), (-1.0, W2))
                                                 for o in offsets):  # fmt: skip
        rows[k, [V, OMEGA, wheel]] = (1.0, -sign * (half_axle + offset), -rho)
    return rows


def _rotational_rows(model: ContactModel) -> list[Array]:
    """Each wheel's torsional row l_s omega and rolling row l_r w_j, where the model has them
    (they carry no J-dot term: kappa = 0)."""
    rows = []
    if model.spin_lever_m > 0.0:
        spin = np.zeros((2, 5))
        spin[:, OMEGA] = model.spin_lever_m
        rows.append(spin)
    if model.roll_lever_m > 0.0:
        roll = np.zeros((2, 5))
        roll[0, W1] = roll[1, W2] = model.roll_lever_m
        rows.append(roll)
    return rows


def _hard_rows(model: ContactModel, mass: Array, rows: Array) -> tuple[Array, Array, Array]:
    """The noslip law's motion (``ContactModel.noslip``): the friction ``rows`` (both wheels'
    longitudinal, their one lateral) hard, J nu' + kappa = -B J nu, so that
    M nu' = Q + J^T lam gives nu' = P M^-1 Q - M^-1 J^T W (B J nu + kappa),
    W = (J M^-1 J^T)^-1, P = I - M^-1 J^T W J. Returns (P M^-1: nu' per generalised force,
    -B M^-1 J^T W J: per nu, -M^-1 J^T W K: per (u omega, v omega), kappa = K (u omega,
    v omega) = (-u omega, -u omega, v omega))."""
    inverse = np.linalg.inv(mass)
    pull = inverse @ rows.T @ np.linalg.inv(rows @ inverse @ rows.T)
    response = (np.eye(mass.shape[0]) - pull @ rows) @ inverse
    products = np.array([[-1.0, 0.0], [-1.0, 0.0], [0.0, 1.0]])
    return response, -model.noslip_damping_1_s * pull @ rows, -pull @ products


def _inertia(p: RobotParameters, model: ContactModel) -> ChassisInertia:
    """The chassis as it resists acceleration: ``model.inertia``, or m and Iz at its centre
    of mass."""
    if model.inertia is not None:
        return model.inertia
    return ChassisInertia(p.mass_kg, p.yaw_inertia_kg_m2, model.cm_offset_m)


def _mass_matrix(p: RobotParameters, model: ContactModel) -> Array:
    """M of nu = (v, omega, w1, w2, u) with the chassis' inertia (``_inertia``: m, Iz, d) d
    ahead of the axle: the kinetic energy m (v^2 + (u + d omega)^2) / 2 + Iz omega^2 / 2
    + J (w1^2 + w2^2) / 2."""
    inertia = _inertia(p, model)
    m, d = inertia.mass_kg, inertia.ahead_of_axle_m
    mass = np.diag([m, inertia.yaw_inertia_kg_m2 + m * d * d, p.rotor_inertia_kg_m2,
                    p.rotor_inertia_kg_m2, m])  # fmt: skip
    mass[OMEGA, U] = mass[U, OMEGA] = m * d
    return mass


def _product_columns(p: RobotParameters, model: ContactModel, rows_long: Array,
                     row_lat: Array) -> Array:  # fmt: skip
    """The generalised forces per unit of the products u omega, v omega and omega^2, (5, 3).

    The chassis' rotating frame gives m omega (u + d omega) along v, -m v omega along u and
    -m d v omega about the axle (the centre of mass' centripetal force, d ahead of it); the
    contact inertia's J qacc terms (``ddxval.reference.robot``) add -m_c sum J^T kappa over
    the contact points' rows (``rows_long``, one lateral row each).
    """
    inertia, m_c = _inertia(p, model), model.contact_mass_kg
    m, d = inertia.mass_kg, inertia.ahead_of_axle_m
    columns = np.zeros((5, 3))
    columns[V, 0] = m
    columns[U, 1] = -m
    columns[OMEGA, 1] = -m * d
    columns[V, 2] = m * d
    if model.side_slip:
        columns[:, 0] += m_c * rows_long.sum(axis=0)
        columns[:, 1] -= len(rows_long) * m_c * row_lat[0]
    return columns


def predicted_path(scenario: Scenario, model: ContactModel) -> PredictedPath:
    """The path of ``scenario`` under ``model``, from rest, on its sample times."""
    drive = drive_law(scenario)
    a, b, free, rows = _system(scenario.parameters, model, drive)
    samples = scenario.sample_times_s
    cuts = {*scenario.left_voltage.breakpoints_s, *scenario.right_voltage.breakpoints_s}
    t = np.union1d(samples, [c for c in cuts if 0.0 < c < samples[-1]])
    after = _voltages(scenario, t)
    before = _voltages(scenario, np.nextafter(t, -np.inf))
    products = np.zeros((t.size, 8))
    # The steps' widths and their exponentials: computed for the first pass, and once more
    # with the speed's share of v omega in A (``_with_speed``), for the others.
    which, holds = _holds(a, b, t)
    previous, last, speed = None, np.inf, 0.0
    emf = np.zeros_like(after)  # the DC motors' back-EMF on the joints' rate, beyond k w
    for index in range(MAX_CONTRACTING_PASSES):
        nu = _velocities(b, free, which, holds, after + emf, before + emf, products,
                         2 if drive.currents else 0)  # fmt: skip
        path = _integrate_pose(t, nu, model.cm_offset_m)
        moved = (
            np.inf
            if previous is None
            else np.linalg.norm(path.final_position_m - previous.final_position_m)
        )
        if moved < TOLERANCE_M or (index >= MAX_PASSES - 1 and moved > 0.5 * last):
            break
        previous, last = path, moved
        if index == 0:
            speed = float(nu[-1, V])
            which, holds = _holds(_with_speed(a, b, free, speed), b, t)
        force, torque, lateral, pitch_rate = _remainders(model, nu, rows, t)
        torque, emf = _joint_rates(scenario.parameters, drive, torque, pitch_rate)
        if model.ball_creep is not None:
            force, torque, lateral = _with_ball_creep(model, nu, t, force, torque, lateral)
        products = np.column_stack([nu[:, U] * nu[:, OMEGA], (nu[:, V] - speed) * nu[:, OMEGA],
                                    force, torque, nu[:, OMEGA] ** 2, lateral])  # fmt: skip
    keep = np.isin(t, samples)
    inside = _within_force_range(drive, scenario, after, nu)
    return PredictedPath(*(getattr(path, f)[keep] for f in ("t", "x", "y", "theta", "v",
                                                            "omega", "u")),
                         converged=moved < TOLERANCE_M, linear=inside)  # fmt: skip


def _joint_rates(p: RobotParameters, drive: DriveLaw, torque: Array,
                 pitch_rate: Array) -> tuple[Array, Array]:  # fmt: skip
    """The wheels' torque remainders with their joints turning at w - dphi' (``pitch_rate``,
    ``ddxval.reference.attitude_rates``): the damping's B dphi' more and a velocity servo's
    G^2 kv dphi' (``DriveLaw.speed_gain``); and each DC motor's voltage beyond its command,
    its back-EMF's k dphi' (k its constant through the gear)."""
    rate = pitch_rate[:, None]
    back_emf = p.motor_constant_Nm_per_A if drive.currents else 0.0
    damping = p.viscous_friction_Nm_s_per_rad + drive.speed_gain
    return torque + damping * rate, np.repeat(back_emf * rate, 2, axis=1)


def _with_speed(a: Array, b: Array, free: Array, speed_m_s: float) -> Array:
    """A with the part ``speed_m_s`` omega of the product v omega moved into it (B's v omega
    column times omega's row of z), which leaves the passes (v - speed) omega.

    Speed only: the fixed point is the same. The product couples the yaw to the speed (m d
    v omega about the axle, the centre of mass d ahead of it; m v omega across the chassis),
    and iterated whole, it made the passes swing the yaw rate to and fro, growing, before they
    contracted (28 passes to 0.1 nm with the centre of mass 47 mm ahead of the axle); with the
    first pass' final speed in A, each pass contracts about 4x from the first (18 passes).
    """
    omega_row = np.concatenate([np.zeros(a.shape[0] - free.shape[1]), free[OMEGA]])
    return a + speed_m_s * np.outer(b[:, 3], omega_row)


def _within_force_range(drive: DriveLaw, scenario: Scenario, commands: Array,
                        nu: Array) -> bool:  # fmt: skip
    """Whether a velocity servo's force stays inside its force range along the predicted
    path (always, for a drive without one): at the actuator, (g_u U_j - g_w w_j) / G in the
    wheel's forward sense, against the range in that sense (a mirrored wheel's negated, as
    ``drive_values`` gives the reference's)."""
    if drive.force_range is None or scenario.robot is None:
        return True
    robot = scenario.robot.robot
    force = (drive.command_gain * commands - drive.speed_gain * nu[:, [W1, W2]]) / abs(
        robot.actuator.gear)  # fmt: skip
    for side, sign in enumerate((robot.left_direction, robot.right_direction)):
        low, high = sorted(sign * f for f in drive.force_range)
        if np.any((force[:, side] < low) | (force[:, side] > high)):
            return False
    return True


def _with_ball_creep(model: ContactModel, nu: Array, t: Array, force: Array, torque: Array,
                     lateral: Array) -> tuple[Array, Array, Array]:  # fmt: skip
    """The remainders with the ball casters' creep added (``ContactModel.ball_creep``), as
    it stands to first order in 1 / B (``ddxval.reference.casters``): the slip s lags
    kappa = omega (u, -v) through ds/dt = -B s + kappa - omega z x s, so s = kappa / B -
    (dkappa/dt + omega z x kappa) / B^2 + ..., and the push m_r (kappa - B s) = (m_r / B)
    (dkappa/dt + omega z x kappa): along the chassis (d(omega u)/dt + omega^2 v), across it
    (-d(omega v)/dt + omega^2 u), times sum m_k / B, and the lateral part times sum m_k x_k / B
    about its yaw (the rates by differences on the time grid), on the rows as
    ``_chassis_push`` puts a chassis force and torque."""
    assert model.ball_creep is not None
    mass, moment, damping = model.ball_creep
    along, across = _creep_push_per_kg(nu, t, damping)
    rows = _chassis_push(model, mass * along, moment * across)
    return force + rows, torque + model.lever_m * rows, lateral + mass * across


def _creep_push_per_kg(nu: Array, t: Array, damping: float) -> tuple[Array, Array]:
    """A ball's creep push per kilogram of its rolling mass to first order in 1 / B
    (``_with_ball_creep``): (kappa - B s) = (dkappa/dt + omega z x kappa) / B, along the
    chassis (d(omega u)/dt + omega^2 v) / B and across it (-d(omega v)/dt + omega^2 u) / B."""
    v, omega, u = nu[:, V], nu[:, OMEGA], nu[:, U]
    along = (np.gradient(omega * u, t) + omega * omega * v) / damping
    across = (-np.gradient(omega * v, t) + omega * omega * u) / damping
    return along, across


def _chassis_push(model: ContactModel, along: Array, turn: Array) -> Array:
    """A force ``along`` the chassis and a torque ``turn`` about its yaw as the longitudinal
    rows' remainders, (wheel 1, wheel 2): (F_x -+ tau / l) / 2 (wheel 1 at +l); the wheels'
    torques, the lever times these, cancel the rows' pull on the wheels."""
    half_axle = model.half_axle_m
    return np.column_stack([along - turn / half_axle, along + turn / half_axle]) / 2.0


def _remainders(model: ContactModel, nu: Array, rows: Array,
                t: Array) -> tuple[Array, Array, Array, Array]:  # fmt: skip
    """Per wheel, the force on its longitudinal row beyond the linear law (N) and the torque on
    it beyond the lever rho (N m), columns (wheel 1, wheel 2) each; the force on the lateral
    rows beyond it (both wheels', N); and the chassis' pitch rate, on which the wheels' joints
    turn less than their wheels (rad/s: 0 but with the attitude's rates,
    ``_with_attitude_rates``).

    The coulomb law's force saturates: mu N tanh(s / v_s) - c s. The roll load transfer moves
    each lever by drho_j = rho_N dN_j + rho_NN dN_j^2 + rho_NNN dN_j^3 (dN_j through the sink's lag,
    ``first_order_lag``): the slip grows by drho_j w_j, so the force by c drho_j w_j and the
    contact inertia's by m_c d(drho_j w_j)/dt (``lever_rate``) or m_c drho_j dw_j/dt (MuJoCo's
    J qacc; the rates by differences on the time grid), and the ground force F_j acts on the
    wheel through rho + drho_j, a torque -drho_j F_j more. With the load-following creep
    (``creep_root``) each wheel's rows scale by g_j: the longitudinal row's whole force
    F_j = -c J_j nu - m_c (J_j nu' - u omega) + (the lever's remainder) by g_j, and the lateral
    rows' -c u - m_c (u' + v omega) by g_j, summed over the wheels."""
    sliding = nu @ rows.T
    slip = -sliding  # slip = rho w - (wheel centre speed) = -(contact point's sliding velocity)
    zeros = np.zeros_like(slip)
    lateral, level = np.zeros(nu.shape[0]), np.zeros(nu.shape[0])  # level: no pitch rate
    creep = model.creep_N_s_per_m
    if creep is None:
        return zeros, zeros, lateral, level
    if model.saturation_N is not None:  # the row's force is F = c s + (this remainder)
        scale = model.saturation_N / creep
        return (model.saturation_N * np.tanh(slip / scale) - creep * slip, zeros, lateral,
                level)  # fmt: skip
    if model.roll is None:
        return zeros, zeros, lateral, level
    slope, curve, cubic, k_v, k_u, k_w = model.roll
    wheels = nu[:, [W1, W2]]
    transfer = (k_v * nu[:, V] + k_w * wheels.sum(axis=1)) * nu[:, OMEGA]
    common = np.zeros(nu.shape[0])
    if model.acceleration_loads is None:
        transfer = transfer + k_u * nu[:, U]
    else:
        transfer, common = _acceleration_loads(model, nu, t, transfer)
    common = common + model.roll_heave_1_N * transfer * transfer
    shares = np.column_stack([common - 0.5 * transfer, common + 0.5 * transfer])
    loads = first_order_lag(shares, t, model.sink_lag_s)
    shift = slope * loads + curve * loads * loads + cubic * loads**3
    m_c = model.contact_mass_kg
    if model.lever_rate:
        inertia = m_c * np.gradient(shift * wheels, t, axis=0)
    else:
        inertia = m_c * shift * np.gradient(wheels, t, axis=0)
    force = creep * shift * wheels + inertia
    if model.creep_root is not None:
        root_slope, root_curve = model.creep_root
        factor = (1.0 + root_slope * loads + root_curve * loads * loads) ** 2 - 1.0
        omega, u = nu[:, OMEGA], nu[:, U]
        rate = np.gradient(sliding, t, axis=0)
        row = -creep * sliding - m_c * (rate - (u * omega)[:, None]) + force
        force = force + factor * row
        lateral_row = -creep * u - m_c * (np.gradient(u, t) + nu[:, V] * omega)
        lateral = factor.sum(axis=1) * lateral_row
    torque = -shift * (creep * slip + force)
    return _moving_chassis(model, nu, t, (loads, shift, shares), (force, torque, lateral))


Remainders = tuple[Array, Array, Array]
"""The rows' remainders: per wheel the longitudinal rows' forces and torques, the lateral's."""


def _moving_chassis(model: ContactModel, nu: Array, t: Array,
                    lagged: tuple[Array, Array, Array],
                    remainders: Remainders) -> tuple[Array, Array, Array, Array]:  # fmt: skip
    """The remainders with what the wheels' lagged loads (``lagged``: loads, lever shifts and
    the loads the lag follows) move on the chassis: its attitude (``_with_attitude``), its
    ball's rolling mass (``_with_ball_load``) and the attitude's rates
    (``_with_attitude_rates``, with the pitch rate), where the model has them."""
    pitch_rate = np.zeros(nu.shape[0])
    caster = _caster_pitch(model, nu, t)
    if model.attitude is not None:
        remainders = _with_attitude(model, nu, t, lagged[:2], remainders, caster[0])
    if model.ball_load is not None:
        remainders = _with_ball_load(model, nu, t, lagged[0], remainders)
    if model.attitude_rates:
        remainders, pitch_rate = _with_attitude_rates(model, nu, t, lagged, remainders, caster)
    return (*remainders, pitch_rate)


def _caster_pitch(model: ContactModel, nu: Array, t: Array) -> tuple[Array, Array]:
    """The chassis' pitch on two or more casters and its rate (``ContactModel.caster_pitch``;
    0 without it), rad and rad/s: the acceleration's moment through the sink's lag, the
    inertial centre's forward acceleration a_x = dv/dt - (u + d_i omega) omega and the wheels'
    by differences on the time grid."""
    if model.caster_pitch is None:
        zero = np.zeros(nu.shape[0])
        return zero, zero
    per_acceleration, per_spin = model.caster_pitch
    v, omega, u = nu[:, V], nu[:, OMEGA], nu[:, U]
    along = np.gradient(v, t) - (u + model.inertial_ahead_m * omega) * omega
    spins = np.gradient(nu[:, W1] + nu[:, W2], t)
    target = -(per_acceleration * along + per_spin * spins)
    pitch = first_order_lag(target[:, None], t, model.sink_lag_s)[:, 0]
    return pitch, (target - pitch) / model.sink_lag_s


def _with_attitude_rates(model: ContactModel, nu: Array, t: Array,
                         lagged: tuple[Array, Array, Array], remainders: Remainders,
                         caster: tuple[Array, Array]) -> tuple[Remainders, Array]:  # fmt: skip
    """The remainders with the attitude's rates (``ddxval.reference.attitude_rates``), and the
    chassis' pitch rate dphi' (the joints' rate, which ``predicted_path`` gives the drives):
    the inertial centre's own motion (``_centre_motion``) along and across the chassis, d_i
    times its lateral part and the tilted spin (``_tilted_spin_torque``) about its yaw, and
    the contact points' sliding across (``_sideways_push``) on the lateral rows; the casters'
    pitch (``caster``: its angle and rate, ``_caster_pitch``) adds to the pitch rate."""
    assert model.attitude is not None
    pitch_rate, roll, roll_rate = _attitude_motion(model, lagged)
    pitch_rate = pitch_rate + caster[1]
    along, across = _centre_motion(model, nu, t, pitch_rate, roll_rate)
    turn = model.attitude[-1] * across + _tilted_spin_torque(model, nu, t, roll)
    rows = _chassis_push(model, along, turn)
    force, torque, lateral = remainders
    lateral = lateral + across + _sideways_push(model, roll_rate)
    return (force + rows, torque + model.lever_m * rows, lateral), pitch_rate


def _attitude_motion(model: ContactModel,
                     lagged: tuple[Array, Array, Array]) -> tuple[Array, Array, Array]:  # fmt: skip
    """The chassis' pitch rate dphi', roll psi and roll rate psi' (rad/s, rad, rad/s) at the
    wheels' lagged loads (``lagged``: loads, lever shifts, the loads they follow), the loads'
    rates the lag's exact (q_target - q) / tau_n."""
    assert model.attitude is not None and model.roll is not None
    loads, shift, targets = lagged
    slope, curve, cubic = model.roll[:3]
    load_rates = (targets - loads) / model.sink_lag_s
    shift_rates = (slope + 2.0 * curve * loads + 3.0 * cubic * loads * loads) * load_rates
    pitch_rate, roll_rate = _angle_rates(model.attitude, loads, load_rates, shift_rates)
    return pitch_rate, _angles(model.attitude, loads, shift)[1], roll_rate


def _centre_motion(model: ContactModel, nu: Array, t: Array, pitch_rate: Array,
                   roll_rate: Array) -> tuple[Array, Array]:  # fmt: skip
    """The pushes along and across the chassis of its inertial centre's own motion: its
    velocity over the axle (L dphi', -L psi') lagged by tau_n (``first_order_lag``) to r,
    whose rate r' = ((L dphi', -L psi') - r) / tau_n stands for its acceleration, so
    -M (r'_x - omega r_y) and -M (r'_y + omega r_x), N."""
    assert model.attitude is not None
    height, *_, mass, _ = model.attitude
    lag = model.sink_lag_s
    centre = np.column_stack([height * pitch_rate, -height * roll_rate])
    lagged_centre = first_order_lag(centre, t, lag)
    change = (centre - lagged_centre) / lag
    omega = nu[:, OMEGA]
    return (-mass * (change[:, 0] - omega * lagged_centre[:, 1]),
            -mass * (change[:, 1] + omega * lagged_centre[:, 0]))  # fmt: skip


def _tilted_spin_torque(model: ContactModel, nu: Array, t: Array, roll: Array) -> Array:
    """-I_s d(psi (w1 + w2))/dt, N m: the wheels' spin momentum tilted with the roll, its rate
    by differences on the time grid."""
    spins = nu[:, [W1, W2]].sum(axis=1)
    return -model.wheel_spin_inertia_kg_m2 * np.gradient(roll * spins, t)


def _sideways_push(model: ContactModel, roll_rate: Array) -> Array:
    """-c rho psi' on each lateral row (one per contact point, both wheels'), N: their contact
    points sliding across as the chassis rolls."""
    rows = 2 * len(model.point_offsets_m)
    return -rows * (model.creep_N_s_per_m or 0.0) * model.lever_m * roll_rate


def _with_attitude(model: ContactModel, nu: Array, t: Array, lagged: tuple[Array, Array],
                   remainders: Remainders, caster_pitch: Array) -> Remainders:  # fmt: skip
    """The remainders with the chassis' attitude (``ContactModel.attitude``,
    ``ddxval.reference.attitude``): its inertial centre at D = d + dD ahead of the axle and E
    beside it, from the wheels' lagged loads and lever shifts (``lagged``) and the casters'
    pitch (``caster_pitch``, ``_caster_pitch``: the attitude's pitch on two casters). Its cm's
    accelerations a_x = dv/dt - E domega/dt - u omega - D omega^2, a_y = du/dt + D domega/dt
    + v omega - E omega^2, and the yaw about the axle Iz domega/dt + D M a_y - E M a_x = the
    wheels' torque, against the model's d (E = 0), to first order in dD and E: along the
    chassis M (E domega/dt + dD omega^2) more, across it -M (dD domega/dt - E omega^2), about
    its yaw -(dD M (du/dt + 2 d domega/dt + v omega) - d M E omega^2 - E M (dv/dt - u omega
    - d omega^2)); the rates by differences on the time grid, the chassis force and torque on
    the rows as ``_chassis_push`` puts them."""
    assert model.attitude is not None
    height, *_, mass, ahead = model.attitude
    loads, shift = lagged
    force, torque, lateral = remainders
    pitch, roll = _angles(model.attitude, loads, shift)
    beside, moved = -height * roll, height * (pitch + caster_pitch)
    v, omega, u = nu[:, V], nu[:, OMEGA], nu[:, U]
    dv, domega, du = (np.gradient(x, t) for x in (v, omega, u))
    along = mass * (beside * domega + moved * omega**2)
    across = -mass * (moved * domega - beside * omega**2)
    turn = -(moved * mass * (du + 2.0 * ahead * domega + v * omega)
             - ahead * mass * beside * omega**2
             - beside * mass * (dv - u * omega - ahead * omega**2))  # fmt: skip
    rows = _chassis_push(model, along, turn)
    return force + rows, torque + model.lever_m * rows, lateral + across


def _angles(attitude: tuple[float, ...], loads: Array, shift: Array) -> tuple[Array, Array]:
    """The chassis' pitch dphi and roll psi (``ddxval.reference.attitude.angles``) at the
    wheels' lagged loads and lever shifts, rad."""
    _, k_psi, k_phi0, k_phi1, k_phi2, *_ = attitude
    total = loads.sum(axis=1)
    pitch = k_phi0 * (shift[:, 0] + shift[:, 1]) + k_phi1 * total + k_phi2 * total * total
    return pitch, k_psi * (shift[:, 0] - shift[:, 1])


def _angle_rates(attitude: tuple[float, ...], loads: Array, load_rates: Array,
                 shift_rates: Array) -> tuple[Array, Array]:  # fmt: skip
    """The rates of ``_angles`` at the lagged loads moving at ``load_rates`` (their lever
    shifts at ``shift_rates``), rad/s."""
    _, k_psi, k_phi0, k_phi1, k_phi2, *_ = attitude
    total, total_rate = loads.sum(axis=1), load_rates.sum(axis=1)
    pitch = (k_phi0 * (shift_rates[:, 0] + shift_rates[:, 1])
             + (k_phi1 + 2.0 * k_phi2 * total) * total_rate)  # fmt: skip
    return pitch, k_psi * (shift_rates[:, 0] - shift_rates[:, 1])


def _with_ball_load(model: ContactModel, nu: Array, t: Array, loads: Array,
                    remainders: Remainders) -> Remainders:  # fmt: skip
    """The remainders with the ball's rolling mass following its load (``ContactModel
    .ball_load``, ``ddxval.reference.casters.ball_load``), to first order in its change: the
    caster takes dN = -(q_1 + q_2) (the wheels' lagged loads), sinks by ds = s' dN + s'' dN^2
    and rolls on rho = rho_0 - ds/2, so its rolling mass is dm = m_r ((rho_0 / rho)^2 - 1) more,
    and the floor pushes it by -dm times its centre's acceleration, (v' - u omega - x_c
    omega^2, u' + v omega + x_c omega') at x_c ahead of the axle (u the axle's) less the creep's
    kappa - B s (with the ball's creep: ``_with_ball_creep``'s, to first order in 1 / B), and
    by m_r (rho_0 / rho)^2 v_c (drho/dt) / rho more, its spin slowing as its radius grows (v_c =
    (v, u + x_c omega) its centre's velocity, the rate by differences on the time grid), on the
    rows as ``_chassis_push`` puts a chassis force and torque."""
    assert model.ball_load is not None
    mass, ahead, radius, slope, curve = model.ball_load
    load = -loads.sum(axis=1)
    rolling = radius - 0.5 * (slope * load + curve * load * load)
    extra = mass * ((radius / rolling) ** 2 - 1.0)
    v, omega, u = nu[:, V], nu[:, OMEGA], nu[:, U]
    dv, domega, du = (np.gradient(x, t) for x in (v, omega, u))
    creep_along = creep_across = np.zeros_like(v)
    if model.ball_creep is not None:
        creep_along, creep_across = _creep_push_per_kg(nu, t, model.ball_creep[2])
    spin_down = mass * (radius / rolling) ** 2 * np.gradient(rolling, t) / rolling
    along = -extra * (dv - u * omega - ahead * omega**2 - creep_along) + spin_down * v
    across = (-extra * (du + v * omega + ahead * domega - creep_across)
              + spin_down * (u + ahead * omega))  # fmt: skip
    force, torque, lateral = remainders
    rows = _chassis_push(model, along, ahead * across)
    return force + rows, torque + model.lever_m * rows, lateral + across


def _acceleration_loads(model: ContactModel, nu: Array, t: Array,
                        transfer: Array) -> tuple[Array, Array]:  # fmt: skip
    """The roll transfer with the lateral ground force and each wheel's pitch share
    (``ContactModel.acceleration_loads``), the accelerations by differences on the time grid;
    without a lateral coefficient the roll transfer keeps its k_u u."""
    assert model.acceleration_loads is not None and model.roll is not None
    per_lateral, per_along, per_spin = model.acceleration_loads
    v, omega, u = nu[:, V], nu[:, OMEGA], nu[:, U]
    offset = model.inertial_ahead_m
    if per_lateral != 0.0:  # the inertial centre's lateral acceleration
        transfer = transfer + per_lateral * (
            np.gradient(u, t) + offset * np.gradient(omega, t) + v * omega)  # fmt: skip
    else:
        transfer = transfer + model.roll[4] * u
    along = np.gradient(v, t) - (u + offset * omega) * omega
    spin = np.gradient(nu[:, W1] + nu[:, W2], t)
    return transfer, per_along * along + per_spin * spin


def first_order_lag(x: Array, t: Array, lag_s: float) -> Array:
    """y with lag_s dy/dt = x - y, y(0) = 0, exact for x linear between the times ``t``
    (x itself for lag_s = 0): y_k+1 = a y_k + x_k+1 - a x_k - lag_s (1 - a) (x_k+1 - x_k) / h,
    a = exp(-h / lag_s)."""
    if lag_s == 0.0:
        return x
    widths, which = step_widths(t)
    decays = np.exp(-widths / lag_s)
    h, a = widths[which][:, None], decays[which][:, None]
    step = x[1:] - a * x[:-1] - lag_s * (1.0 - a) * np.diff(x, axis=0) / h
    return affine_recurrence(_decays(tuple(decays.tolist()), x.shape[1]), which, step)


@lru_cache(maxsize=64)
def _decays(decays: tuple[float, ...], size: int) -> tuple[Transition, ...]:
    """The lag's transitions a I, one per step width: kept, as every Picard pass lags its
    loads on the same grid."""
    return tuple(Transition(value * np.eye(size)) for value in decays)


def step_widths(t: Array) -> tuple[Array, NDArray[np.intp]]:
    """The distinct widths of the steps between the times ``t``, s, and each step's index
    into them. Widths equal to ``WIDTH_DECIMALS`` decimals are one, represented by the first
    of them: sample times carry round-off (a grid of 0.01 s steps to 20 s has four widths at
    1e-15 s), and each change of width starts a new run of ``affine_recurrence``."""
    h = np.diff(t)
    _, first, which = np.unique(np.round(h, WIDTH_DECIMALS), return_index=True,
                                return_inverse=True)  # fmt: skip
    return h[first], which


def _voltages(scenario: Scenario, t: Array) -> Array:
    """The two motors' voltages at ``t``, shape (n, 2): a robot's commands as its reference's
    drives take them, clamped and in each wheel's forward sense (``command_input``)."""
    if scenario.robot is None:
        return np.column_stack([scenario.left_voltage(t), scenario.right_voltage(t)])
    robot = scenario.robot.robot
    sides = ((scenario.left_voltage, robot.left_direction),
             (scenario.right_voltage, robot.right_direction))  # fmt: skip
    return np.column_stack([command_input(profile, robot.actuator, direction)(t)
                            for profile, direction in sides])  # fmt: skip


Hold = tuple[Transition, Array, Array]


def _holds(a: Array, b: Array, t: Array) -> tuple[Array, list[Hold]]:
    """Which distinct width each step between the times ``t`` has, and each width's
    first-order hold (``_first_order_hold``): one matrix exponential per distinct width."""
    widths, which = step_widths(t)
    return which, [_first_order_hold(a, b, float(h)) for h in widths]


def _velocities(
    b: Array,
    free: Array,
    which: Array,
    holds: Sequence[Hold],
    after: Array,
    before: Array,
    products: Array,
    currents: int = 2,
) -> Array:
    """nu at the sample times: the exact response of z' = A z + B w to inputs w linear within
    each interval, from w(t_k) (voltages just after t_k) to w(t_k+1) (voltages just before).

    Per interval of length h, with the augmented exponential of ``scipy.signal.lsim``'s
    first-order hold: z_k+1 = Ad z_k + Bd0 w_k + Bd1 w_k+1; step k's hold is
    ``holds[which[k]]`` (``_holds``); z's first ``currents`` entries are the motors' currents.
    """
    start = np.column_stack([after, products])
    end = np.column_stack([before, products])
    drive = np.empty((which.size, b.shape[0]))  # the inputs' share of each step, all at once
    for index, (_, bd0, bd1) in enumerate(holds):
        steps = which == index
        drive[steps] = start[:-1][steps] @ bd0.T + end[1:][steps] @ bd1.T
    z = affine_recurrence([ad for ad, _, _ in holds], which, drive)
    return z[:, currents:] @ free.T


def _first_order_hold(a: Array, b: Array, h: float) -> Hold:
    """(Ad, Bd0, Bd1) of one interval h with inputs interpolated linearly across it (Ad as a
    ``Transition``: every pass steps it)."""
    n, m = b.shape
    block = np.zeros((n + 2 * m, n + 2 * m))
    block[:n, :n] = a * h
    block[:n, n : n + m] = b * h
    block[n : n + m, n + m :] = np.eye(m)
    exp = expm(block)
    bd1 = exp[:n, n + m :]
    return Transition(exp[:n, :n]), exp[:n, n : n + m] - bd1, bd1


def _integrate_pose(t: Array, nu: Array, offset_m: float) -> PredictedPath:
    """The centre of mass' path: the axle's, integrated, and ``offset_m`` ahead of it."""
    theta = cumulative_simpson(nu[:, OMEGA], x=t, initial=0.0)
    cos, sin = np.cos(theta), np.sin(theta)
    v, u = nu[:, V], nu[:, U]
    x, y = cumulative_simpson([v * cos - u * sin, v * sin + u * cos], x=t, initial=0.0)
    x, y = x + offset_m * cos, y + offset_m * sin
    return PredictedPath(t=t, x=x, y=y, theta=theta, v=v, omega=nu[:, OMEGA], u=u)
