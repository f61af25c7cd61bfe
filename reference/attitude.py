"""The free chassis' attitude in the reference: its pitch and roll on the contacts' sinks move
its centre of mass over the axle.

A free chassis stands on its wheels' and casters' soft contacts. As their loads move (the roll
load transfer between the wheels, the pitch load transfer between the wheels and one caster),
their sinks follow, and the rigid chassis rolls and pitches with them. Sphere wheels touch the
floor right below their centres, so the axle stays over the wheels' contact points; a point of
the chassis z above the axle swings over them. With wheel j's sink change ds_j (-2 its lever's
shift, ``reference.robot.rolling_levers``: the lever is r - s/2) the roll, right side down, is

    psi = (ds_2 - ds_1) / (2 l),

which moves the chassis' inertial centre (``reference.casters``: (x_i, z_i) in the chassis'
frame) sideways by E = -L psi (to the right in a left turn), L = z_i cos(phi_0) - x_i
sin(phi_0) its height above the axle on the chassis pitched by phi_0 at rest. On one caster
(the pitch load transfer's chassis, ``ReferenceOptions.pitch_arm_m``) the caster carries what
the wheels give up, dN_c = -(q_1 + q_2) (q_j the wheels' lagged load changes: the weight is
unchanged, the caster's sink taken to follow with the wheels' lag), and sinks by
ds_c = s'_c dN_c + s''_c dN_c^2 (its sink's slope and half curvature in its load at rest). The
caster's sink is s_c = r_c - z_o - z_c cos(phi) + x_c sin(phi) for the axle's height
z_o = r - mean(s_j) and the pitch phi (nose down), so

    dphi = (ds_c - mean(ds_j)) / a_c,   a_c = x_c cos(phi_0) + z_c sin(phi_0),

and the inertial centre, x_i cos(phi) + z_i sin(phi) ahead of the axle, moves ahead by
L dphi, the same L. (Accelerating, the wheels take load from a caster ahead: the nose rises
and a centre of mass above the axle moves back; a caster behind has a negative a_c.)

On two or more casters (no caster arm: the wheels' loads carry none of the pitch moment) the
chassis still pitches, on the casters' sinks: the acceleration's moment P = h (F1 + F2) +
I_spin (dw1/dt + dw2/dt) (the ground forces, h below the centre of mass, and the wheels' spin
momentum's rate) pitches it nose up by C_p P, C_p its pitch compliance from the supports'
stiffnesses (``ddxval.mjcf.robot_support.pitch_compliance_rad_per_N_m``; MuJoCo's settled
chassis pitches so under a torque within 4e-4 on free_dcmotors), through the sink's lag: the
state ``caster_pitch`` (``caster_pitch``), added to dphi.

In the graph the chassis' inertial centre is then at D = d + L dphi ahead of the axle and
E beside it (``reference.robot.chassis`` with ``attitude``): its velocity (v - E omega,
u + D omega) through modulated transformers, which hand the yaw D times the lateral and -E
times the longitudinal force it takes, the turning chassis' whole coupling. The centre's own
motion over the chassis (its rates dD/dt, dE/dt, micrometres per second, whose forces
M (d2D/dt2 - omega dE/dt, d2E/dt2 + omega dD/dt) the closed form puts at 2.7 um of
geared_spheres' 10 s turn) is left out.
"""

from __future__ import annotations

from bgmodel.expr import Expr, symbol
from bgmodel.graph import BondGraph, signal_symbol
from ddxval.parameters import RobotParameters
from ddxval.reference.options import ReferenceOptions

ATTITUDE_PARAMETERS = ("h_i", "k_psi", "k_phi0", "k_phi1", "k_phi2")
"""The attitude's coefficients: the roll psi = k_psi (shift_1 - shift_2), the pitch dphi =
k_phi0 (shift_1 + shift_2) + k_phi1 Q + k_phi2 Q^2 (Q = q_1 + q_2), and the inertial centre's
height above the axle h_i = L, which moves it by D - d = L dphi and E = -L psi (``angles``)."""


def _shift(load: Expr) -> Expr:
    """A wheel's lever shift at the lagged load change ``load`` (``rolling_levers``)."""
    slope, curve = symbol("rho_N", "param"), symbol("rho_NN", "param")
    cubic = symbol("rho_NNN", "param")
    return slope * load + curve * load * load + cubic * load * load * load


def _shift_rate(load: Expr, rate: Expr) -> Expr:
    """The rate of ``_shift`` at the load change ``load`` moving at ``rate``."""
    slope, curve = symbol("rho_N", "param"), symbol("rho_NN", "param")
    cubic = symbol("rho_NNN", "param")
    return (slope + 2.0 * curve * load + 3.0 * cubic * load * load) * rate


def _loads() -> tuple[Expr, Expr]:
    """The wheels' lagged load changes q_1, q_2 (states ``load1``, ``load2``)."""
    return symbol("load1", "state"), symbol("load2", "state")


def angles(pitched: bool = False) -> tuple[Expr, Expr]:
    """(dphi, psi): the chassis' pitch (nose down) and roll (right side down) from rest, rad,
    as expressions of the wheels' lagged load changes and ``ATTITUDE_PARAMETERS`` (module
    docstring: the lever shift of wheel j is -ds_j / 2, so psi = (shift_1 - shift_2) / l and
    dphi = (shift_1 + shift_2 + ds_c) / a_c), and where ``pitched`` the casters' pitch (the
    state ``caster_pitch``: ``caster_pitch``)."""
    q1, q2 = _loads()
    shift1, shift2 = _shift(q1), _shift(q2)
    k_psi, k_phi0, k_phi1, k_phi2 = (symbol(name, "param") for name in ATTITUDE_PARAMETERS[1:])
    total = q1 + q2
    pitch = k_phi0 * (shift1 + shift2) + k_phi1 * total + k_phi2 * total * total
    if pitched:
        pitch = pitch + symbol(CASTER_PITCH, "state")
    return pitch, k_psi * (shift1 - shift2)


def angle_rates(rate1: Expr, rate2: Expr, caster_rate: Expr | None = None) -> tuple[Expr, Expr]:
    """(d(dphi)/dt, d(psi)/dt), rad/s, the rates of ``angles`` with the lagged loads' rates
    ``rate1``, ``rate2`` (the lag's dq_j/dt) and the casters' pitch's ``caster_rate``."""
    q1, q2 = _loads()
    shift1, shift2 = _shift_rate(q1, rate1), _shift_rate(q2, rate2)
    k_psi, k_phi0, k_phi1, k_phi2 = (symbol(name, "param") for name in ATTITUDE_PARAMETERS[1:])
    pitch = k_phi0 * (shift1 + shift2) + (k_phi1 + 2.0 * k_phi2 * (q1 + q2)) * (rate1 + rate2)
    if caster_rate is not None:
        pitch = pitch + caster_rate
    return pitch, k_psi * (shift1 - shift2)


def offsets(pitched: bool = False) -> tuple[Expr, Expr]:
    """(D - d, E): the inertial centre's moves ahead of and beside its rest place (module
    docstring), L dphi and -L psi of the chassis' ``angles``."""
    pitch, roll = angles(pitched)
    height = symbol("h_i", "param")
    return height * pitch, -height * roll


CASTER_PITCH = "caster_pitch"
"""The state of the chassis' pitch on two or more casters (``caster_pitch``)."""
CASTER_PITCH_PARAMETERS = ("k_cf", "k_cw")
"""The casters' pitch per ground force and per wheel torque (``caster_pitch_values``)."""


def caster_pitch(g: BondGraph) -> None:
    """The chassis' pitch on two or more casters, the state ``caster_pitch``: the wheels'
    loads carry none of the acceleration's moment P = h (F1 + F2) + I_spin (dw1/dt + dw2/dt)
    (the ground forces at the contacts, h below the centre of mass, and the wheels' spin
    momentum's rate, the torques on their rotor inertias J times I_spin / J), which the casters
    take on their sinks, so the chassis pitches nose up by C_p P (C_p its pitch compliance,
    ``ddxval.mjcf.robot_support.pitch_compliance_rad_per_N_m``), through the sink's lag tau_n:
    tau_n dphi_c/dt = -(k_cf (F1 + F2) + k_cw (tau_1 + tau_2)) - dphi_c (signals ``F1``,
    ``F2``, ``wheel_torque1``, ``wheel_torque2``; the graph detects them)."""
    k_cf, k_cw = (g.param(name, 0.0) for name in CASTER_PITCH_PARAMETERS)
    forces = signal_symbol("F1") + signal_symbol("F2")
    torques = signal_symbol("wheel_torque1") + signal_symbol("wheel_torque2")
    state, lag = symbol(CASTER_PITCH, "state"), symbol("tau_n", "param")
    g.integrate(CASTER_PITCH, (-(k_cf * forces + k_cw * torques) - state) / lag)


def attitude_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """``ATTITUDE_PARAMETERS`` of the options' geometry (module docstring): h_i = L,
    k_psi = 1 / l; with a caster arm a_c, k_phi0 = 1 / a_c, k_phi1 = -s'_c / a_c,
    k_phi2 = s''_c / a_c."""
    arm = options.caster_arm_m
    values = dict.fromkeys(ATTITUDE_PARAMETERS, 0.0)
    values["h_i"] = options.cm_height_m
    values["k_psi"] = 1.0 / parameters.half_axle_m
    if arm != 0.0:
        values["k_phi0"] = 1.0 / arm
        values["k_phi1"] = -options.caster_sink_slope_m_per_N / arm
        values["k_phi2"] = options.caster_sink_curve_m_per_N2 / arm
    return values


def caster_pitch_values(parameters: RobotParameters,
                        options: ReferenceOptions) -> dict[str, float]:  # fmt: skip
    """``CASTER_PITCH_PARAMETERS`` (``caster_pitch``): k_cf = C_p h, k_cw = C_p I_spin / J."""
    compliance = options.caster_pitch_compliance_rad_per_N_m
    return {"k_cf": compliance * options.roll_lever_m,
            "k_cw": compliance * options.wheel_spin_inertia_kg_m2
            / parameters.rotor_inertia_kg_m2}  # fmt: skip
