"""What the error budget explains on a user's own robot, and what it cannot yet.

A robot's reference starts with the robot's own geometry (its centre of mass, its wheels'
loads and contact weights: ``user_robot.reference_options``), so the budget's steps are the
planar twin's (``budget``): the reference's solver, linear creep, rolling radius, side-slip,
contact inertia, MuJoCo's solver and time step, each derived from the robot's numbers and its
file's MuJoCo options, on a free chassis the free twin's but its load split
(``budget._free_stages``, from ``ddxval.mjcf.robot_support``) and its attitude, and on ball
casters the balls' (``budget._ball_stages``: the reference starts with each ball's rolling mass,
``ddxval.reference.casters``; the steps take it to MuJoCo's rolling radius and add its contact's
creep). What no step models on a robot yet is named (``robot_unexplained``):

- a free chassis whose roll heave and pitch load transfer act together (two casters uneven
  about the axle, or its centre of mass off it); its pitch load transfer's arm may be
  negative (a caster behind the axle, ``robot_support.pitch_arm_m``);
- the friction cone where the cone law cannot model the robot (its centre of mass off the
  axle, a drive other than DC motors, or a cylinder's two points on the pyramidal cone) and
  the run reaches it (``cone_unexplained``, known once the run is in: a budget
  without the cone steps, open if the run needed them).

Every actuator kind the reference drives is the closed forms' (``predict.drive_law``): a DC
motor with its currents, a torque motor and a velocity servo as the torque g_u u - g_w w on
each wheel (g_u = G gain, g_w = 0 or G^2 kv), their commands clamped as MuJoCo clamps them;
where a velocity servo's force reaches its forcerange along the run, the law is no longer
linear and its steps have no prediction (``PredictedPath.linear``).

Every round wheel is explained: a cylinder's or capsule's two contact points by the shape
steps (``budget._robot_shape_stages``; where their scrub reaches the cone on a chassis the cone
law cannot model, the budget names the cone), an ellipsoid's one point as a sphere's (its
lowest point below its centre, at the same depth, whatever its width; on a free chassis its
roll, micro-radians, moves it (r^2 - (w/2)^2) psi / r to the side: a fraction of a
micrometre).
"""

from __future__ import annotations

from ddxval.compare.analysis.matching import twin_constraint
from ddxval.mjcf.robot_support import CONTACT_POINTS, pitch_arm_m, roll_heave_1_N
from ddxval.reference.options import ReferenceOptions
from ddxval.robot_file import Robot
from ddxval.scenario import Scenario


def robot_unexplained(scenario: Scenario) -> tuple[str, ...]:
    """The robot's features no budget step models yet, each in one line (none without one)."""
    if scenario.robot is None:
        return ()
    robot, source = scenario.robot.robot, scenario.robot.source
    missing = []
    if robot.chassis_joint == "free":
        missing += [f"robot = {source!r}: {why}" for why in _free_unexplained(robot, scenario)]
    return tuple(missing)


def _free_unexplained(robot: Robot, scenario: Scenario) -> list[str]:
    """What the free steps do not model of a free chassis (module docstring): the roll heave
    and a pitch load transfer together (the reference's graph has no solution of the two at
    once: its implicit accelerations do not converge)."""
    constraint = twin_constraint(scenario)
    arm = pitch_arm_m(robot, constraint)
    missing = []
    if arm != 0.0 and roll_heave_1_N(robot, constraint) != 0.0:
        missing.append("a free chassis whose roll heave and pitch load transfer act together "
                       "(its centre of mass off the axle, or its casters uneven, on two or more "
                       "casters)")  # fmt: skip
    return missing


def cone_law_misses(scenario: Scenario, options: ReferenceOptions) -> str:
    """Why the cone law cannot model the scenario's reference, or "" where it can: the paper's
    planar chassis, its centre of mass on the axle, each wheel carrying m g / 2, driven by DC
    motors, and on MuJoCo's pyramidal cone one contact point per wheel."""
    if options.wheel_support is not None or options.cm_offset:
        return "the cone law models a chassis whose centre of mass is on the axle"
    robot = None if scenario.robot is None else scenario.robot.robot
    if robot is None:
        return ""
    if robot.actuator.kind != "dcmotor":
        return f"the cone law drives DC motors, not a {robot.actuator.kind}"
    if twin_constraint(scenario).cone != "elliptic" and CONTACT_POINTS[robot.wheel.shape] > 1:
        return "the pyramidal cone law has one contact point per wheel"
    return ""


def cone_unexplained(scenario: Scenario, options: ReferenceOptions, share: float) -> str:
    """The friction cone in one line, where a robot's run reaches it (its wheels' largest
    friction ``share`` of mu N above the budget's margin) and the cone law cannot model it
    (``cone_law_misses``); "" otherwise."""
    why = cone_law_misses(scenario, options)
    if scenario.robot is None or not why:
        return ""
    return (f"the friction cone on robot {scenario.robot.source!r}: its wheels reach "
            f"{share:.0%} of mu N, and {why}")
