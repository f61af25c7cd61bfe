"""How a user's robot rests on the floor in its twin, from the robot's numbers: each contact's
weight A and each wheel's load (``ddxval.mjcf.support`` does the same for the built-in twin).

MuJoCo's diagonal approximation of a contact's inverse inertia (``mj_diagApprox``) is the sum
of the two bodies' translational ``body_invweight0``, the floor's 0: for a wheel, its body's;
for a ball caster, its ball's; for a support geom, the chassis' (taken at the chassis' centre
of mass: MuJoCo weighs the geom's own body at its own, which differs where the chassis is
several welded bodies). ``body_invweight0`` of a body
(``engine_setconst.c``) is the mean diagonal of J M^-1 J^T for the translation of its centre of
mass at the reference pose: here M is assembled from the robot file's bodies, each's velocity
a linear map of the generalized velocities (the chassis' free joint, 3 translations and 3
rotations, or its slides and yaw hinge; each wheel's hinge about the axle, its armature on its
diagonal; each ball caster's 3 rotations), M = sum over bodies of m J_v^T J_v + J_w^T I J_w.
The result does not depend on where the joints' frames sit (any coordinates of the same motions
give the same J M^-1 J^T).

At rest each contact sunk by s pushes f(s) = K d(s)^2 s / ((1 - d(s)) A)
(``ddxval.soft_contact.rest_force_N``; on the pyramidal cone A times its normal factor, a
wheel's or a ball caster's of its own friction: ``caster_normal_factor``), and the chassis
settles where the contacts carry the weight and, on a free chassis, its moment about the
axle: 2 n f_w(s_w) + sum_k f_k(s_k) = m g (n the wheel's contact points, ``CONTACT_POINTS``),
sum_k a_k f_k(s_k) = m g a_cm, with s_w = r - z_o and s_k = r_k - z_o - z_k cos(phi) + x_k sin(phi)
for the axle's height z_o and the pitch phi (nose down positive), a = x cos(phi) + z sin(phi)
how far ahead of the axle the pitched chassis carries a point (x, z): the caster's contact
point, r_k below its centre, and the robot's centre of mass. A planar chassis cannot
pitch, so its wheels carry m g / 2 each without casters. A robot that is not symmetric about
its centre line (its centre of mass or a caster beside it) or a free chassis on its wheels alone
(it tips over) has no such rest: ``ParameterError`` naming why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.optimize import brentq

from ddxval.errors import ParameterError
from ddxval.robot_file import Caster, Robot
from ddxval.soft_contact import (
    LOAD_STEP,
    SoftConstraint,
    WheelSupport,
    lever_load_coefficients,
    normal_factor,
    rest_force_N,
)

CENTRE_LINE_TOLERANCE = 1e-9
"""A centre of mass or caster within this share of the half track of the centre line is on it."""
CONTACT_POINTS = {"sphere": 1, "ellipsoid": 1, "cylinder": 2, "capsule": 2}
"""How many contact points MuJoCo gives a wheel of each shape on the floor: a cylinder or capsule
lying on it touches at the two ends of the line along its axle (each carrying half its load)."""
MAX_PITCH_RAD = 0.2
"""The rest pitch is searched in [-MAX_PITCH_RAD, MAX_PITCH_RAD]."""


@dataclass(frozen=True)
class RobotRest:
    """A user's robot at rest in its twin.

    Attributes:
        wheel_load_N: each wheel's normal load.
        wheel_inverse_inertia_1_kg: A of a wheel's contact.
        caster_loads_N: each caster's load, in the robot file's order.
        pitch_rad: the chassis' pitch, nose down positive (0 on a planar chassis).
        wheel_sink_m: each wheel's penetration into the floor (NaN where not solved: a planar
            chassis without casters).
        caster_sinks_m: each caster's penetration.
        caster_normal_weights_1_kg: the weight of each caster's normal row: A of its contact
            times its normal factor (``caster_normal_factor``), with which it pushes at rest.
        caster_arms_m: how far ahead of the axle each caster's contact point lies, pitched.
    """

    wheel_load_N: float
    wheel_inverse_inertia_1_kg: float
    caster_loads_N: tuple[float, ...]
    pitch_rad: float
    wheel_sink_m: float = math.nan
    caster_sinks_m: tuple[float, ...] = ()
    caster_normal_weights_1_kg: tuple[float, ...] = ()
    caster_arms_m: tuple[float, ...] = ()

    @property
    def wheel_support(self) -> WheelSupport:
        """What the reference's soft law needs of it: each wheel's load and A."""
        return WheelSupport(self.wheel_load_N, self.wheel_inverse_inertia_1_kg)


def _skew(p: np.ndarray) -> np.ndarray:
    """The matrix of p x (.)."""
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


def _bodies(robot: Robot) -> tuple[list[tuple[float, np.ndarray, np.ndarray, np.ndarray,
                                              np.ndarray]], int, np.ndarray]:  # fmt: skip
    """Every body's (mass, centre, inertia, J_v, J_w) at the reference pose in the robot's
    frame (origin at the axle midpoint), the number of generalized velocities, and the
    armature on M's diagonal."""
    free = robot.chassis_joint == "free"
    base = 6 if free else 4
    balls = [c for c in robot.casters if c.kind == "ball"]
    n = base + 2 + 3 * len(balls)
    armature = np.zeros(n)
    armature[base:base + 2] = robot.actuator.armature_kg_m2

    def chassis_point(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        jv, jw = np.zeros((3, n)), np.zeros((3, n))
        jv[:, :3] = np.eye(3)
        if free:  # v = v_o + w x p = v_o - p x w
            jw[:, 3:6] = np.eye(3)
            jv[:, 3:6] = -_skew(p)
        else:  # the yaw hinge about z through the origin
            jw[2, 3] = 1.0
            jv[:, 3] = np.cross([0.0, 0.0, 1.0], p)
        return jv, jw

    bodies = []
    centre = np.array(robot.chassis_centre_of_mass_m)
    jv, jw = chassis_point(centre)
    bodies.append((robot.chassis_mass_kg, centre, np.array(robot.chassis_inertia_kg_m2), jv, jw))
    w = robot.wheel
    for index, y in enumerate((robot.half_track_m, -robot.half_track_m)):
        centre = np.array([0.0, y, 0.0])
        jv, jw = chassis_point(centre)
        jw[1, base + index] += 1.0
        inertia = np.diag([w.diameter_inertia_kg_m2, w.spin_inertia_kg_m2,
                           w.diameter_inertia_kg_m2])  # fmt: skip
        bodies.append((w.mass_kg, centre, inertia, jv, jw))
    for index, ball in enumerate(balls):
        centre = np.array(ball.position_m)
        jv, jw = chassis_point(centre)
        start = base + 2 + 3 * index
        jw[:, start:start + 3] += np.eye(3)
        bodies.append((ball.mass_kg, centre, ball.inertia_kg_m2 * np.eye(3), jv, jw))
    return bodies, n, armature


def inverse_weights(robot: Robot) -> tuple[float, float, tuple[float, ...]]:
    """(A of a wheel, A of the chassis, A of each caster): the translational
    ``body_invweight0`` of the bodies the contacts are on (module docstring)."""
    bodies, _, armature = _bodies(robot)
    mass_matrix = np.diag(armature)
    for mass, _, inertia, jv, jw in bodies:
        mass_matrix += mass * jv.T @ jv + jw.T @ inertia @ jw
    inverse = np.linalg.inv(mass_matrix)

    def weight(jv: np.ndarray) -> float:
        return float(np.trace(jv @ inverse @ jv.T) / 3.0)

    wheel, chassis = weight(bodies[1][3]), weight(bodies[0][3])
    balls = iter(body[3] for body in bodies[3:])
    casters = tuple(weight(next(balls)) if c.kind == "ball" else chassis for c in robot.casters)
    return wheel, chassis, casters


def wheel_normal_factor(robot: Robot, constraint: SoftConstraint) -> float:
    """How much a wheel's normal regulariser exceeds (1 - d)/d A: 1 on the elliptic cone, the
    pyramid's R_e / 4 over it on the pyramidal (``ddxval.soft_contact.normal_factor``, of the
    wheel's friction). A support caster's frictionless condim-1 contact has its own normal row
    (factor 1) on either cone."""
    return normal_factor(constraint, robot.contact.friction[0])


def caster_normal_factor(caster: Caster, constraint: SoftConstraint) -> float:
    """How much a caster's normal regulariser exceeds (1 - d)/d A: a ball's, on its condim-3
    contact, the wheel's law of its own friction (``wheel_normal_factor``); a support geom's
    frictionless condim-1 contact has its own normal row (1) on either cone."""
    if caster.kind == "support":
        return 1.0
    return normal_factor(constraint, caster.friction_coefficient)


def robot_rest(robot: Robot, constraint: SoftConstraint) -> RobotRest:
    """The robot's rest on the floor in its twin (module docstring); on the pyramidal cone each
    wheel's and each ball caster's rest force takes its normal factor (``wheel_normal_factor``,
    ``caster_normal_factor``)."""
    _check_symmetric(robot)
    wheel_a, _, caster_a = inverse_weights(robot)
    wheel_n = wheel_normal_factor(robot, constraint) * wheel_a  # its normal row's weight
    caster_n = tuple(caster_normal_factor(c, constraint) * a  # their normal rows' weights
                     for c, a in zip(robot.casters, caster_a, strict=True))  # fmt: skip
    weight = robot.mass_kg * robot.gravity_m_s2
    r = robot.wheel.radius_m
    casters = robot.casters
    if robot.chassis_joint == "planar" and not casters:
        return RobotRest(weight / 2.0, wheel_a, (), 0.0)
    if robot.chassis_joint == "free" and not casters:
        raise ParameterError("casters", [], "at least one: a free chassis on its wheels alone "
                             "tips over", robot.name)  # fmt: skip

    points = CONTACT_POINTS[robot.wheel.shape]

    def caster_sinks(height: float, pitch: float) -> list[float]:
        return [c.radius_m - height - c.position_m[2] * math.cos(pitch)
                + c.position_m[0] * math.sin(pitch) for c in casters]  # fmt: skip

    def loads(height: float, pitch: float) -> tuple[float, list[float]]:
        wheel = points * rest_force_N(constraint, r - height, wheel_n)
        others = [rest_force_N(constraint, s, a)
                  for s, a in zip(caster_sinks(height, pitch), caster_n, strict=True)]
        return wheel, others

    def height_at(pitch: float) -> float:  # the vertical balance at this pitch
        def excess(height: float) -> float:
            wheel, others = loads(height, pitch)
            return 2.0 * wheel + sum(others) - weight
        return brentq(excess, 0.5 * r, 1.5 * r + max((abs(c.position_m[2]) + c.radius_m
                                                     for c in casters), default=0.0),
                      xtol=1e-16, rtol=1e-15)  # fmt: skip

    def arms(pitch: float) -> list[float]:  # the casters' contact points, below their centres
        return [_ahead((c.position_m[0], 0.0, c.position_m[2] - c.radius_m), pitch)
                for c in casters]  # fmt: skip

    def moment(pitch: float) -> float:  # about the axle: the casters' against the weight's
        _, others = loads(height_at(pitch), pitch)
        return sum(arm * f for arm, f in zip(arms(pitch), others, strict=True)) - (
            weight * _ahead(robot.centre_of_mass_m, pitch))  # fmt: skip

    pitch = 0.0 if robot.chassis_joint == "planar" else brentq(
        moment, -MAX_PITCH_RAD, MAX_PITCH_RAD, xtol=1e-16, rtol=1e-15)  # fmt: skip
    height = height_at(pitch)
    wheel, others = loads(height, pitch)
    return RobotRest(wheel, wheel_a, tuple(others), pitch, r - height,
                     tuple(caster_sinks(height, pitch)), caster_n, tuple(arms(pitch)))


def _ahead(point: tuple[float, float, float] | np.ndarray, pitch: float) -> float:
    """How far ahead of the axle a point (x, y, z) of the chassis lies, pitched by ``pitch``."""
    return float(point[0] * math.cos(pitch) + point[2] * math.sin(pitch))


def roll_transfer(robot: Robot, constraint: SoftConstraint) -> tuple[float, float]:
    """(h, I_spin) of a free robot's roll load transfer (``ReferenceOptions.roll_lever_m``,
    ``wheel_spin_inertia_kg_m2``; ``ddxval.mjcf.support.roll_transfer`` for the built-in twin).

    Turning, the wheels' lateral ground forces F_lat (frictionless casters take none) act at
    their contact points, half-way into the sink s_w below the floor's surface, and the robot's
    centre of mass (x_cm, z_cm in its frame) stands above them, on the chassis pitched nose
    down by phi, at z_o + z_cm cos(phi) - x_cm sin(phi) with the axle at z_o = r - s_w:

        h = r - s_w / 2 + z_cm cos(phi) - x_cm sin(phi).

    The casters on the centre line (``_check_symmetric``) resist no roll, so the two wheels'
    loads differ by dN = (h F_lat + I_spin (w1 + w2) omega) / l, I_spin the wheel body's own
    spin inertia (the rotor's armature is a joint-space term of MuJoCo's, without angular
    momentum in the world); (0, 0) for a planar chassis, which cannot roll. Ball casters' rolling
    masses m_k (``ball_casters``) resist the turn at their centres' heights h_k
    (``ddxval.reference.casters``), and the reference's chassis carries them in its inertial
    mass M + sum m_k: its lever is then (M h + sum m_k h_k) / (M + sum m_k), the height of the
    inertial centre (``inertial_centre_m``: h is affine in the point), the same moment."""
    if robot.chassis_joint == "planar":
        return 0.0, 0.0
    rest = robot_rest(robot, constraint)
    phi = rest.pitch_rad
    x, _, z = inertial_centre_m(robot, constraint)
    height = robot.wheel.radius_m - 0.5 * rest.wheel_sink_m + z * math.cos(phi) - x * math.sin(phi)
    return float(height), robot.wheel.spin_inertia_kg_m2


def inertial_centre_m(robot: Robot, constraint: SoftConstraint) -> np.ndarray:
    """The centre of the robot's inertia in its frame, shape (3,), m: its centre of mass and its
    ball casters' rolling masses at their centres (``ball_casters``), mass-weighted."""
    masses, _ = ball_casters(robot, constraint)
    balls = [c for c in robot.casters if c.kind == "ball"]
    moment = robot.mass_kg * np.array(robot.centre_of_mass_m) + sum(
        (m * np.array(c.position_m) for m, c in zip(masses, balls, strict=True)), np.zeros(3))
    return moment / (robot.mass_kg + sum(masses))


def _stiffnesses(robot: Robot, constraint: SoftConstraint,
                 rest: RobotRest) -> tuple[float, float, list[float]]:  # fmt: skip
    """(s', s'', G_k): a wheel's sink's first and second derivatives in its load at rest
    (``lever_load_coefficients``: s' = -2 rho_N, s'' = -4 rho_NN) and each caster's df/ds at
    its rest sink (a central difference of ``rest_force_N``, step LOAD_STEP s_k)."""
    slope, curve = lever_load_coefficients(constraint, rest.wheel_support, robot.wheel.radius_m,
                                           robot.contact.friction[0],
                                           CONTACT_POINTS[robot.wheel.shape])  # fmt: skip
    stiffness = []
    for sink, a in zip(rest.caster_sinks_m, rest.caster_normal_weights_1_kg, strict=True):
        step = LOAD_STEP * sink
        stiffness.append((rest_force_N(constraint, sink + step, a)
                          - rest_force_N(constraint, sink - step, a)) / (2.0 * step))  # fmt: skip
    return -2.0 * slope, -4.0 * curve, stiffness


def _stiffness_moments(robot: Robot,
                       constraint: SoftConstraint) -> tuple[float, float, list[float]]:
    """(s', s'', [S_0, S_1, S_2]): a wheel's sink's derivatives in its load (``_stiffnesses``)
    and the casters' stiffnesses' moments about the axle at rest, S_j = sum_k a_k^j G_k (a_k
    their contact points' arms on the pitched chassis)."""
    rest = robot_rest(robot, constraint)
    first, second, stiffness = _stiffnesses(robot, constraint, rest)
    arms = rest.caster_arms_m
    sums = [sum(g * a**j for g, a in zip(stiffness, arms, strict=True)) for j in range(3)]
    return first, second, sums


def roll_heave_1_N(robot: Robot, constraint: SoftConstraint) -> float:
    """k_h of a free robot's roll heave: each wheel carries k_h dN^2 more under a roll transfer
    dN, 1/N (``ddxval.mjcf.support.roll_heave_1_N`` for the built-in twin's two casters).

    Turning, the wheels' loads move to N_0 + delta -+ dN/2. Their sinks s(N) are curved in the
    load, so their mean, the axle's, changes by ds_w = s' delta + s'' dN^2 / 8, and the rigid
    chassis moves its casters' contact points (arms a_k ahead of the axle) with it and a pitch
    dphi: ds_k = ds_w + a_k dphi. The weight and its moment about the axle (where the wheels
    stand) do not change:

        2 delta + sum_k G_k (ds_w + a_k dphi) = 0,   sum_k a_k G_k (ds_w + a_k dphi) = 0,

    G_k = df/ds of caster k at rest. The second gives dphi = -ds_w S_1 / S_2 (S_j = sum_k
    a_k^j G_k), so the casters take G_e ds_w, G_e = S_0 - S_1^2 / S_2, and

        delta = -G_e s'' dN^2 / (8 (2 + G_e s')),   k_h = -G_e s'' / (8 (2 + G_e s')).

    Two casters alike fore and aft: S_1 = 0, G_e = 2 G_c, the built-in twin's; one caster:
    G_e = 0 (the moments fix the wheels' load whatever the sinks), k_h = 0; 0 for a planar
    chassis."""
    if robot.chassis_joint == "planar" or len(robot.casters) < 2:
        return 0.0
    first, second, sums = _stiffness_moments(robot, constraint)
    effective = sums[0] - sums[1] ** 2 / sums[2]
    return -effective * second / (8.0 * (2.0 + effective * first))


def pitch_arm_m(robot: Robot, constraint: SoftConstraint) -> float:
    """x_e, the arm of a free robot's pitch load transfer (``ReferenceOptions.pitch_arm_m``):
    a pitch moment M the contacts must add about the axle (the ground forces' h (F1 + F2) and
    the wheels' I_spin (dw1/dt + dw2/dt)) moves -M / x_e onto the two wheels together; 0
    where it moves none (``ddxval.compare.analysis.matching.twin_pitch_arm_m`` for the built-in
    twin).

    The rigid chassis heaves (the wheels' sinks by u) and pitches (dphi), each caster's sink
    moving by u + a_k dphi; the weight is unchanged and the casters carry M:

        2 G_w u + sum_k G_k (u + a_k dphi) = 0,   sum_k a_k G_k (u + a_k dphi) = M,

    G_w = 1/s' of a wheel, G_k of caster k (``_stiffnesses``). The first gives
    u = -dphi S_1 / (2 G_w + S_0) (S_j = sum_k a_k^j G_k), the second dphi (S_2 - S_1^2 /
    (2 G_w + S_0)) = M, and the wheels' 2 G_w u = -M / x_e with

        x_e = (S_2 (2 G_w + S_0) - S_1^2) / (2 G_w S_1).

    One caster: x_e = a_1 (the moments alone: the built-in one-caster twin's); two casters
    alike fore and aft: S_1 = 0, the casters share the moment and the wheels carry none (0).
    Negative where the casters' stiffness lies behind the axle (S_1 < 0: a caster behind the
    axle takes load as the robot brakes); 0 for a planar chassis."""
    if robot.chassis_joint == "planar" or not robot.casters:
        return 0.0
    first, _, sums = _stiffness_moments(robot, constraint)
    if abs(sums[1]) <= CENTRE_LINE_TOLERANCE * sums[0] * robot.half_track_m:
        return 0.0
    wheel = 2.0 / first
    return (sums[2] * (wheel + sums[0]) - sums[1] ** 2) / (wheel * sums[1])


def pitch_compliance_rad_per_N_m(robot: Robot, constraint: SoftConstraint) -> float:
    """How far a free robot's chassis on two or more casters pitches (nose down) per moment
    about its axle, rad/(N m) (``ReferenceOptions.caster_pitch_compliance_rad_per_N_m``):
    ``pitch_arm_m``'s balance gives dphi (S_2 - S_1^2 / (2 G_w + S_0)) = M. 0 for a planar
    chassis and on one caster, whose pitch the attitude takes from the caster's own sink
    (``ddxval.reference.attitude``)."""
    if robot.chassis_joint == "planar" or len(robot.casters) < 2:
        return 0.0
    first, _, sums = _stiffness_moments(robot, constraint)
    return 1.0 / (sums[2] - sums[1] ** 2 / (2.0 / first + sums[0]))


def cm_ahead_m(robot: Robot, constraint: SoftConstraint) -> float:
    """How far ahead of the axle a free robot's centre of mass (x_cm, z_cm in its frame) stands
    on the chassis at rest, pitched by phi: x_cm cos(phi) + z_cm sin(phi) (``_ahead``), the
    lever of its lateral inertia about the wheels' contact line in a turn (the reference's
    ``cm_ahead_of_axle_m``, which the robot file's x_cm sets level); x_cm for a planar
    chassis, which cannot pitch."""
    x = float(robot.centre_of_mass_m[0])
    if robot.chassis_joint == "planar":
        return x
    return _ahead(robot.centre_of_mass_m, robot_rest(robot, constraint).pitch_rad)


def ball_rolling_radius_m(robot: Robot, constraint: SoftConstraint) -> float:
    """A robot's one caster's rolling radius at rest where it is a ball, r_b - s_b/2 (MuJoCo's
    contact point half-way into its sink, ``ball_casters``), else 0 (no caster, a support, or
    several casters: the reference's attitude loads one)."""
    if len(robot.casters) != 1 or robot.casters[0].kind != "ball":
        return 0.0
    sink = robot_rest(robot, constraint).caster_sinks_m[0]
    return robot.casters[0].radius_m - 0.5 * sink


def pitched(robot: Robot, pitch_rad: float) -> Robot:
    """``robot`` with its chassis turned nose down by ``pitch_rad`` about the axle: the
    chassis' centre of mass, its inertia (R I R^T, R the turn about the axle) and its casters'
    centres turn with it, the wheels on the axle do not."""
    c, s = math.cos(pitch_rad), math.sin(pitch_rad)
    turn = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # a point (x, z) to
    inertia = turn @ np.array(robot.chassis_inertia_kg_m2) @ turn.T  # (x c + z s, z c - x s)
    return replace(
        robot,
        chassis_centre_of_mass_m=tuple(float(v) for v in turn @ robot.chassis_centre_of_mass_m),
        chassis_inertia_kg_m2=tuple(tuple(float(v) for v in row) for row in inertia),
        casters=tuple(replace(caster, position_m=tuple(float(v) for v in
                                                       turn @ caster.position_m))
                      for caster in robot.casters),
    )  # fmt: skip


def yaw_inertia_at_rest_kg_m2(robot: Robot, constraint: SoftConstraint) -> float:
    """A free robot's yaw inertia Iz on its chassis at rest, pitched by phi (``pitched``):
    about the vertical through its centre of mass, which the pitch moves ahead by z_cm
    sin(phi) (``cm_ahead_m``), so that the wheels' masses at (0, +-l) and the chassis' own
    stand at other distances from it (the reference's ``yaw_inertia_kg_m2``; the robot
    file's Iz is the level robot's); the level Iz for a planar chassis."""
    if robot.chassis_joint == "planar":
        return robot.yaw_inertia_kg_m2
    return pitched(robot, robot_rest(robot, constraint).pitch_rad).yaw_inertia_kg_m2


def ball_casters(robot: Robot, constraint: SoftConstraint) -> tuple[tuple[float, ...],
                                                                    tuple[float, ...]]:  # fmt: skip
    """Each ball caster as it rolls in the twin (``ReferenceOptions.caster_rolling_masses_kg``,
    ``caster_centres_ahead_m``; ``ddxval.reference.casters`` derives the rolling mass): MuJoCo
    places its contact point half-way into its sink s_b, so the ball rolls on r_b - s_b / 2
    and its rolling mass is I_b / (r_b - s_b / 2)^2; its centre (x, z) stands
    x cos(phi) + z sin(phi) ahead of the axle on the chassis pitched by phi at rest
    (``_ahead``). Both at rest; () for a robot without ball casters."""
    if not any(c.kind == "ball" for c in robot.casters):
        return (), ()
    rest = robot_rest(robot, constraint)
    balls = [(c, sink) for c, sink in zip(robot.casters, rest.caster_sinks_m, strict=True)
             if c.kind == "ball"]  # fmt: skip
    masses = tuple(c.inertia_kg_m2 / (c.radius_m - 0.5 * sink) ** 2 for c, sink in balls)
    return masses, tuple(_ahead(c.position_m, rest.pitch_rad) for c, _ in balls)


@dataclass(frozen=True)
class Attitude:
    """How a free robot's pitch and roll move its inertial centre (``ddxval.reference.attitude``;
    ``ReferenceOptions.cm_height_m`` and the caster's fields).

    Attributes:
        cm_height_m: L, the inertial centre's height above the axle on the chassis at rest.
        caster_arm_m: a_c = ds_c/dphi of one caster (0: not one caster, no pitch).
        caster_sink_slope_m_per_N, caster_sink_curve_m_per_N2: its sink's slope and half
            curvature in its load at rest.
    """

    cm_height_m: float
    caster_arm_m: float = 0.0
    caster_sink_slope_m_per_N: float = 0.0
    caster_sink_curve_m_per_N2: float = 0.0


def attitude(robot: Robot, constraint: SoftConstraint) -> Attitude:
    """A free robot's attitude geometry (``Attitude``). The inertial centre (x_i, z_i) in its
    frame (``inertial_centre_m``), L = z_i cos(phi) - x_i sin(phi) on the chassis pitched by phi
    at rest. On one caster (centre (x_c, z_c)): a_c = x_c cos(phi) + z_c sin(phi), and its sink
    s(N) the inverse of its rest force f(s) (``rest_force_N``), s' = 1 / f', s''/2 = -f'' /
    (2 f'^3) at its rest sink (central differences, step LOAD_STEP s)."""
    rest = robot_rest(robot, constraint)
    phi = rest.pitch_rad
    x, _, z = inertial_centre_m(robot, constraint)
    height = float(z * math.cos(phi) - x * math.sin(phi))
    if len(robot.casters) != 1:
        return Attitude(height)
    (caster,) = robot.casters
    sink, a = rest.caster_sinks_m[0], rest.caster_normal_weights_1_kg[0]
    step = LOAD_STEP * sink
    below, at, above = (rest_force_N(constraint, sink + k * step, a) for k in (-1, 0, 1))
    slope = (above - below) / (2.0 * step)
    curve = (above - 2.0 * at + below) / step**2
    arm = caster.position_m[0] * math.cos(phi) + caster.position_m[2] * math.sin(phi)
    return Attitude(height, float(arm), 1.0 / slope, -curve / (2.0 * slope**3))


def settled_start_m(robot: Robot, constraint: SoftConstraint) -> float:
    """How far ahead of the reference's start the settled twin of a free robot stands, m:
    settling, the chassis pitches by phi about its axle, and the wheels, held by their motors,
    turn with it and roll it forward by (r - s_w / 2) phi (``ddxval.mjcf.support
    .settled_start_m`` for the built-in twin); 0 for a planar chassis."""
    if robot.chassis_joint == "planar":
        return 0.0
    rest = robot_rest(robot, constraint)
    return (robot.wheel.radius_m - 0.5 * rest.wheel_sink_m) * rest.pitch_rad


def _check_symmetric(robot: Robot) -> None:
    """The centre of mass and every caster on the centre line (the two wheels share a load)."""
    limit = CENTRE_LINE_TOLERANCE * robot.half_track_m
    if abs(robot.centre_of_mass_m[1]) > limit:
        raise ParameterError("centre of mass", list(robot.centre_of_mass_m), "on the robot's "
                             "centre line (y = 0): the reference's wheels share one load",
                             robot.name)  # fmt: skip
    for index, caster in enumerate(robot.casters):
        if abs(caster.position_m[1]) > limit:
            raise ParameterError(f"casters[{index}].position_m", list(caster.position_m),
                                 "on the robot's centre line (y = 0): the reference's wheels "
                                 "share one load", robot.name)  # fmt: skip
