"""How the MuJoCo twin rests on the floor, in closed form: each contact's weight, load and sink.

The planar twin's chassis cannot roll or pitch: each wheel carries m g / 2. The free chassis
(``build._make_free``) stands on its two wheels and one or two frictionless casters, and MuJoCo
decides the share of each contact from its soft-constraint law (``ddxval.soft_contact``): a
resting contact sunk by s pushes with f(s) = K d(s)^2 s / ((1 - d(s)) A), so contacts at the
same sink carry loads in the ratio of their 1/A, A being MuJoCo's diagonal approximation of the
contact's inverse inertia (``mj_diagApprox``: the sum of the two bodies' translational
``body_invweight0``, the floor's 0).

``body_invweight0`` of a body (``engine_setconst.c``) is the mean diagonal of J M^-1 J^T for the
translation of its centre of mass, at qpos0. For a point p (from the robot's CM) of the free
chassis, the free joint's block of M^-1 is the rigid robot's with the wheels spinning freely on
their hinges (the Schur complement of the wheel dofs): mass m, and about the CM the principal
inertias (the robot is symmetric about its x-z plane, every CM at z = 0)

    I_roll  = I_c,tilt + 2 (I_w,diameter + m_w l^2),
    I_pitch = I_c,tilt + m_c (x_c - d)^2 + 2 m_w d^2 + 2 I_spin I_arm / (I_spin + I_arm),
    I_yaw   = Iz (``build.mass_properties`` books it so),

the pitch losing the wheels' spin inertia I_spin but for what its coupling through the rotor's
armature I_arm leaves. With v_p = v_cm + omega x p,

    A(p) = 1/m + (a (p_y^2 + p_z^2) + b (p_x^2 + p_z^2) + c (p_x^2 + p_y^2)) / 3,

(a, b, c) = 1 / (I_roll, I_pitch, I_yaw). A wheel's centre is p = (-d, +-l, 0), the chassis'
centre of mass p = (x_c - d, 0, 0): the casters, geoms of the chassis, take its A. In the
planar twin only the yaw turns: A = 1/m + l^2 / (3 Iz).

At rest (J v = 0, qacc = 0) the chassis, pitched by phi (nose down) with its origin at height
z_o, sinks the wheels by s_w = r - z_o and a caster at (x_k, z_k) of the chassis frame by
s_k = r_c - z_o - z_k cos(phi) + x_k sin(phi). Vertical balance and moments about the axle,

    2 f_w(s_w) + sum_k f_k(s_k) = m g,   sum_k x_k f_k(s_k) = m g d,

fix z_o and phi. Two casters at +-x_k with the CM on the axle (d = 0): phi = 0, every contact
at the same sink, and each wheel carries m g / 2 * (1/A_w) / (1/A_w + 1/A_c), less than half
the weight (the casters' A is the smaller, 1/m). One caster ahead of the CM: the moments alone
give it m g d / x_k and each wheel m g (1 - d / x_k) / 2; the chassis pitches until each sink
carries its load.

Turning, the free chassis also rolls a little: the centripetal force m v omega acts at the
wheels' contact points, h = r - s_w/2 below the centre of mass, and the spinning wheels'
gyroscopic torque I_spin (w1 + w2) omega adds to that moment; the casters on the centre line
resist no roll, so the outer wheel carries dN / 2 = (m h v + I_spin (w1 + w2)) omega / (2 l)
more and the inner as much less (``roll_transfer``: h and I_spin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from ddxval.mjcf.build import CASTER_OFFSETS_M, CASTER_RADIUS_M, CM_OFFSET_M, mass_properties
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import RobotParameters
from ddxval.soft_contact import (
    LOAD_STEP,
    WheelSupport,
    lever_load_coefficients,
    planar_inverse_inertia_1_kg,
    rest_force_N,
    rest_sink_m,
)

MAX_PITCH_RAD = 0.1
"""The rest pitch is searched in [-MAX_PITCH_RAD, MAX_PITCH_RAD] (a sink of millimetres tilts
the chassis by milliradians)."""


@dataclass(frozen=True)
class RestingTwin:
    """The twin at rest on the floor, from its parameters and options (module docstring).

    Attributes:
        wheel_load_N: each wheel's normal load.
        wheel_sink_m: each wheel's penetration into the floor.
        wheel_inverse_inertia_1_kg: A of a wheel contact (the wheel body's body_invweight0).
        caster_loads_N: each caster's normal load (none in the planar twin).
        caster_sinks_m: each caster's penetration.
        caster_inverse_inertia_1_kg: A of a caster contact (the chassis' body_invweight0; NaN
            without casters).
        pitch_rad: the chassis' pitch, nose down positive.
    """

    wheel_load_N: float
    wheel_sink_m: float
    wheel_inverse_inertia_1_kg: float
    caster_loads_N: tuple[float, ...]
    caster_sinks_m: tuple[float, ...]
    caster_inverse_inertia_1_kg: float
    pitch_rad: float

    @property
    def wheel_support(self) -> WheelSupport:
        """What the reference's soft law needs of it: each wheel's load and A."""
        return WheelSupport(self.wheel_load_N, self.wheel_inverse_inertia_1_kg)


def inverse_inertias_1_kg(
    parameters: RobotParameters, options: MujocoOptions
) -> tuple[float, float]:
    """(A of a wheel, A of the chassis): the two bodies' translational ``body_invweight0``."""
    p = parameters
    if options.variant == "planar":
        return planar_inverse_inertia_1_kg(p), 1.0 / p.mass_kg
    masses = mass_properties(p, CM_OFFSET_M[options.casters])
    d, half_axle = masses.cm_offset_m, p.half_axle_m
    m_w, tilt = masses.wheel_mass_kg, masses.chassis_inertia_kg_m2[0]
    spin, armature = masses.wheel_spin_inertia_kg_m2, masses.armature_kg_m2
    roll = tilt + 2.0 * (masses.wheel_diameter_inertia_kg_m2 + m_w * half_axle**2)
    pitch = (tilt + masses.chassis_mass_kg * (masses.chassis_com_x_m - d) ** 2
             + 2.0 * m_w * d * d + 2.0 * spin * armature / (spin + armature))  # fmt: skip
    inverse = (1.0 / roll, 1.0 / pitch, 1.0 / p.yaw_inertia_kg_m2)

    def at(px: float, py: float) -> float:
        a, b, c = inverse
        return 1.0 / p.mass_kg + (a * py * py + b * px * px + c * (px * px + py * py)) / 3.0

    return at(-d, half_axle), at(masses.chassis_com_x_m - d, 0.0)


def resting_twin(parameters: RobotParameters, options: MujocoOptions) -> RestingTwin:
    """The twin's rest on the floor: loads, sinks and pitch (module docstring)."""
    p = parameters
    constraint = options.soft_constraint
    wheel_a, chassis_a = inverse_inertias_1_kg(p, options)
    if options.variant == "planar":
        load = p.wheel_normal_load_N
        sink = rest_sink_m(constraint, load, wheel_a, p.wheel_radius_m)
        return RestingTwin(load, sink, wheel_a, (), (), math.nan, 0.0)
    d = CM_OFFSET_M[options.casters]
    casters = CASTER_OFFSETS_M[options.casters]
    weight = p.mass_kg * p.gravity_m_s2
    height = CASTER_RADIUS_M - p.wheel_radius_m  # z_k: the casters' centres in the chassis frame

    def sinks(wheel_sink: float, pitch: float) -> list[float]:
        return [CASTER_RADIUS_M - (p.wheel_radius_m - wheel_sink) - height * math.cos(pitch)
                + x * math.sin(pitch) for x in casters]  # fmt: skip

    def wheel_sink_at(pitch: float) -> float:  # vertical balance at this pitch (s_w < 0: lifted)
        def excess(sink: float) -> float:
            loads = [rest_force_N(constraint, s, chassis_a) for s in sinks(sink, pitch)]
            return 2.0 * rest_force_N(constraint, sink, wheel_a) + sum(loads) - weight

        r = p.wheel_radius_m
        return float(brentq(excess, -r, r, xtol=1e-18, rtol=4 * 2.0**-52, maxiter=200))

    def moment(pitch: float) -> float:  # about the axle: the casters' against the weight's
        caster_sinks = sinks(wheel_sink_at(pitch), pitch)
        loads = [rest_force_N(constraint, s, chassis_a) for s in caster_sinks]
        return sum(x * f for x, f in zip(casters, loads, strict=True)) - weight * d

    pitch = float(brentq(moment, -MAX_PITCH_RAD, MAX_PITCH_RAD, xtol=1e-15, rtol=4 * 2.0**-52))
    wheel_sink = wheel_sink_at(pitch)
    caster_sinks = tuple(sinks(wheel_sink, pitch))
    return RestingTwin(
        wheel_load_N=rest_force_N(constraint, wheel_sink, wheel_a),
        wheel_sink_m=wheel_sink,
        wheel_inverse_inertia_1_kg=wheel_a,
        caster_loads_N=tuple(rest_force_N(constraint, s, chassis_a) for s in caster_sinks),
        caster_sinks_m=caster_sinks,
        caster_inverse_inertia_1_kg=chassis_a,
        pitch_rad=pitch,
    )


def roll_transfer(parameters: RobotParameters, options: MujocoOptions) -> tuple[float, float]:
    """(h, I_spin) of the twin's roll load transfer (``ReferenceOptions.roll_lever_m``): the
    centre of mass above the wheels' contact points (half-way into the sink s_w), and each
    wheel body's spin inertia, whose gyroscopic torque turning adds to the roll moment (the
    rotor's armature, a joint-space term, has none); (0, 0) for the planar twin, which cannot
    roll. The centre of mass sits on the chassis frame's axle line, d ahead of the axle: at the
    axle's height r - s_w on two casters, and lower by d sin(phi) on one, whose chassis rests
    pitched nose down by phi, so h = r - s_w / 2 - d sin(phi) (on one caster 45 um lower, which
    is 0.09% of the roll transfer: MuJoCo's steady turn carries 1.75 mN less than without it)."""
    if options.variant == "planar":
        return 0.0, 0.0
    rest = resting_twin(parameters, options)
    offset = CM_OFFSET_M[options.casters]
    masses = mass_properties(parameters, offset)
    height = parameters.wheel_radius_m - 0.5 * rest.wheel_sink_m - offset * math.sin(rest.pitch_rad)
    return height, masses.wheel_spin_inertia_kg_m2


def roll_heave_1_N(parameters: RobotParameters, options: MujocoOptions) -> float:
    """k_h of the roll heave: each wheel carries k_h dN^2 more under a roll transfer dN, 1/N.

    On casters fore and aft (two) the twin stands on four contacts, and the share of the weight
    the casters take depends on the chassis' height z (statically indeterminate, as the load
    split above). Turning, the wheels' loads move to N_0 + delta -+ dN/2: their sinks s(N) are
    curved in the load, so their mean, the axle's height, changes by s' delta + s'' dN^2 / 8,
    and the casters on the centre line follow it: n_c casters change their loads by
    n_c G_c' (s' delta + s'' dN^2 / 8), G_c' = df/ds of a caster at rest. The weight being
    constant, 2 delta = -n_c G_c' (s' delta + s'' dN^2 / 8):

        delta = -n_c G_c' s'' dN^2 / (8 (2 + n_c G_c' s')),

    s' = -2 rho_N, s'' = -4 rho_NN (``lever_load_coefficients``): s'' < 0, so the wheels sink
    less on average and take load back from the casters (2.95 mN each at 10/15 V, 2.5 N of
    transfer; MuJoCo's steady turn: 2.96). One caster: the moments about the axle fix the
    wheels' load whatever the sinks (statically determinate), k_h = 0; the planar twin: 0."""
    if options.variant == "planar" or options.casters != 2:
        return 0.0
    rest = resting_twin(parameters, options)
    constraint = options.soft_constraint
    radius = parameters.wheel_radius_m
    slope, curve = lever_load_coefficients(constraint, rest.wheel_support, radius,
                                           parameters.friction_coefficient)  # fmt: skip
    first, second = -2.0 * slope, -4.0 * curve
    sink, a = rest.caster_sinks_m[0], rest.caster_inverse_inertia_1_kg
    step = LOAD_STEP * sink
    stiffness = (rest_force_N(constraint, sink + step, a)
                 - rest_force_N(constraint, sink - step, a)) / (2.0 * step)  # fmt: skip
    casters = len(rest.caster_sinks_m)
    return -casters * stiffness * second / (8.0 * (2.0 + casters * stiffness * first))


def settled_start_m(parameters: RobotParameters, options: MujocoOptions) -> float:
    """How far ahead of the reference's start the settled twin's centre of mass stands, m.

    Settling, the free chassis pitches nose down by phi (``resting_twin``) about its axle; the
    wheels, held to the chassis by their motors' damping, turn with it, and a wheel turning on
    the floor rolls: its contact point does not slide, so friction does not resist it, and the
    axle (with the whole robot) moves forward by the lever arm times the turn,
    (r - s_w/2) phi. 0 for the planar twin, which cannot pitch."""
    rest = resting_twin(parameters, options)
    return (parameters.wheel_radius_m - 0.5 * rest.wheel_sink_m) * rest.pitch_rad


def twin_wheel_support(parameters: RobotParameters, options: MujocoOptions) -> WheelSupport:
    """Each wheel's rest load and contact weight A in the twin of these options."""
    return resting_twin(parameters, options).wheel_support
