"""What a free robot's pitch and roll rates do in MuJoCo, beside what the reference's
``attitude rates`` step does with them: MuJoCo's own run with each mechanism cancelled, one at a
time and all at once.

A free chassis pitches and rolls a little as it accelerates and turns. Four effects of its
pitch and roll rates are the budget's ``attitude rates`` step (``reference/attitude_rates.py``);
each is measured here in MuJoCo itself, by running the twin twice, as it is and with what
cancels the mechanism applied to it, both Richardson-extrapolated over dt and dt/2 (first order,
from ``bench_robot``'s 10 s ramped turn), and printing what the mechanism moves the robot by at
the end, along and across its heading. A mechanism is cancelled by giving the twin what it
takes: the rate (over one step) of the momentum it holds, so that the floor's forces need not
supply it, and the force it costs where it is not a momentum's:

- **tilted spin momentum**: rolled by psi, each wheel's spin axis leans, so its spin momentum
  I_s w has a part I_s w psi about the vertical. The robot's yaw momentum is what the floor's
  forces give it, so the chassis turns that much less; its momentum is
  sum_j L_z,j - I_d,j Omega_z about the vertical (L_z,j wheel j's angular momentum, I_d,j its
  transverse inertia, Omega_z the chassis' yaw rate), a torque on the chassis.
- **centre of mass' own motion**: the chassis' centre of mass, q from its joint's origin, moves
  over the yawing frame at (Omega - Omega_z z) x q as the chassis pitches and rolls; its
  momentum m (Omega - Omega_z z) x q, horizontal, a force at the chassis' centre of mass.
- **sideways rolling**: each contact point lies about r below its wheel's centre (a sphere's,
  a cylinder's two), so as the chassis rolls at psi-dot about its forward axis the wheels roll
  sideways on the floor and the axle moves across at -r psi-dot; the whole robot's momentum
  M r (Omega_x x z), Omega_x the chassis' rate about its horizontal forward axis, a force at
  the robot's centre of mass, and the axle's own move, -r psi across, taken back from the run's
  positions (giving the momentum spares the floor's forces, the wheels still roll the axle
  across).
- **wheel joints' rate**: a wheel rolls on the floor at its angular velocity about its axle's
  horizontal direction, w = Omega_p + (its hinge's rate) cos psi (Omega_p the chassis' rate
  about that direction, its pitch rate), and that rolling rate is the reference's wheel spin;
  MuJoCo's damping, armature and actuator act on the hinge's rate, w - Omega_p: cancelled by
  the joint torques -c Omega_p and -a dOmega_p/dt (c and a the joint's damping and armature
  with the actuator's, the importer's) and by the command the actuator needs to feel w: a DC
  motor's voltage less its back-EMF k G Omega_p, a velocity servo's speed less G Omega_p. The
  yaw rate's part Omega_z sin psi along the rolled axle turns the wheel about its axle without
  rolling it, so it is no part of that spin.

Printed beside them: the budget's residual (``budget = "check"`` or ``"report"``) and the
``attitude rates`` step's move of the reference, along and across the MuJoCo run's final
heading, and what the reference's step leaves of MuJoCo's four at once. ``--commands`` runs
other steady commands than ``bench_robot``'s (equal ones: a straight run); ``--series`` prints
what the budget leaves at ten times along the run (its position along and across the heading,
its forward speed and yaw rate: where it grows, and in which motion).

    python benchmarks/study_robot_heading.py [--robot geared_spheres] [--commands LEFT RIGHT]
                                             [--series]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable

import mujoco
import numpy as np
from bench_robot import COMMANDS, RAMP_S, robot_scenario, suite_item

from ddxval.compare.cli import process_settings
from ddxval.compare.pipeline.results import ScenarioResult
from ddxval.compare.simulators import TWIN
from ddxval.mjcf.parts import TwinParts
from ddxval.mjcf.simulate import prepare_robot
from ddxval.robot_file import Actuator
from ddxval.scenario import Scenario


@dataclasses.dataclass(frozen=True)
class Taken:
    """What a mechanism takes at one instant: momenta, whose rates the twin is given (on the
    chassis, linear and angular in world axes as MuJoCo orders ``xfrc_applied``, at its centre
    of mass; on each wheel's joint), wheel joint torques given as they are, what is added to
    each actuator's command (in ``ctrl``'s order), and the drift: a horizontal velocity (world
    x, y) that the mechanism's kinematics gives the chassis, taken back from its positions."""

    chassis_momentum: np.ndarray
    wheel_momentum: np.ndarray
    wheel_torque: np.ndarray
    command: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))
    drift: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(2))


Mechanism = Callable[[mujoco.MjModel, mujoco.MjData, TwinParts], Taken]


def _on_chassis(momentum: np.ndarray) -> Taken:
    """A momentum of the chassis alone."""
    return Taken(momentum, np.zeros(2), np.zeros(2))


def tilted_spin_momentum(model: mujoco.MjModel, data: mujoco.MjData, parts: TwinParts) -> Taken:
    """The wheels' angular momentum about the vertical beyond their transverse inertia's at the
    chassis' yaw rate (module docstring)."""
    yaw_rate = data.cvel[parts.chassis_body][2]
    extra = 0.0
    for body in model.dof_bodyid[list(parts.wheel_dofs)]:
        frame = data.ximat[body].reshape(3, 3)
        inertia = frame @ np.diag(model.body_inertia[body]) @ frame.T
        transverse = min(model.body_inertia[body])
        extra += (inertia @ data.cvel[body][:3])[2] - transverse * yaw_rate
    out = np.zeros(6)
    out[5] = extra
    return _on_chassis(out)


def _tilt_rate(data: mujoco.MjData, body: int) -> np.ndarray:
    """The chassis' angular velocity less its yaw rate, world axes."""
    velocity = data.cvel[body][:3].copy()
    velocity[2] = 0.0
    return velocity


def centre_of_mass_motion(model: mujoco.MjModel, data: mujoco.MjData,
                          parts: TwinParts) -> Taken:  # fmt: skip
    """The chassis' momentum in its centre of mass' motion over the yawing frame (module
    docstring), horizontal."""
    chassis = parts.chassis_body
    momentum = model.body_mass[chassis] * np.cross(_tilt_rate(data, chassis),
                                                   data.xipos[chassis] - data.xpos[chassis])
    out = np.zeros(6)
    out[:2] = momentum[:2]
    return _on_chassis(out)


def sideways_rolling(radius_m: float) -> Mechanism:
    """The robot's momentum in its wheels (of radius ``radius_m``) rolling sideways with the
    chassis' roll (module docstring), at the robot's centre of mass (a torque moves it from the
    chassis'), and the axle's sideways velocity itself, the drift."""

    def taken(model: mujoco.MjModel, data: mujoco.MjData, parts: TwinParts) -> Taken:
        chassis = parts.chassis_body
        forward = data.xmat[chassis].reshape(3, 3)[:, 0].copy()
        forward[2] = 0.0
        forward /= np.linalg.norm(forward)
        roll = (_tilt_rate(data, chassis) @ forward) * forward
        sideways = radius_m * np.cross(roll, [0.0, 0.0, 1.0])  # the axle's velocity, -r psi-dot
        momentum = model.body_subtreemass[chassis] * sideways
        out = np.zeros(6)
        out[:3] = momentum
        out[3:] = np.cross(data.subtree_com[chassis] - data.xipos[chassis], momentum)
        return dataclasses.replace(_on_chassis(out), drift=sideways[:2])

    return taken


def _pitch_rate(data: mujoco.MjData, parts: TwinParts, joint: int) -> float:
    """The chassis' rate about the horizontal direction of ``joint``'s axis, rad/s."""
    horizontal = data.xaxis[joint].copy()
    horizontal[2] = 0.0
    return float(data.cvel[parts.chassis_body][:3] @ horizontal / np.linalg.norm(horizontal))


def wheel_joint_rate(actuator: Actuator) -> Mechanism:
    """The wheel joints' damping, armature and ``actuator`` on the chassis' pitch rate about
    each wheel's axle (module docstring): the armature's momentum -a Omega_p, the damping's
    torque -c Omega_p and the actuator's command less its response to G Omega_p."""
    if actuator.kind == "dcmotor":
        per_rate = actuator.motor_constant_Nm_per_A * actuator.gear  # V per rad/s
    elif actuator.kind == "velocity":
        per_rate = actuator.damping_gain_Nm_s_per_rad * actuator.gear / actuator.gain
    else:
        per_rate = 0.0

    def taken(model: mujoco.MjModel, data: mujoco.MjData, parts: TwinParts) -> Taken:
        joints = model.dof_jntid[list(parts.wheel_dofs)]
        rates = {int(joint): _pitch_rate(data, parts, joint) for joint in joints}
        pitch = np.array([rates[int(joint)] for joint in joints])
        command = -per_rate * np.array([rates[int(joint)] for joint in model.actuator_trnid[:, 0]])
        return Taken(np.zeros(6), -actuator.armature_kg_m2 * pitch,
                     -actuator.damping_Nm_s_per_rad * pitch, command)  # fmt: skip

    return taken


def mechanisms_of(scenario: Scenario) -> dict[str, Mechanism]:
    """The module docstring's mechanisms on the scenario's robot, by name."""
    robot = scenario.robot.robot  # type: ignore[union-attr]
    return {
        "tilted spin momentum": tilted_spin_momentum,
        "centre of mass' own motion": centre_of_mass_motion,
        "sideways rolling": sideways_rolling(robot.wheel.radius_m),
        "wheel joints' rate": wheel_joint_rate(robot.actuator),
    }


def run_path(scenario: Scenario, commands: tuple[float, float], dt_s: float,
             cancelled: tuple[Mechanism, ...]) -> np.ndarray:  # fmt: skip
    """The chassis' (x, y, heading, forward speed, yaw rate) at the scenario's sample times,
    shape (n, 5), at time step ``dt_s``, its commands ramped over ``RAMP_S``, with the
    ``cancelled`` mechanisms given what they take."""
    options = dataclasses.replace(scenario.options[TWIN], timestep_s=dt_s)  # type: ignore[type-var]
    model, state, parts = prepare_robot(scenario.robot, options)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    chassis, dofs = parts.chassis_body, list(parts.wheel_dofs)
    samples = {int(step): k for k, step in enumerate(scenario.sample_steps(dt_s, "timestep_s"))}
    path = np.empty((len(samples), 5))
    last = max(samples)
    previous: list[Taken] | None = None
    drifted = np.zeros(2)  # how far the cancelled mechanisms' drifts moved the chassis, m
    for step in range(last + 1):
        if step in samples:
            mujoco.mj_forward(model, data)  # the frame's pose and velocity at this state
            path[samples[step]] = _pose(model, data, chassis)
            path[samples[step], :2] -= drifted
        if step == last:
            break
        share = min(data.time / RAMP_S, 1.0)
        data.ctrl[:] = (commands[0] * share, commands[1] * share)
        if cancelled:
            mujoco.mj_forward(model, data)
            now = [mechanism(model, data, parts) for mechanism in cancelled]
            data.xfrc_applied[chassis] = 0.0
            data.qfrc_applied[dofs] = 0.0
            for taken, before in zip(now, previous or now, strict=True):
                data.ctrl[:] += taken.command
                drifted += taken.drift * dt_s
                data.xfrc_applied[chassis] += (taken.chassis_momentum
                                               - before.chassis_momentum) / dt_s  # fmt: skip
                data.qfrc_applied[dofs] += ((taken.wheel_momentum - before.wheel_momentum)
                                            / dt_s + taken.wheel_torque)  # fmt: skip
            previous = now
        mujoco.mj_step(model, data)
    return path


def _pose(model: mujoco.MjModel, data: mujoco.MjData, chassis: int) -> np.ndarray:
    """(x, y, heading, forward speed, yaw rate) of the chassis' frame now."""
    frame = data.xmat[chassis].reshape(3, 3)
    heading = math.atan2(frame[1, 0], frame[0, 0])
    velocity = np.empty(6)  # (angular, linear) at the frame's origin, world axes
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, chassis, velocity, 0)
    forward = velocity[3] * math.cos(heading) + velocity[4] * math.sin(heading)
    return np.array([*data.xpos[chassis][:2], heading, forward, velocity[2]])


def limit_path(scenario: Scenario, commands: tuple[float, float],
               cancelled: tuple[Mechanism, ...] = ()) -> np.ndarray:  # fmt: skip
    """``run_path`` extrapolated to dt -> 0 over dt and dt/2 (first order)."""
    dt = scenario.options[TWIN].timestep_s  # type: ignore[attr-defined]
    fine = run_path(scenario, commands, dt / 2, cancelled)
    return 2.0 * fine - run_path(scenario, commands, dt, cancelled)


def limit_pose(scenario: Scenario, commands: tuple[float, float],
               cancelled: tuple[Mechanism, ...] = ()) -> np.ndarray:  # fmt: skip
    """(x, y, heading) at the scenario's end of ``limit_path``."""
    return limit_path(scenario, commands, cancelled)[-1, :3]


def along_across(shift: np.ndarray, heading_rad: float) -> tuple[float, float]:
    """A shift's parts along and across the heading, m."""
    return (shift[0] * math.cos(heading_rad) + shift[1] * math.sin(heading_rad),
            -shift[0] * math.sin(heading_rad) + shift[1] * math.cos(heading_rad))  # fmt: skip


def print_shifts(scenario: Scenario, commands: tuple[float, float],
                 plain: np.ndarray) -> np.ndarray:  # fmt: skip
    """Print what each mechanism, and all at once, moves MuJoCo's run (its ``plain`` path) by at
    the end; the path with all of them cancelled."""
    mechanisms = mechanisms_of(scenario)
    runs = {name: (mechanism,) for name, mechanism in mechanisms.items()}
    runs["all of them"] = tuple(mechanisms.values())
    paths = {name: limit_path(scenario, commands, cancelled) for name, cancelled in runs.items()}
    for name, path in paths.items():
        shift = plain[-1] - path[-1]
        along, across = along_across(shift[:2], plain[-1, 2])
        print(f"   {name}: moves MuJoCo's run {along * 1e6:+.3f} um along, {across * 1e6:+.3f} um "
              f"across, its heading {shift[2] * 1e6:+.3f} urad")
    return paths["all of them"]


def print_series(item: ScenarioResult, rows: int = 10) -> None:
    """Print, at ``rows`` times along the run, what the budget leaves (the MuJoCo run's limit
    less the aligned reference): its position along and across MuJoCo's heading, its forward
    speed, its yaw rate."""
    twin = item.runs[TWIN].convergence.converged  # type: ignore[union-attr]
    aligned = item.budget.aligned  # type: ignore[union-attr]
    print("   what the budget leaves along the run:")
    for k in np.linspace(0, len(twin.t) - 1, rows + 1).round().astype(int)[1:]:
        gap = np.array([twin.x[k] - aligned.x[k], twin.y[k] - aligned.y[k]])
        along, across = along_across(gap, twin.theta[k])
        speed = twin.v[k] - aligned.v[k]
        yaw_rate = twin.theta_dot[k] - aligned.theta_dot[k]
        print(f"   t {twin.t[k]:5.2f} s: {along * 1e6:+7.3f} um along, {across * 1e6:+7.3f} um "
              f"across, speed {speed * 1e9:+8.2f} nm/s, yaw rate {yaw_rate * 1e9:+8.2f} nrad/s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(COMMANDS), default="geared_spheres")
    parser.add_argument("--commands", type=float, nargs=2, metavar=("LEFT", "RIGHT"),
                        help="the steady commands, in the actuators' unit (default: "
                             "bench_robot's)")
    parser.add_argument("--series", action="store_true",
                        help="also what the budget and all the mechanisms leave along the run")
    args = parser.parse_args()
    process_settings()
    commands = COMMANDS[args.robot] if args.commands is None else tuple(args.commands)
    scenario, _ = robot_scenario(args.robot, commands=commands)
    item = suite_item(scenario)
    budget = item.budget
    print(f"== {args.robot}: {scenario.duration_s:g} s run, commands {commands[0]:g} and "
          f"{commands[1]:g}, budget {scenario.budget}")
    last = budget.steps[-1]
    print(f"   residual {budget.residual_m * 1e6:.3f} um (uncertainty "
          f"{budget.uncertainty_m * 1e6:.3g} um): {last.remaining_along_m * 1e6:+.3f} along, "
          f"{last.remaining_cross_m * 1e6:+.3f} um across")
    plain = limit_path(scenario, commands)
    cancelled = print_shifts(scenario, commands, plain)
    along, across = along_across(plain[-1, :2] - cancelled[-1, :2], plain[-1, 2])
    steps = {step.name: step for step in budget.steps}
    if "attitude rates" in steps:
        step_along, step_across = along_across(np.array(steps["attitude rates"].modelled_shift_m),
                                               plain[-1, 2])  # fmt: skip
        print(f"   the reference's attitude rates step moves it {step_along * 1e6:+.3f} um along, "
              f"{step_across * 1e6:+.3f} um across: it leaves {(along - step_along) * 1e6:+.3f} "
              f"um along, {(across - step_across) * 1e6:+.3f} um across of MuJoCo's four")
    else:
        print("   the budget has no attitude rates step")
    if args.series:
        print_series(item)


if __name__ == "__main__":
    main()
