"""What a free robot's reference leaves out of its heading: MuJoCo's own run with one mechanism
cancelled at a time, beside the budget's residual.

A free chassis pitches and rolls a little as it accelerates and turns. Two of the effects this
has are in MuJoCo but in no budget step; each is measured here by running the twin twice, as it
is and with a force on the chassis that cancels the mechanism (its rate taken over one step),
both Richardson-extrapolated over dt and dt/2 (first order, from ``bench_robot``'s 10 s ramped
turn), and printing what the mechanism moves the robot by at the end, along and across its
heading:

- **tilted spin momentum**: rolled by psi, each wheel's spin axis leans, so its spin momentum
  I_s w has a part I_s w psi about the vertical. The robot's yaw momentum is what the floor's
  forces give it, so the chassis turns that much less; cancelled by the yaw torque
  d/dt (sum_j L_z,j - I_d,j Omega_z) (L_z,j wheel j's angular momentum about the vertical,
  I_d,j its transverse inertia, Omega_z the chassis' yaw rate).
- **centre of mass' own motion**: the chassis' centre of mass, q from its joint's origin, moves
  over the yawing frame at (Omega - Omega_z z) x q as the chassis pitches and rolls (the
  reference moves it with the loads, ``reference/attitude.py``, without this rate); cancelled
  by the force -d/dt (m (Omega - Omega_z z) x q), horizontal.

The residual is the budget's (``budget = "check"`` or ``"report"``), along and across the
MuJoCo run's final heading, with the heading gap of its last stage against MuJoCo's limit.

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

Cancel = Callable[[mujoco.MjModel, mujoco.MjData, TwinParts], np.ndarray]
"""A mechanism's momentum, linear and angular in world axes as MuJoCo orders ``xfrc_applied``
(force, torque): its negative rate is applied to the chassis."""


def tilted_spin_momentum(model: mujoco.MjModel, data: mujoco.MjData,
                         parts: TwinParts) -> np.ndarray:  # fmt: skip
    """The wheels' angular momentum about the vertical beyond their transverse inertia's at the
    chassis' yaw rate (module docstring), negated: the chassis is given back what it takes."""
    yaw_rate = data.cvel[parts.chassis_body][2]
    extra = 0.0
    for body in model.dof_bodyid[list(parts.wheel_dofs)]:
        frame = data.ximat[body].reshape(3, 3)
        inertia = frame @ np.diag(model.body_inertia[body]) @ frame.T
        transverse = min(model.body_inertia[body])
        extra += (inertia @ data.cvel[body][:3])[2] - transverse * yaw_rate
    out = np.zeros(6)
    out[5] = -extra
    return out


def centre_of_mass_motion(model: mujoco.MjModel, data: mujoco.MjData,
                          parts: TwinParts) -> np.ndarray:  # fmt: skip
    """The chassis' momentum in its centre of mass' motion over the yawing frame (module
    docstring), horizontal."""
    chassis = parts.chassis_body
    velocity = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_XBODY, chassis, velocity, 0)
    tilt = velocity[:3].copy()
    tilt[2] = 0.0
    momentum = model.body_mass[chassis] * np.cross(tilt, data.xipos[chassis] - data.xpos[chassis])
    out = np.zeros(6)
    out[:2] = momentum[:2]
    return out


MECHANISMS: dict[str, Cancel] = {
    "tilted spin momentum": tilted_spin_momentum,
    "centre of mass' own motion": centre_of_mass_motion,
}


def final_pose(scenario: Scenario, commands: tuple[float, float], dt_s: float,
               cancel: Cancel | None) -> np.ndarray:  # fmt: skip
    """(x, y, heading) of the chassis at the scenario's end, at time step ``dt_s``, its
    commands ramped over ``RAMP_S``, with ``cancel``'s mechanism cancelled."""
    options = dataclasses.replace(scenario.options[TWIN], timestep_s=dt_s)  # type: ignore[type-var]
    model, state, parts = prepare_robot(scenario.robot, options)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    chassis = parts.chassis_body
    previous = None
    for _ in range(round(scenario.duration_s / dt_s)):
        share = min(data.time / RAMP_S, 1.0)
        data.ctrl[:] = (commands[0] * share, commands[1] * share)
        if cancel is not None:
            mujoco.mj_forward(model, data)
            now = cancel(model, data, parts)
            rate = np.zeros(6) if previous is None else (now - previous) / dt_s
            data.xfrc_applied[chassis] = -rate
            previous = now
        mujoco.mj_step(model, data)
    frame = data.xmat[chassis].reshape(3, 3)
    return np.array([*data.xpos[chassis][:2], math.atan2(frame[1, 0], frame[0, 0])])


def limit_pose(scenario: Scenario, commands: tuple[float, float],
               cancel: Cancel | None) -> np.ndarray:  # fmt: skip
    """``final_pose`` extrapolated to dt -> 0 over dt and dt/2 (first order)."""
    dt = scenario.options[TWIN].timestep_s  # type: ignore[attr-defined]
    fine = final_pose(scenario, commands, dt / 2, cancel)
    return 2.0 * fine - final_pose(scenario, commands, dt, cancel)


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
    plain = limit_pose(scenario, commands, None)
    for name, cancel in MECHANISMS.items():
        shift = plain - limit_pose(scenario, commands, cancel)
        along, across = along_across(shift[:2], plain[2])
        print(f"   {name}: moves MuJoCo's run {along * 1e6:+.3f} um along, {across * 1e6:+.3f} um "
              f"across, its heading {shift[2] * 1e6:+.3f} urad")


if __name__ == "__main__":
    main()
