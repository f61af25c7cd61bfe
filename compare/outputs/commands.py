"""A scenario's two commands in words, each with its unit: what the report's tables and the
figures' titles say the robot was asked to do (V for DC motors, N m before the gear for torque
motors, rad/s for velocity servos: ``Scenario.command_unit``)."""

from __future__ import annotations

from ddxval.scenario import Scenario
from ddxval.voltage import Constant, PiecewiseLinear, Sine, Step, VoltageProfile


def profile_text(profile: VoltageProfile, unit: str) -> str:
    """One profile in a few words: ``6 V``, ``step 0 -> 15 V at 0.5 s``, ``ramp 0 -> 4 rad/s
    over 0.5-2 s``, ``table of 4 points (0-12 V)``, ``1 + 0.5 sin(2 pi 0.2 Hz t) N m``."""
    if isinstance(profile, Constant):
        return f"{profile.voltage_V:g} {unit}"
    if isinstance(profile, Step):
        return f"step {profile.before_V:g} -> {profile.after_V:g} {unit} at {profile.time_s:g} s"
    if isinstance(profile, PiecewiseLinear):
        times, values = profile.times_s, profile.voltages_V
        if len(times) == 2:
            return (f"ramp {values[0]:g} -> {values[1]:g} {unit} over {times[0]:g}-{times[1]:g} "
                    "s")  # fmt: skip
        return f"table of {len(times)} points ({min(values):g} to {max(values):g} {unit})"
    if isinstance(profile, Sine):
        phase = f" + {profile.phase_rad:g}" if profile.phase_rad else ""
        return (f"{profile.offset_V:g} + {profile.amplitude_V:g} sin(2 pi {profile.frequency_Hz:g}"
                f" Hz t{phase}) {unit}")  # fmt: skip
    return f"{profile!r} ({unit})"


def commands_text(scenario: Scenario) -> str:
    """Both commands: ``left 6 V, right -4 V``."""
    unit = scenario.command_unit
    return (f"left {profile_text(scenario.left_voltage, unit)}, right "
            f"{profile_text(scenario.right_voltage, unit)}")  # fmt: skip


def robot_text(scenario: Scenario) -> str:
    """The robot a scenario runs: the paper's, or a user's file and its actuators."""
    if scenario.robot is None:
        return "the paper's"
    robot = scenario.robot.robot
    return (f"{scenario.robot.source} ({robot.chassis_joint} chassis, {robot.wheel.shape} "
            f"wheels, {robot.actuator.kind} actuators)")
