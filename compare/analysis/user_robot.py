"""A user's own robot for both simulators: what one simulator's model of it gives the other.

The one place (with ``matching``) that knows both built-in simulators' sides of a robot: an
MJCF becomes the reference's ``Robot`` through the twin's importer (``ddxval.mjcf.importer``),
a robot file becomes the twin's MJCF through its builder (``ddxval.mjcf.robot_build``), and the
twin's options of a robot are its model's and its file's, where the scenario sets none
(``ddxval.mjcf.user_model.robot_options``).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

from ddxval.errors import ParameterError
from ddxval.mjcf.importer import import_mjcf
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.robot_build import robot_xml
from ddxval.mjcf.user_model import MODEL_KEYS, robot_options
from ddxval.reference.options import CONE_EFFECTS, ReferenceOptions
from ddxval.robot_file import Robot
from ddxval.scenario_robot import ScenarioRobot

__all__ = ["MODEL_KEYS", "from_mjcf", "from_robot", "reference_options", "twin_options"]


def from_mjcf(source: str, text: str) -> ScenarioRobot:
    """A user's MJCF (its ``text``; ``source`` names it) as a scenario's robot: what
    ``ddxval import-mjcf`` reads from it, and the text the twin runs as written;
    ``ModelError`` where the reference cannot represent it."""
    return ScenarioRobot(import_mjcf(source, text=text).robot, text, source)


def from_robot(robot: Robot, source: str) -> ScenarioRobot:
    """A robot file's robot as a scenario's robot, with the MJCF the twin builds of it."""
    return ScenarioRobot(robot, robot_xml(robot), source, robot_file=True)


def twin_options(robot: Robot, given: Mapping[str, object]) -> MujocoOptions:
    """The twin's options on ``robot`` with a scenario's ``given`` ones (``robot_options``)."""
    return robot_options(robot, given)


def reference_options(robot: Robot, options: ReferenceOptions,
                      given: Mapping[str, object]) -> ReferenceOptions:  # fmt: skip
    """The reference's options on ``robot``: a scenario's (``given`` its keys), with the
    robot's geometry: its centre of mass ahead of the axle (``cm_ahead_of_axle_m``, which a
    scenario on a robot may not set). ``ParameterError`` where the options cannot model it."""
    if "cm_ahead_of_axle_m" in given:
        raise ParameterError("cm_ahead_of_axle_m", given["cm_ahead_of_axle_m"], "not set with "
                             "a robot: its centre of mass is the robot's", "reference")
    ahead = float(robot.centre_of_mass_m[0])
    try:
        return replace(options, cm_ahead_of_axle_m=ahead)
    except ParameterError as error:
        cone = ", ".join(e for e in options.soft_effects if e in CONE_EFFECTS)
        allowed = (f"without {cone}: the cone law models a chassis whose centre of mass is on "
                   f"the axle, and this robot's is {ahead * 1e3:.4g} mm ahead of it")
        raise ParameterError("soft_effects", list(options.soft_effects), allowed,
                             "reference") from error
