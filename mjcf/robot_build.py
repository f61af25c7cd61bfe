"""The twin of a robot file: an MJCF written from a ``ddxval.robot_file.Robot`` with MjSpec.

Everything in the robot's own frame (``ddxval.robot_file``): the floor a plane; the chassis a
body at the axle midpoint, r above the floor, on a free joint or on slides x, y, z and a yaw
hinge (``chassis_joint``), with the chassis' mass, centre of mass and full inertia; each wheel
a body at (0, +-l, 0) on a hinge about the axle (its axis mirrored where the robot's command
drives that wheel backward), with its mass and its spin and diameter inertias, the actuator's
reflected armature and damping on the joint, and one collision geom of the wheel's shape
(sphere, cylinder or capsule along the axle, ellipsoid of semi-axes r, w/2, r) carrying the
contact's condim, friction, solref and solimp at priority 1 (so they are the contact's); each
actuator MuJoCo's own (``dcmotor``, ``motor`` or a ``general`` velocity servo: gain g, bias
-kv v) with its gear, control and force ranges; a support caster a frictionless sphere of the
chassis (condim 1), a ball caster a sphere on a ball joint, with its mass and inertia, on a
condim-3 contact of its own friction and the wheels' solref and solimp; and the robot's MuJoCo
options. ``ddxval import-mjcf`` reads the written file back to the same robot.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from ddxval.mjcf.build import write_options
from ddxval.mjcf.explicit import explicit_xml
from ddxval.mjcf.options import MujocoOptions
from ddxval.robot_file import Robot

AXLE_TO_Y = (math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0)
"""The quaternion that turns a geom's z axis (a cylinder's or capsule's) onto the axle, y."""


def robot_spec(robot: Robot) -> mujoco.MjSpec:
    """The robot file's twin as an MjSpec (module docstring)."""
    spec = mujoco.MjSpec()
    spec.modelname = robot.name
    write_options(spec, MujocoOptions(**robot.mujoco))  # type: ignore[arg-type]
    spec.option.gravity = [0.0, 0.0, -robot.gravity_m_s2]
    spec.worldbody.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05])
    r = robot.wheel.radius_m
    chassis = spec.worldbody.add_body(name="chassis", pos=[0.0, 0.0, r])
    if robot.chassis_joint == "free":
        chassis.add_freejoint(name="free")
    else:
        for name, axis in (("x", (1, 0, 0)), ("y", (0, 1, 0)), ("z", (0, 0, 1))):
            chassis.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis))
        chassis.add_joint(name="yaw", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, 0.0, 1.0])
    _inertial(chassis, robot.chassis_mass_kg, robot.chassis_centre_of_mass_m,
              np.array(robot.chassis_inertia_kg_m2))
    sign = 1 if robot.actuator.gear > 0 else -1
    for side, y, direction in (("left", robot.half_track_m, robot.left_direction),
                               ("right", -robot.half_track_m, robot.right_direction)):
        _wheel(spec, chassis, robot, side, y, direction * sign)
    for index in range(len(robot.casters)):
        _caster(chassis, robot, index)
    return spec


def robot_xml(robot: Robot) -> str:
    """The MJCF text of a robot file's twin, every number written to read back exactly
    (``ddxval.mjcf.explicit``)."""
    return explicit_xml(robot_spec(robot))


def _inertial(body: mujoco.MjsBody, mass: float, centre: tuple[float, float, float],
              inertia: np.ndarray) -> None:  # fmt: skip
    """A body's explicit inertial: mass, centre, and the 3 x 3 inertia as its principal moments
    and axes (the axes' quaternion; identity where the matrix is diagonal)."""
    body.explicitinertial = True
    body.mass = mass
    body.ipos = list(centre)
    if np.count_nonzero(inertia - np.diag(np.diag(inertia))) == 0:
        body.inertia = list(np.diag(inertia))
        return
    moments, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    quaternion = np.empty(4)
    mujoco.mju_mat2Quat(quaternion, axes.flatten())
    body.inertia, body.iquat = list(moments), list(quaternion)


def _wheel(spec: mujoco.MjSpec, chassis: mujoco.MjsBody, robot: Robot, side: str, y: float,
           sense: int) -> None:  # fmt: skip
    """One wheel: body, hinge (``sense``: its axis +y or mirrored), geom and actuator."""
    w, a, contact = robot.wheel, robot.actuator, robot.contact
    body = chassis.add_body(name=f"wheel_{side}", pos=[0.0, y, 0.0])
    across, spin = w.diameter_inertia_kg_m2, w.spin_inertia_kg_m2
    _inertial(body, w.mass_kg, (0.0, 0.0, 0.0), np.diag([across, spin, across]))
    body.add_joint(name=f"wheel_{side}", type=mujoco.mjtJoint.mjJNT_HINGE,
                   axis=[0.0, float(sense), 0.0], damping=a.damping_Nm_s_per_rad,
                   armature=a.armature_kg_m2)  # fmt: skip
    geom = body.add_geom(name=f"wheel_{side}", mass=0.0, priority=1, condim=contact.condim,
                         friction=list(contact.friction), solref=list(contact.solref),
                         solimp=list(contact.solimp))  # fmt: skip
    r, half = w.radius_m, 0.5 * w.width_m
    if w.shape == "sphere":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_SPHERE, [r, 0.0, 0.0]
    elif w.shape == "ellipsoid":
        geom.type, geom.size = mujoco.mjtGeom.mjGEOM_ELLIPSOID, [r, half, r]
    else:
        kind = mujoco.mjtGeom.mjGEOM_CYLINDER if w.shape == "cylinder" else \
            mujoco.mjtGeom.mjGEOM_CAPSULE  # fmt: skip
        geom.type, geom.size, geom.quat = kind, [r, half, 0.0], list(AXLE_TO_Y)
    motor = spec.add_actuator(name=f"motor_{side}", target=f"wheel_{side}",
                              trntype=mujoco.mjtTrn.mjTRN_JOINT)  # fmt: skip
    if a.kind == "dcmotor":
        k = a.motor_constant_Nm_per_A
        motor.set_to_dcmotor(motorconst=[k, k], resistance=a.resistance_ohm,
                             inductance=[a.inductance_H, 0.0])  # fmt: skip
    elif a.kind == "motor":
        motor.set_to_motor()
        motor.gainprm = [a.gain] + [0.0] * (len(motor.gainprm) - 1)
    else:
        motor.set_to_velocity(kv=a.damping_gain_Nm_s_per_rad)
        motor.gainprm = [a.gain] + [0.0] * (len(motor.gainprm) - 1)
    motor.gear = [a.gear, 0.0, 0.0, 0.0, 0.0, 0.0]
    for name, bounds in (("ctrl", a.control_range), ("force", a.force_range)):
        if bounds is not None:
            setattr(motor, f"{name}limited", mujoco.mjtLimited.mjLIMITED_TRUE)
            setattr(motor, f"{name}range", list(bounds))


def _caster(chassis: mujoco.MjsBody, robot: Robot, index: int) -> None:
    """A support caster (a frictionless sphere of the chassis) or a ball on a ball joint."""
    c = robot.casters[index]
    if c.kind == "support":
        chassis.add_geom(name=f"caster{index + 1}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                         size=[c.radius_m, 0.0, 0.0], pos=list(c.position_m), mass=0.0,
                         condim=1, priority=1, friction=[0.0, 0.0, 0.0])  # fmt: skip
        return
    ball = chassis.add_body(name=f"caster{index + 1}", pos=list(c.position_m))
    _inertial(ball, c.mass_kg, (0.0, 0.0, 0.0), c.inertia_kg_m2 * np.eye(3))
    ball.add_joint(name=f"caster{index + 1}", type=mujoco.mjtJoint.mjJNT_BALL)
    contact = robot.contact
    ball.add_geom(name=f"caster{index + 1}", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                  size=[c.radius_m, 0.0, 0.0], mass=0.0, priority=1, condim=3,
                  friction=[c.friction_coefficient, *contact.friction[1:]],
                  solref=list(contact.solref), solimp=list(contact.solimp))  # fmt: skip
