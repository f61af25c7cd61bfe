"""What a free robot's reference leaves out of its heading: MuJoCo's own run with each mechanism
cancelled, one at a time and all at once, beside the budget's residual.

A free chassis pitches and rolls a little as it accelerates and turns. Four of the effects this
has are in MuJoCo but in no budget step; each is measured here by running the twin twice, as it
is and with what cancels the mechanism applied to it, both Richardson-extrapolated over dt and
dt/2 (first order, from ``bench_robot``'s 10 s ramped turn), and printing what the mechanism
moves the robot by at the end, along and across its heading. A mechanism is cancelled by giving
the twin what it takes: the rate (over one step) of the momentum it holds, so that the floor's
forces need not supply it, and the force it costs where it is not a momentum's:

- **tilted spin momentum**: rolled by psi, each wheel's spin axis leans, so its spin momentum
  I_s w has a part I_s w psi about the vertical. The robot's yaw momentum is what the floor's
  forces give it, so the chassis turns that much less; its momentum is
  sum_j L_z,j - I_d,j Omega_z about the vertical (L_z,j wheel j's angular momentum, I_d,j its
  transverse inertia, Omega_z the chassis' yaw rate), a torque on the chassis.
- **centre of mass' own motion**: the chassis' centre of mass, q from its joint's origin, moves
  over the yawing frame at (Omega - Omega_z z) x q as the chassis pitches and rolls (the
  reference moves it with the loads, ``reference/attitude.py``, without this rate); its
  momentum m (Omega - Omega_z z) x q, horizontal, a force at the chassis' centre of mass.
- **sideways rolling** (sphere wheels): a sphere touches the floor right below its centre, so
  as the chassis rolls at psi-dot about its forward axis the wheels roll sideways on the floor
  and the axle moves across at -rho psi-dot (rho the wheel's radius; the reference's axle moves
  only as its wheels creep); the whole robot's momentum M rho (Omega_x x z), Omega_x the
  chassis' rate about its horizontal forward axis, a force at the robot's centre of mass.
- **wheel joints' rate**: each wheel's hinge turns at its spin less the chassis' rate about the
  axle (its pitch rate and its yaw rate's part Omega_z psi along the rolled axle), and the
  joint's damping c and armature a act on that rate, where the reference's act on the wheel's
  spin: cancelled by the joint torques -c Omega_a and -a dOmega_a/dt (Omega_a the chassis'
  angular velocity along the wheel's axis).

The residual is the budget's (``budget = "check"`` or ``"report"``), along and across the
MuJoCo run's final heading, with what it would be had the reference all four.

    python benchmarks/study_robot_heading.py [--robot geared_spheres]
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
from ddxval.compare.simulators import TWIN
from ddxval.mjcf.parts import TwinParts
from ddxval.mjcf.simulate import prepare_robot
from ddxval.scenario import Scenario


@dataclasses.dataclass(frozen=True)
class Taken:
    """What a mechanism takes at one instant: momenta, whose rates the twin is given (on the
    chassis, linear and angular in world axes as MuJoCo orders ``xfrc_applied``, at its centre
    of mass; on each wheel's joint), and wheel joint torques given as they are."""

    chassis_momentum: np.ndarray
    wheel_momentum: np.ndarray
    wheel_torque: np.ndarray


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


def sideways_rolling(model: mujoco.MjModel, data: mujoco.MjData, parts: TwinParts) -> Taken:
    """The robot's momentum in its sphere wheels' rolling sideways with the chassis' roll
    (module docstring), at the robot's centre of mass (a torque moves it from the chassis')."""
    chassis = parts.chassis_body
    forward = data.xmat[chassis].reshape(3, 3)[:, 0].copy()
    forward[2] = 0.0
    forward /= np.linalg.norm(forward)
    roll = (_tilt_rate(data, chassis) @ forward) * forward
    wheel = model.dof_bodyid[parts.wheel_dofs[0]]
    first = model.body_geomadr[wheel]
    radius = max(model.geom_size[g][0] for g in range(first, first + model.body_geomnum[wheel])
                 if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE)  # fmt: skip
    momentum = model.body_subtreemass[chassis] * radius * np.cross(roll, [0.0, 0.0, 1.0])
    out = np.zeros(6)
    out[:3] = momentum
    out[3:] = np.cross(data.subtree_com[chassis] - data.xipos[chassis], momentum)
    return _on_chassis(out)


def wheel_joint_rate(model: mujoco.MjModel, data: mujoco.MjData, parts: TwinParts) -> Taken:
    """The joints' damping and armature on the chassis' rate about each wheel's axle (module
    docstring): the armature's momentum -a Omega_a and the damping's torque -c Omega_a."""
    dofs = list(parts.wheel_dofs)
    along = np.array([data.cvel[parts.chassis_body][:3] @ data.xaxis[model.dof_jntid[dof]]
                      for dof in dofs])  # fmt: skip
    return Taken(np.zeros(6), -model.dof_armature[dofs] * along,
                 -model.dof_damping[dofs] * along)


MECHANISMS: dict[str, Mechanism] = {
    "tilted spin momentum": tilted_spin_momentum,
    "centre of mass' own motion": centre_of_mass_motion,
    "sideways rolling": sideways_rolling,
    "wheel joints' rate": wheel_joint_rate,
}


def mechanisms_of(scenario: Scenario) -> dict[str, Mechanism]:
    """``MECHANISMS`` that the scenario's robot has: sideways rolling on sphere wheels only."""
    spheres = scenario.robot.robot.wheel.shape == "sphere"  # type: ignore[union-attr]
    return {name: mechanism for name, mechanism in MECHANISMS.items()
            if spheres or name != "sideways rolling"}  # fmt: skip


def final_pose(scenario: Scenario, commands: tuple[float, float], dt_s: float,
               cancelled: tuple[Mechanism, ...]) -> np.ndarray:  # fmt: skip
    """(x, y, heading) of the chassis at the scenario's end, at time step ``dt_s``, its
    commands ramped over ``RAMP_S``, with the ``cancelled`` mechanisms given what they take."""
    options = dataclasses.replace(scenario.options[TWIN], timestep_s=dt_s)  # type: ignore[type-var]
    model, state, parts = prepare_robot(scenario.robot, options)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    chassis, dofs = parts.chassis_body, list(parts.wheel_dofs)
    previous: list[Taken] | None = None
    for _ in range(round(scenario.duration_s / dt_s)):
        share = min(data.time / RAMP_S, 1.0)
        data.ctrl[:] = (commands[0] * share, commands[1] * share)
        if cancelled:
            mujoco.mj_forward(model, data)
            now = [mechanism(model, data, parts) for mechanism in cancelled]
            data.xfrc_applied[chassis] = 0.0
            data.qfrc_applied[dofs] = 0.0
            for taken, before in zip(now, previous or now, strict=True):
                data.xfrc_applied[chassis] += (taken.chassis_momentum
                                               - before.chassis_momentum) / dt_s  # fmt: skip
                data.qfrc_applied[dofs] += ((taken.wheel_momentum - before.wheel_momentum)
                                            / dt_s + taken.wheel_torque)  # fmt: skip
            previous = now
        mujoco.mj_step(model, data)
    frame = data.xmat[chassis].reshape(3, 3)
    return np.array([*data.xpos[chassis][:2], math.atan2(frame[1, 0], frame[0, 0])])


def limit_pose(scenario: Scenario, commands: tuple[float, float],
               cancelled: tuple[Mechanism, ...] = ()) -> np.ndarray:  # fmt: skip
    """``final_pose`` extrapolated to dt -> 0 over dt and dt/2 (first order)."""
    dt = scenario.options[TWIN].timestep_s  # type: ignore[attr-defined]
    fine = final_pose(scenario, commands, dt / 2, cancelled)
    return 2.0 * fine - final_pose(scenario, commands, dt, cancelled)


def along_across(shift: np.ndarray, heading_rad: float) -> tuple[float, float]:
    """A shift's parts along and across the heading, m."""
    return (shift[0] * math.cos(heading_rad) + shift[1] * math.sin(heading_rad),
            -shift[0] * math.sin(heading_rad) + shift[1] * math.cos(heading_rad))  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(COMMANDS), default="geared_spheres")
    args = parser.parse_args()
    process_settings()
    scenario, _ = robot_scenario(args.robot)
    commands = COMMANDS[args.robot]
    budget = suite_item(scenario).budget
    print(f"== {args.robot}: {scenario.duration_s:g} s turn, budget {scenario.budget}")
    last = budget.steps[-1]
    print(f"   residual {budget.residual_m * 1e6:.3f} um (uncertainty "
          f"{budget.uncertainty_m * 1e6:.3g} um): {last.remaining_along_m * 1e6:+.3f} along, "
          f"{last.remaining_cross_m * 1e6:+.3f} um across")
    mechanisms = mechanisms_of(scenario)
    if "sideways rolling" not in mechanisms:
        print("   sideways rolling: not measured (the wheels are not spheres)")
    plain = limit_pose(scenario, commands)
    runs = [(name, (mechanism,)) for name, mechanism in mechanisms.items()]
    for name, cancelled in [*runs, ("all of them", tuple(mechanisms.values()))]:
        shift = plain - limit_pose(scenario, commands, cancelled)
        along, across = along_across(shift[:2], plain[2])
        print(f"   {name}: moves MuJoCo's run {along * 1e6:+.3f} um along, {across * 1e6:+.3f} um "
              f"across, its heading {shift[2] * 1e6:+.3f} urad")
    print(f"   residual with all of them in the reference: "
          f"{(last.remaining_along_m - along) * 1e6:+.3f} um along, "
          f"{(last.remaining_cross_m - across) * 1e6:+.3f} um across")

if __name__ == "__main__":
    main()
