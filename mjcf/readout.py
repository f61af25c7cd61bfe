"""Turn recorded MuJoCo states and sensor rows into the common ``Trajectory``.

Both simulation paths (the step loop and the rollout batch) record, for every output sample,
the full physics state (``mjSTATE_FULLPHYSICS``: time, qpos, qvel, act) at that instant and the
contact sensors evaluated at that same state. This one function turns those rows into a
``Trajectory``, so both paths give identical numbers by construction.

Readout conventions (see ``ddxval.trajectory`` for the shared ones):
- x, y are the robot's centre of mass, as the shared convention says. It is the axle midpoint
  (the chassis frame origin) in the planar variant and in the free variant with two casters;
  with one caster it sits ``ddxval.mjcf.build.CM_OFFSET_M[1]`` ahead of the axle, along the heading.
  v is the forward speed, the same for every point on the chassis' longitudinal axis.
- theta is the yaw of the chassis (from the yaw hinge, or from the free joint's quaternion,
  unwrapped); theta_dot is the vertical component of the chassis angular velocity.
- w1, w2 are the wheel hinge speeds relative to the chassis; i1, i2 are the dcmotor current
  states (``act``), A.
- F1, F2, N1, N2 come from ``contact`` sensors with ``reduce="netforce"``: the net ground force
  on each wheel in the world frame, projected on the heading (forward) and on +z (normal load).
- slip is r*w - (v -/+ l*theta_dot) with the nominal r, the planar kinematics of the wheel
  centres (in the free variant the small tilt of the axle is neglected).
- extras: ``sink1_m``, ``sink2_m``, the deepest wheel-floor penetration; ``rolling_radius1_m``,
  ``rolling_radius2_m`` = r - sink/2, the radius at which the wheel rolls without slip (MuJoCo
  puts the contact point half-way through the penetration); ``lateral1_N``, ``lateral2_N``, the
  ground force on each wheel along the chassis' left (+y) axis; ``lateral_velocity_m_s``, the
  chassis' velocity along its left axis (side-slip); ``z_m``, the chassis height above its
  unloaded height r (negative: sunk into the floor); ``off_contact1``, ``off_contact2``, the
  share (0..1) of MuJoCo's steps from this sample to the next in which the wheel had no
  contact with the floor (a sliding wheel chatters on and off it).
- info ``cm_ahead_of_axle_m``: where x, y sit relative to the axle midpoint, for drawing.

A user's own robot (``ddxval.mjcf.parts.TwinParts`` found by the importer) is read the same way
in its own frame: x, y its whole centre of mass (the axle midpoint plus the centre of mass'
offset along the robot's forward and left axes), theta its forward axis' heading, v and the
lateral velocity the axle midpoint's, every pose and velocity from MuJoCo's kinematics of the
recorded state (its chassis' joints may be any free joint or slides and hinge); each wheel's
speed, current and forces in its forward sense (a mirrored wheel's negated).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from ddxval.mjcf.parts import TwinParts, builtin_parts
from ddxval.parameters import RobotParameters
from ddxval.trajectory import Trajectory

Array = NDArray[np.float64]
SIMULATOR = "mujoco"


def _wheel_series(
    parts: TwinParts,
    parameters: RobotParameters,
    qvel: Array,
    act: Array,
    sensors: Array,
    heading: Array,
    v: Array,
    theta_dot: Array,
) -> tuple[dict[str, Array], dict[str, Array]]:
    """Each wheel's speed, current, contact forces and slip (``Trajectory`` series), and its
    sink, rolling radius and lateral force (extras)."""
    left = np.stack([-heading[:, 1], heading[:, 0]], axis=1)
    r = parameters.wheel_radius_m
    half_axle = parameters.half_axle_m
    series: dict[str, Array] = {}
    extras: dict[str, Array] = {}
    for n, sign in enumerate((-1.0, 1.0), start=1):
        w = parts.wheel_senses[n - 1] * qvel[:, parts.wheel_dofs[n - 1]]
        force_adr = parts.force_sensors[n - 1]
        force = sensors[:, force_adr + 1 : force_adr + 4]  # after the "found" count
        sink = -sensors[:, parts.dist_sensors[n - 1]]
        current = parts.current_addresses[n - 1]
        series[f"w{n}"] = w
        series[f"i{n}"] = (parts.current_senses[n - 1] * act[:, current] if current >= 0
                           else np.full(len(w), np.nan))  # fmt: skip
        series[f"F{n}"] = np.sum(force[:, :2] * heading, axis=1)
        series[f"N{n}"] = force[:, 2]
        series[f"slip{n}"] = r * w - (v + sign * half_axle * theta_dot)
        extras[f"sink{n}_m"] = sink
        extras[f"rolling_radius{n}_m"] = r - 0.5 * sink
        extras[f"lateral{n}_N"] = np.sum(force[:, :2] * left, axis=1)
    return series, extras


def trajectory_from_rows(
    model: mujoco.MjModel,
    parameters: RobotParameters,
    scenario_name: str,
    t: Array,
    states: Array,
    sensors: Array,
    off_contact: Array,
    info: dict[str, float | int | str],
    parts: TwinParts | None = None,
) -> Trajectory:
    """A ``Trajectory`` from per-sample rows.

    Args:
        model: the compiled twin the rows come from.
        parameters: the robot parameters it was built from (r, l).
        scenario_name: recorded in the result.
        t: sample times, s, shape (n,).
        states: ``mjSTATE_FULLPHYSICS`` rows at those times, shape (n, nstate).
        sensors: ``sensordata`` evaluated at those states, shape (n, nsensordata).
        off_contact: per sample and wheel, the share of steps to the next sample without
            contact (``off_contact_shares``), shape (n, 2).
        info: facts about the run, copied into ``Trajectory.info``.
        parts: where the readout finds the robot's parts (the built-in twin's by default).
    """
    parts = builtin_parts(model) if parts is None else parts
    nq, nv = model.nq, model.nv
    qpos = states[:, 1 : 1 + nq]
    qvel = states[:, 1 + nq : 1 + nq + nv]
    act = states[:, 1 + nq + nv : 1 + nq + nv + model.na]

    motion = _chassis_motion(model, qpos, qvel) if parts.builtin else _robot_motion(
        model, parts, qpos, qvel)  # fmt: skip
    x, y, z, theta, xdot, ydot, theta_dot = motion
    heading = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    left = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    cm_ahead, cm_left = parts.centre_of_mass_m[:2]  # x, y: the centre of mass
    x, y = (x + cm_ahead * heading[:, 0] + cm_left * left[:, 0],
            y + cm_ahead * heading[:, 1] + cm_left * left[:, 1])  # fmt: skip
    v = xdot * heading[:, 0] + ydot * heading[:, 1]
    lateral_velocity = xdot * left[:, 0] + ydot * left[:, 1]

    series, extras = _wheel_series(parts, parameters, qvel, act, sensors, heading, v, theta_dot)
    for n in (1, 2):
        extras[f"off_contact{n}"] = off_contact[:, n - 1]
    extras["lateral_velocity_m_s"] = lateral_velocity
    extras["z_m"] = z - parameters.wheel_radius_m
    return Trajectory(
        simulator=SIMULATOR,
        scenario=scenario_name,
        t=t,
        x=x,
        y=y,
        theta=theta,
        v=v,
        theta_dot=theta_dot,
        extras=extras,
        info={**info, "cm_ahead_of_axle_m": cm_ahead},
        **series,
    )


def contact_counts(model: mujoco.MjModel, sensors: Array, parts: TwinParts | None = None) -> Array:
    """Contacts found between each wheel and the floor, from ``sensordata`` rows, shape (n, 2)."""
    parts = builtin_parts(model) if parts is None else parts
    return sensors[:, list(parts.force_sensors)]


def off_contact_shares(counts: Array, sample_steps: NDArray[np.int64]) -> Array:
    """Per sample, the share of steps to the next sample in which each wheel had no contact.

    Args:
        counts: ``contact_counts`` of every step's sensors (row j: the state at the start of
            step j, which decides the step's contacts), shape (n_steps, 2).
        sample_steps: the step index of each sample, increasing; the last sample's interval is
            the steps from it to the end of ``counts``.
    """
    off = (counts <= 0).astype(float)
    sums = np.add.reduceat(off, sample_steps, axis=0)
    lengths = np.diff(np.append(sample_steps, len(counts)))
    return sums / lengths[:, None]


def _robot_motion(
    model: mujoco.MjModel, parts: TwinParts, qpos: Array, qvel: Array
) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
    """A user's robot's axle midpoint x, y, z (m), heading theta (rad, unwrapped), its world
    xdot, ydot (m/s) and yaw rate (rad/s): on a free joint from its position, quaternion and
    velocities (the body's origin's world velocity, its angular velocity in its own axes), on
    slides and a hinge from MuJoCo's kinematics of each recorded state."""
    if parts.free_joint >= 0:
        return _free_motion(model, parts, qpos, qvel)
    data = mujoco.MjData(model)
    n = len(qpos)
    point, forward = np.empty((n, 3)), np.empty((n, 3))
    velocity, spin = np.empty((n, 3)), np.empty(n)
    jacp, jacr = np.empty((3, model.nv)), np.empty((3, model.nv))
    body = parts.chassis_body
    axle, ahead = np.array(parts.axle_in_chassis_m), np.array(parts.forward_in_chassis)
    for k in range(n):
        data.qpos[:] = qpos[k]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        frame = data.xmat[body].reshape(3, 3)
        point[k] = data.xpos[body] + frame @ axle
        forward[k] = frame @ ahead
        mujoco.mj_jac(model, data, jacp, jacr, point[k], body)
        velocity[k] = jacp @ qvel[k]
        spin[k] = (jacr @ qvel[k])[2]
    theta = np.unwrap(np.arctan2(forward[:, 1], forward[:, 0]))
    return point[:, 0], point[:, 1], point[:, 2], theta, velocity[:, 0], velocity[:, 1], spin


def _free_motion(
    model: mujoco.MjModel, parts: TwinParts, qpos: Array, qvel: Array
) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
    """``_robot_motion`` of a chassis on a free joint, every row at once."""
    a, b = model.jnt_qposadr[parts.free_joint], model.jnt_dofadr[parts.free_joint]
    w, x, y, z = (qpos[:, a + 3 + k] for k in range(4))
    frame = np.stack([  # the chassis' rotation matrix of each row, (n, 3, 3)
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], 1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], 1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], 1),
    ], axis=1)  # fmt: skip
    arm = frame @ np.array(parts.axle_in_chassis_m)
    point = qpos[:, a:a + 3] + arm
    spin = np.einsum("nij,nj->ni", frame, qvel[:, b + 3:b + 6])  # in world axes
    velocity = qvel[:, b:b + 3] + np.cross(spin, arm)
    forward = frame @ np.array(parts.forward_in_chassis)
    theta = np.unwrap(np.arctan2(forward[:, 1], forward[:, 0]))
    return point[:, 0], point[:, 1], point[:, 2], theta, velocity[:, 0], velocity[:, 1], spin[:, 2]


def _chassis_motion(
    model: mujoco.MjModel, qpos: Array, qvel: Array
) -> tuple[Array, Array, Array, Array, Array, Array, Array]:
    """Chassis origin x, y, z (m), yaw theta (rad), world xdot, ydot (m/s), yaw rate (rad/s)."""
    free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "free")
    if free < 0:
        q = {name: qpos[:, model.joint(name).qposadr[0]] for name in ("x", "y", "z", "yaw")}
        dq = {name: qvel[:, model.joint(name).dofadr[0]] for name in ("x", "y", "yaw")}
        z = model.body("chassis").pos[2] + q["z"]
        return q["x"], q["y"], z, q["yaw"], dq["x"], dq["y"], dq["yaw"]
    a = model.jnt_qposadr[free]
    b = model.jnt_dofadr[free]
    qw, qx, qy, qz = (qpos[:, a + 3 + k] for k in range(4))
    theta = np.unwrap(np.arctan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz)))
    # World z component of the body-frame angular velocity: third row of the rotation matrix.
    row_z = np.stack(
        [2.0 * (qx * qz - qw * qy), 2.0 * (qy * qz + qw * qx), 1.0 - 2.0 * (qx * qx + qy * qy)],
        axis=1,
    )
    theta_dot = np.sum(row_z * qvel[:, b + 3 : b + 6], axis=1)
    return qpos[:, a], qpos[:, a + 1], qpos[:, a + 2], theta, qvel[:, b], qvel[:, b + 1], theta_dot
