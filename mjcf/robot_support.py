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
(``ddxval.soft_contact.rest_force_N``), and the chassis settles where the contacts carry the
weight and, on a free chassis, its moment about the axle: 2 n f_w(s_w) + sum_k f_k(s_k) = m g
(n the wheel's contact points, ``CONTACT_POINTS``),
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
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from ddxval.errors import ParameterError
from ddxval.robot_file import Robot
from ddxval.soft_contact import SoftConstraint, WheelSupport, rest_force_N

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
    """

    wheel_load_N: float
    wheel_inverse_inertia_1_kg: float
    caster_loads_N: tuple[float, ...]
    pitch_rad: float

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


def robot_rest(robot: Robot, constraint: SoftConstraint) -> RobotRest:
    """The robot's rest on the floor in its twin (module docstring)."""
    _check_symmetric(robot)
    wheel_a, _, caster_a = inverse_weights(robot)
    weight = robot.mass_kg * robot.gravity_m_s2
    r = robot.wheel.radius_m
    casters = robot.casters
    if robot.chassis_joint == "planar" and not casters:
        return RobotRest(weight / 2.0, wheel_a, (), 0.0)
    if robot.chassis_joint == "free" and not casters:
        raise ParameterError("casters", [], "at least one: a free chassis on its wheels alone "
                             "tips over", robot.name)  # fmt: skip

    points = CONTACT_POINTS[robot.wheel.shape]

    def loads(height: float, pitch: float) -> tuple[float, list[float]]:
        wheel = points * rest_force_N(constraint, r - height, wheel_a)
        others = [rest_force_N(constraint, c.radius_m - height - c.position_m[2] * math.cos(pitch)
                               + c.position_m[0] * math.sin(pitch), a)
                  for c, a in zip(casters, caster_a, strict=True)]  # fmt: skip
        return wheel, others

    def height_at(pitch: float) -> float:  # the vertical balance at this pitch
        def excess(height: float) -> float:
            wheel, others = loads(height, pitch)
            return 2.0 * wheel + sum(others) - weight
        return brentq(excess, 0.5 * r, 1.5 * r + max((abs(c.position_m[2]) + c.radius_m
                                                     for c in casters), default=0.0),
                      xtol=1e-16, rtol=1e-15)  # fmt: skip

    def ahead(point: tuple[float, float, float] | np.ndarray, pitch: float) -> float:
        """How far ahead of the axle a point of the chassis lies, pitched by ``pitch``."""
        return float(point[0] * math.cos(pitch) + point[2] * math.sin(pitch))

    def moment(pitch: float) -> float:  # about the axle: the casters' against the weight's
        _, others = loads(height_at(pitch), pitch)
        arms = [ahead((c.position_m[0], 0.0, c.position_m[2] - c.radius_m), pitch)
                for c in casters]  # their contact points, below their centres  # fmt: skip
        return sum(arm * f for arm, f in zip(arms, others, strict=True)) - (
            weight * ahead(robot.centre_of_mass_m, pitch))  # fmt: skip

    pitch = 0.0 if robot.chassis_joint == "planar" else brentq(
        moment, -MAX_PITCH_RAD, MAX_PITCH_RAD, xtol=1e-16, rtol=1e-15)  # fmt: skip
    wheel, others = loads(height_at(pitch), pitch)
    return RobotRest(wheel, wheel_a, tuple(others), pitch)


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
