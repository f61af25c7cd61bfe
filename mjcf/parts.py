"""Where the twin's trajectory is read from in a compiled model: its parts by index.

The built-in twin names its parts (``robot.xml``: joints ``wheel_left``, sensors
``force_left``...); a user's own MJCF names them as it likes, or not at all, and the importer
finds them by structure (``ddxval.mjcf.importer.DriveParts``). ``TwinParts`` holds what the
readout needs either way: the chassis body and joints, each wheel's joint, actuator and contact
sensors, and the robot's frame on the chassis (where the axle midpoint and the robot's forward
axis are, and its centre of mass).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ddxval.robot_file import Robot

Vector = tuple[float, float, float]
SENSOR_PREFIX = "ddxval_"
"""The names of the contact sensors the twin adds to a user's model (``sensor_names``)."""
WHEELS = ("left", "right")


@dataclass(frozen=True)
class TwinParts:
    """The parts of a compiled twin the readout reads, left wheel first.

    Attributes:
        chassis_body: the chassis body.
        free_joint: its free joint, or -1 (then ``planar_joints``).
        planar_joints: its slides along x, y, z and its yaw hinge (the built-in twin's, by
            name), or () (a user's planar chassis is read through its kinematics).
        wheel_dofs: each wheel hinge's dof.
        wheel_senses: +1 where the hinge turns forward with a positive speed, -1 mirrored.
        current_addresses: each dcmotor's current in ``act``, or -1 (no current).
        current_senses: the sign that turns each actuator's current into the wheel's forward
            sense (its command's direction).
        force_sensors, dist_sensors: each wheel's contact sensors' addresses in sensordata.
        axle_in_chassis_m: the axle midpoint in the chassis body's frame.
        forward_in_chassis: the robot's forward axis in the chassis body's frame (unit).
        centre_of_mass_m: the whole robot's centre of mass in the robot's frame (x forward,
            y left, z up from the axle midpoint).
        builtin: whether these are the built-in twin's named parts (read as before: its chassis
            frame is the robot's).
    """

    chassis_body: int
    free_joint: int
    planar_joints: tuple[int, ...]
    wheel_dofs: tuple[int, int]
    wheel_senses: tuple[int, int]
    current_addresses: tuple[int, int]
    current_senses: tuple[int, int]
    force_sensors: tuple[int, int]
    dist_sensors: tuple[int, int]
    axle_in_chassis_m: Vector
    forward_in_chassis: Vector
    centre_of_mass_m: Vector
    builtin: bool = False


def sensor_names(side: str) -> tuple[str, str]:
    """The names of one wheel's two contact sensors in a user's model (force, distance)."""
    return f"{SENSOR_PREFIX}force_{side}", f"{SENSOR_PREFIX}dist_{side}"


def builtin_parts(model: mujoco.MjModel) -> TwinParts:
    """The built-in twin's parts, by their names in ``robot.xml``."""
    free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "free")
    planar = () if free >= 0 else tuple(model.joint(n).id for n in ("x", "y", "z", "yaw"))

    def pair(read: object) -> tuple[int, int]:
        left, right = (int(read(side)) for side in WHEELS)  # type: ignore[operator]
        return left, right

    return TwinParts(
        chassis_body=model.body("chassis").id,
        free_joint=free,
        planar_joints=planar,
        wheel_dofs=pair(lambda s: model.joint(f"wheel_{s}").dofadr[0]),
        wheel_senses=(1, 1),
        current_addresses=pair(lambda s: model.actuator(f"motor_{s}").actadr[0]),
        current_senses=(1, 1),
        force_sensors=pair(lambda s: model.sensor(f"force_{s}").adr[0]),
        dist_sensors=pair(lambda s: model.sensor(f"dist_{s}").adr[0]),
        axle_in_chassis_m=(0.0, 0.0, 0.0),
        forward_in_chassis=(1.0, 0.0, 0.0),
        centre_of_mass_m=(_builtin_cm_ahead_m(model), 0.0, 0.0),
        builtin=True,
    )


def _builtin_cm_ahead_m(model: mujoco.MjModel) -> float:
    """How far the built-in robot's centre of mass lies ahead of the axle midpoint, m."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    chassis = model.body("chassis").id
    offset = data.subtree_com[chassis] - data.xpos[chassis]
    return float(offset @ data.xmat[chassis].reshape(3, 3)[:, 0])


def robot_parts(model: mujoco.MjModel, robot: Robot, chassis_body: int, chassis_joints:
                tuple[int, ...], wheel_joints: tuple[int, int],
                actuators: tuple[int, int]) -> TwinParts:  # fmt: skip
    """A user's twin's parts (the importer's ``DriveParts`` in the model with the sensors
    ``sensor_names`` added), the robot's frame located on the chassis at the reference pose."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    frame = data.xmat[chassis_body].reshape(3, 3)
    centres = [data.xanchor[j] for j in wheel_joints]
    axle = frame.T @ (0.5 * (centres[0] + centres[1]) - data.xpos[chassis_body])
    lateral = (centres[0] - centres[1]) / np.linalg.norm(centres[0] - centres[1])
    up = -model.opt.gravity / np.linalg.norm(model.opt.gravity)
    forward = frame.T @ np.cross(lateral, up)
    is_free = model.jnt_type[chassis_joints[0]] == mujoco.mjtJoint.mjJNT_FREE
    sign = 1 if robot.actuator.gear > 0 else -1
    directions = (robot.left_direction, robot.right_direction)
    dc = robot.actuator.kind == "dcmotor"
    dofs = [int(model.jnt_dofadr[j]) for j in wheel_joints]
    currents = [int(model.actuator_actadr[a]) if dc else -1 for a in actuators]
    force = [int(model.sensor(sensor_names(s)[0]).adr[0]) for s in WHEELS]
    dist = [int(model.sensor(sensor_names(s)[1]).adr[0]) for s in WHEELS]
    ahead = forward / np.linalg.norm(forward)
    return TwinParts(
        chassis_body=chassis_body,
        free_joint=int(chassis_joints[0]) if is_free else -1,
        planar_joints=(),
        wheel_dofs=(dofs[0], dofs[1]),
        wheel_senses=(directions[0] * sign, directions[1] * sign),
        current_addresses=(currents[0], currents[1]),
        current_senses=directions,
        force_sensors=(force[0], force[1]),
        dist_sensors=(dist[0], dist[1]),
        axle_in_chassis_m=(float(axle[0]), float(axle[1]), float(axle[2])),
        forward_in_chassis=(float(ahead[0]), float(ahead[1]), float(ahead[2])),
        centre_of_mass_m=_vector(robot.centre_of_mass_m),
    )


def _vector(values: np.ndarray) -> Vector:
    return float(values[0]), float(values[1]), float(values[2])
