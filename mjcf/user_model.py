"""The twin of a user's own robot: its MJCF compiled as written, plus what the readout needs.

``user_model`` compiles the robot's MJCF text (``ddxval.scenario_robot.ScenarioRobot``: the
user's file, or the one ``ddxval.mjcf.robot_build`` writes from a robot file) with MjSpec and
changes nothing of its physics: it names the floor and wheel geoms where the file left them
unnamed, adds a ``contact`` sensor pair per wheel (net force and deepest penetration against
the floor, as ``robot.xml`` has), and writes the scenario's MuJoCo options, which are the
file's own ``<option>`` values but where the scenario's ``[scenario.mujoco]`` set one
(``ddxval.compare.inputs.robot_key``). The importer finds the drive's parts by structure,
and ``ddxval.mjcf.parts.robot_parts`` locates the robot's frame on them.
"""

from __future__ import annotations

from collections.abc import Mapping

import mujoco

from ddxval.errors import ModelError, ParameterError
from ddxval.mjcf.build import write_options
from ddxval.mjcf.explicit import explicit_xml
from ddxval.mjcf.importer import DriveParts, import_mjcf
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.parts import WHEELS, TwinParts, robot_parts, sensor_names
from ddxval.robot_file import Robot
from ddxval.scenario_robot import ScenarioRobot

FORCE_SENSOR = (3, 3, 1)
"""A contact sensor's intprm reporting (found, force) reduced to the net force (``robot.xml``'s
``data="found force" reduce="netforce"``) ..."""
DIST_SENSOR = (8, 1, 1)
"""... and the deepest penetration (``data="dist" reduce="mindist"``)."""


MODEL_KEYS = ("variant", "casters", "wheel_geometry", "condim", "solref", "solimp",
              "torsional_friction_m", "rolling_friction_m")  # fmt: skip
"""The twin's options that a robot's own model sets (its chassis joint, wheel shape, contact):
a scenario on a robot cannot set them; the others are the file's ``<option>``, which it can."""


def robot_options(robot: Robot, given: Mapping[str, object]) -> MujocoOptions:
    """The options a robot's twin runs with: its model's (``MODEL_KEYS``: its chassis joint,
    wheel shape, contact's condim, solref, solimp and frictions), its file's ``<option>``
    values (``Robot.mujoco``), and ``given`` (a scenario's own, which may not set a model key:
    ``ParameterError`` naming it)."""
    for key in given:
        if key in MODEL_KEYS:
            raise ParameterError(key, given[key], "not set with a robot: its own file sets it "
                                 "(the chassis joint, wheel shape and contact)", "mujoco")
    contact = robot.contact
    model = {
        "variant": robot.chassis_joint,
        "wheel_geometry": robot.wheel.shape,
        "condim": contact.condim,
        "solref": contact.solref,
        "solimp": contact.solimp,
        "torsional_friction_m": contact.friction[1],
        "rolling_friction_m": contact.friction[2],
    }
    return MujocoOptions(**(model | dict(robot.mujoco) | dict(given)))  # type: ignore[arg-type]


def user_spec(robot: ScenarioRobot, options: MujocoOptions) -> tuple[mujoco.MjSpec, DriveParts]:
    """The robot's MJCF as an MjSpec with the readout's sensors and the scenario's options,
    and where the importer found its drive's parts (``DriveParts``)."""
    name = robot.source or f"{robot.robot.name}.xml"
    parts = import_mjcf(name, text=robot.mjcf_xml).parts
    try:
        spec = mujoco.MjSpec.from_string(robot.mjcf_xml)
    except (ValueError, RuntimeError) as error:  # pragma: no cover - the import compiled it
        raise ModelError(name, "model", " ".join(str(error).split())) from error
    floor = _named(spec, parts.floor_geom, "floor")
    for side, geom in zip(WHEELS, parts.wheel_geoms, strict=True):
        wheel = _named(spec, geom, f"wheel_{side}")
        for sensor, data in zip(sensor_names(side), (FORCE_SENSOR, DIST_SENSOR), strict=True):
            spec.add_sensor(name=sensor, type=mujoco.mjtSensor.mjSENS_CONTACT,
                            objtype=mujoco.mjtObj.mjOBJ_GEOM, objname=floor,
                            reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=wheel,
                            intprm=list(data))  # fmt: skip
    write_options(spec, options)
    return spec, parts


def user_model(robot: ScenarioRobot, options: MujocoOptions) -> tuple[mujoco.MjModel, TwinParts]:
    """The compiled twin of a user's robot and where its readout finds its parts."""
    spec, parts = user_spec(robot, options)
    model = spec.compile()
    found = robot_parts(model, robot.robot, parts.chassis_body, parts.chassis_joints,
                        parts.wheel_joints, parts.actuators)
    return model, found


def export_robot_xml(robot: ScenarioRobot, options: MujocoOptions) -> str:
    """The MJCF text of the exact model the twin runs for a robot, every default class written
    out (``ddxval.mjcf.explicit``): the robot's file with its sensors and the options."""
    return explicit_xml(user_spec(robot, options)[0])


def _named(spec: mujoco.MjSpec, index: int, role: str) -> str:
    """A geom's name, given one (``ddxval_<role>``) where the file left it unnamed."""
    geom = spec.geoms[index]
    if not geom.name:
        geom.name = f"ddxval_{role}"
    return geom.name
