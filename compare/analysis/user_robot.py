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
from ddxval.mjcf.robot_support import robot_rest
from ddxval.mjcf.user_model import MODEL_KEYS, robot_options
from ddxval.reference.options import CONE_EFFECTS, ReferenceOptions
from ddxval.robot_file import Robot
from ddxval.scenario_robot import ScenarioRobot

__all__ = ["MODEL_KEYS", "ROBOT_GEOMETRY", "from_mjcf", "from_robot", "reference_options",
           "twin_options"]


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


ROBOT_GEOMETRY = ("cm_ahead_of_axle_m", "yaw_inertia_kg_m2", "wheel_load_N",
                  "wheel_inverse_inertia_1_kg", "caster_rolling_masses_kg",
                  "caster_centres_ahead_m")
"""The reference's options a robot sets (``reference_options``), not its scenario."""


def reference_options(robot: Robot, options: ReferenceOptions, given: Mapping[str, object],
                      twin: MujocoOptions) -> ReferenceOptions:  # fmt: skip
    """The reference's options on ``robot``: a scenario's (``given`` its keys), with the robot's
    geometry: its centre of mass ahead of the axle (``cm_ahead_of_axle_m``), its ball casters'
    rolling masses I_b / r_b^2 at their centres (``ddxval.reference.casters``) and, where its
    wheels do not rest as the planar twin's (a free chassis on casters, the centre of mass
    off the axle, or ball casters), each wheel's load and contact weight A in the ``twin``
    (``ddxval.mjcf.robot_support``). A scenario on a robot may set neither; ``ParameterError``
    where the options cannot model the robot (the cone law's planar chassis)."""
    for key in ROBOT_GEOMETRY:
        if key in given:
            raise ParameterError(key, given[key], "not set with a robot: the robot's own "
                                 "geometry sets it", "reference")  # fmt: skip
    ahead = float(robot.centre_of_mass_m[0])
    balls = [c for c in robot.casters if c.kind == "ball"]
    changes: dict[str, object] = {
        "cm_ahead_of_axle_m": ahead,
        "caster_rolling_masses_kg": tuple(c.inertia_kg_m2 / c.radius_m**2 for c in balls),
        "caster_centres_ahead_m": tuple(float(c.position_m[0]) for c in balls),
    }
    if robot.chassis_joint == "free" or ahead != 0.0 or balls:
        rest = robot_rest(robot, twin.soft_constraint)
        changes |= {"wheel_load_N": rest.wheel_load_N,
                    "wheel_inverse_inertia_1_kg": rest.wheel_inverse_inertia_1_kg}  # fmt: skip
    try:
        return replace(options, **changes)  # type: ignore[arg-type]
    except ParameterError as error:
        cone = ", ".join(e for e in options.soft_effects if e in CONE_EFFECTS)
        why = (f"its centre of mass is {ahead * 1e3:.4g} mm ahead of the axle" if ahead != 0.0
               else "its chassis is free, on casters")  # fmt: skip
        allowed = (f"without {cone}: the cone law models the paper's planar chassis, its "
                   f"centre of mass on the axle, and this robot's {why}")  # fmt: skip
        raise ParameterError("soft_effects", list(options.soft_effects), allowed,
                             "reference") from error
