"""The error budget on planar robots driven by torque motors and velocity servos: the closed-form
predictions' steady wheel speeds against hand derivations, their command and force clamps, and
a 10 s turn on each robot accepted for ``budget = "check"`` and closing.

Notation (each wheel, its forward sense): G the gear, g the actuator's gain, kv the servo's
damping gain, B the joint's damping, r the wheel's radius, l half the track. The torque on the
wheel: a torque motor's G g u, a velocity servo's G (g u - kv G w) (g = kv for MuJoCo's
``velocity``: its command u the actuator's speed G w).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.analysis.budget import budget_stages, unexplained_settings
from ddxval.compare.analysis.predict import ContactModel, contact_model, predicted_path
from ddxval.compare.analysis.robot_budget import robot_unexplained
from ddxval.compare.inputs.scenario_file import scenario_from_table
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import registered
from ddxval.reference.simulator import reference_options
from ddxval.scenario import Scenario
from ddxval.scenario_robot import ScenarioRobot

ROBOTS = Path(__file__).resolve().parent / "robots"


def _constant(robot: str, left: float, right: float, duration_s: float) -> Scenario:
    table = {"name": "drive", "duration_s": duration_s, "robot": f"{robot}.xml",
             "left_command": {"type": "constant", "value": left},
             "right_command": {"type": "constant", "value": right},
             "reference": {"contact_law": "rigid"}}  # fmt: skip
    return scenario_from_table("test", table, ROBOTS)


def _wheel_speeds(scenario: Scenario) -> tuple[float, float]:
    """The predicted final wheel speeds on the rigid law with the centre of mass on the axle:
    v = r (w1 + w2) / 2, omega = r (w2 - w1) / (2 l), so w1,2 = (v -+ l omega) / r. Steady,
    such a chassis needs no ground force (m (-d omega^2) = 0 along, m d v omega / l = 0 across
    with d = 0), so each wheel's drive balances its damping alone: tau(w) = B w."""
    p = scenario.parameters
    path = predicted_path(scenario, ContactModel(None, p.wheel_radius_m))
    v, omega = path.v[-1], path.omega[-1]
    return ((v - p.half_axle_m * omega) / p.wheel_radius_m,
            (v + p.half_axle_m * omega) / p.wheel_radius_m)  # fmt: skip


def test_a_torque_motors_predicted_steady_speed_is_G_g_u_over_B() -> None:
    # planar_torque: G = 10, g = 1 (motor's default gain), B = 0.01 N m s:
    # w = G g u / B = 1000 u: 12 rad/s at u = 0.012 N m, 8 rad/s at 0.008. The slowest mode
    # is the yaw's, (J + (Iz + ...) r^2 / (4 l^2)) / B, under 1 s: 20 s is steady to 1e-8.
    assert _wheel_speeds(_constant("planar_torque", 0.012, 0.008, 20.0)) == pytest.approx(
        (12.0, 8.0), rel=1e-8)  # fmt: skip
    # its ctrlrange is +-0.05 N m: a command of 0.08 drives as 0.05, w = 50 rad/s
    assert _wheel_speeds(_constant("planar_torque", 0.08, -0.01, 20.0)) == pytest.approx(
        (50.0, -10.0), rel=1e-8)  # fmt: skip


def test_a_velocity_servos_predicted_steady_speed_balances_kv_and_the_damping() -> None:
    # planar_servo: G = 2, kv = g = 0.05, B = 0.01: G (kv u - kv G w) = B w, so
    # w = G kv u / (B + G^2 kv) = 0.1 u / 0.21: 7.6190476 rad/s at u = 16, 11.428571 at 24
    # (the actuator's speeds 8 and 12 rad/s short of 16 and 24 by the damping's share). Its
    # time constant J_eff / (B + G^2 kv) is tens of ms: 3 s is steady.
    assert _wheel_speeds(_constant("planar_servo", 16.0, 24.0, 3.0)) == pytest.approx(
        (1.6 / 0.21, 2.4 / 0.21), rel=1e-8)  # fmt: skip


def test_a_servo_force_reaching_its_range_is_not_predicted() -> None:
    # planar_servo at rest commanded 16: its force kv u = 0.8 N m at the start, inside the
    # file's +-2 (the law is linear all along) but beyond a range of +-0.05, where the servo
    # pushes its limit instead and the linear law's path is not the robot's.
    scenario = _constant("planar_servo", 16.0, 16.0, 1.0)
    model = ContactModel(None, scenario.parameters.wheel_radius_m)
    assert predicted_path(scenario, model).linear
    robot = scenario.robot
    assert robot is not None
    actuator = dataclasses.replace(robot.robot.actuator, force_range=(-0.05, 0.05))
    limited = ScenarioRobot(dataclasses.replace(robot.robot, actuator=actuator),
                            robot.mjcf_xml, robot.source)  # fmt: skip
    assert not predicted_path(scenario.replace(robot=limited), model).linear


def _turn(robot: str, left: float, right: float) -> dict[str, object]:
    return {"name": "budget", "duration_s": 10.0, "robot": f"{robot}.xml", "budget": "check",
            "left_command": {"type": "ramp", "start": 0.0, "end": left, "start_s": 0.0,
                             "end_s": 2.0},
            "right_command": {"type": "ramp", "start": 0.0, "end": right, "start_s": 0.0,
                              "end_s": 2.0},
            "reference": {"contact_law": "coulomb"}}  # fmt: skip


TURNS = {
    # robot: its commands' ends, ramped over 2 s so that the wheels stay inside the cone:
    # planar_torque to 12 and 8 rad/s (G g u / B), planar_servo to 7.6 and 11.4 rad/s
    "planar_torque": (0.012, 0.008),
    "planar_servo": (16.0, 24.0),
}


@pytest.mark.parametrize("name", sorted(TURNS))
def test_a_planar_robots_budget_closes_on_its_own_drives(name: str) -> None:
    scenario = scenario_from_table("test", _turn(name, *TURNS[name]), ROBOTS)  # accepted
    assert robot_unexplained(scenario) == () and unexplained_settings(scenario) == ()
    simulators = [registered()[key] for key in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None and budget.closed, budget.largest_open_cause
    assert budget.uncertainty_m <= 100e-6
    assert budget.residual_m <= max(1e-6, 10.0 * budget.uncertainty_m)
    steps = {step.name: step for step in budget.steps}
    for physics in ("linear creep", "rolling radius", "side-slip", "contact inertia"):
        assert steps[physics].predicted_shift_m is not None, physics  # the drive is linear
        assert steps[physics].prediction_holds, physics
    assert all(step.prediction_holds for step in budget.steps)
    assert np.hypot(*budget.divergence_m) > 1e-3 > 1e3 * budget.residual_m


def test_a_ball_caster_takes_the_ball_steps_whatever_drives_it() -> None:
    # geared_spheres has torque motors on a free chassis on a ball caster: the drive and the
    # ball (its rolling radius, creep and load) and the attitude's rates are explained,
    # nothing is named
    table = _turn("geared_spheres", 0.1, 0.2) | {"budget": "report"}
    scenario = scenario_from_table("test", table, ROBOTS)
    assert robot_unexplained(scenario) == ()
    names = [name for name, _ in budget_stages(scenario)]
    assert names[-5:] == ["ball rolling radius", "ball creep", "chassis attitude", "ball load",
                          "attitude rates"]  # fmt: skip


def _variant(tmp_path: Path, robot: str, old: str, new: str) -> str:
    """A copy of a test robot with its two actuators' ``old`` attributes written ``new``."""
    text = (ROBOTS / f"{robot}.xml").read_text()
    assert text.count(old) == 2
    (tmp_path / f"{robot}_variant.xml").write_text(text.replace(old, new))
    return f"{robot}_variant"


def _constant_in(directory: Path, robot: str, left: float, right: float,
                 duration_s: float) -> Scenario:  # fmt: skip
    table = {"name": "drive", "duration_s": duration_s, "robot": f"{robot}.xml",
             "left_command": {"type": "constant", "value": left},
             "right_command": {"type": "constant", "value": right},
             "reference": {"contact_law": "rigid"}}  # fmt: skip
    return scenario_from_table("test", table, directory)


def test_general_actuators_are_predicted_as_the_kinds_they_reduce_to(tmp_path: Path) -> None:
    # planar_servo's servos written as MuJoCo's general actuator, gain g = 0.08 and bias
    # -kv = -0.05 on the actuator's speed: a velocity servo whose set speed is (g / kv) u, so
    # w = G g u / (B + G^2 kv) = 0.16 u / 0.21: 12.190476 rad/s at u = 16, 6.0952381 at 8.
    servo = _variant(tmp_path, "planar_servo", 'kv="0.05" gear="2"',
                     'gainprm="0.08" biastype="affine" biasprm="0 0 -0.05" gear="2"')  # fmt: skip
    text = (tmp_path / f"{servo}.xml").read_text().replace("<velocity ", "<general ")
    (tmp_path / f"{servo}.xml").write_text(text)
    scenario = _constant_in(tmp_path, servo, 16.0, 8.0, 3.0)
    assert scenario.robot is not None and scenario.robot.robot.actuator.kind == "velocity"
    assert _wheel_speeds(scenario) == pytest.approx((2.56 / 0.21, 1.28 / 0.21), rel=1e-8)
    # planar_torque's motors as general actuators of gain 0.5 without bias: torque motors,
    # w = G g u / B = 10 x 0.5 u / 0.01 = 500 u: 6 rad/s at 0.012, 4 at 0.008
    motor = _variant(tmp_path, "planar_torque", '<motor name=', '<general gainprm="0.5" name=')
    scenario = _constant_in(tmp_path, motor, 0.012, 0.008, 20.0)
    assert scenario.robot is not None and scenario.robot.robot.actuator.kind == "motor"
    assert _wheel_speeds(scenario) == pytest.approx((6.0, 4.0), rel=1e-8)


def test_a_servo_reaching_its_forcerange_leaves_its_steps_unpredicted(tmp_path: Path) -> None:
    # planar_servo with forcerange +-0.02 N m: turning up its ramp the servo holds its wheel
    # against its damping and accelerates the robot, (B w + J_eff w') / G = 0.04 N m and more
    # at the ramp's end (w = 7.6 rad/s): beyond 0.02, the force is clamped there and the
    # linear law's path is not the robot's. The budget (a report) predicts no physics step
    # and says why.
    robot = _variant(tmp_path, "planar_servo", 'forcerange="-2 2"', 'forcerange="-0.02 0.02"')
    table = _turn(robot, *TURNS["planar_servo"]) | {"budget": "report", "duration_s": 4.0}
    scenario = scenario_from_table("test", table, tmp_path)
    path = predicted_path(scenario, contact_model(scenario.parameters, reference_options(scenario)))
    assert path.converged and not path.linear  # the clamp, not the iteration, stops it
    simulators = [registered()[key] for key in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None
    steps = {step.name: step for step in budget.steps}
    for physics in ("linear creep", "rolling radius", "side-slip", "contact inertia"):
        assert steps[physics].predicted_shift_m is None, physics
        assert "forcerange" in str(steps[physics].unpredicted_because)


def test_a_mirrored_servos_force_range_is_read_in_its_wheels_forward_sense(
        tmp_path: Path) -> None:  # fmt: skip
    # planar_servo with forcerange -0.02..2 N m, at rest commanded to drive forward at once:
    # each servo pushes kv |u| = 0.05 x 16 = 0.8 N m forward. On the left wheel that is the
    # actuator's +0.8, inside the range; with the right axle mirrored (axis -y, its command
    # -16 to drive forward) the actuator pushes -0.8, beyond its -0.02: clamped.
    text = (ROBOTS / "planar_servo.xml").read_text().replace('forcerange="-2 2"',
                                                             'forcerange="-0.02 2"')  # fmt: skip
    (tmp_path / "upright.xml").write_text(text)
    mirrored = text.replace('name="axle_r" type="hinge" axis="0 1 0"',
                            'name="axle_r" type="hinge" axis="0 -1 0"')  # fmt: skip
    assert mirrored != text
    (tmp_path / "mirrored.xml").write_text(mirrored)
    upright = _constant_in(tmp_path, "upright", 16.0, 16.0, 0.5)
    flipped = _constant_in(tmp_path, "mirrored", 16.0, -16.0, 0.5)
    assert flipped.robot is not None and flipped.robot.robot.right_direction == -1
    model = ContactModel(None, upright.parameters.wheel_radius_m)
    assert predicted_path(upright, model).linear
    assert not predicted_path(flipped, model).linear
