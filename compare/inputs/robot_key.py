"""A scenario's ``robot`` key: a user's own robot, read from the file it names.

``robot = "FILE"`` at a scenario's top level names, relative to the scenario file:

- an MJCF (``.xml``): the twin runs it as written (``ddxval.mjcf.user_model``), the reference
  is built from what ``ddxval import-mjcf`` reads from it; the scenario's ``[scenario.mujoco]``
  may set the file's ``<option>`` values (only the keys it gives override the file's), not its
  model (chassis joint, wheels, contact: ``ddxval.mjcf.user_model.MODEL_KEYS``), and neither
  ``mu`` nor ``[scenario.parameters]``: the twin runs the file's;
- a robot file (``.toml``, ``ddxval.compare.inputs.robot_toml``): both simulators are built
  from it (the twin by ``ddxval.mjcf.robot_build``); ``mu`` sets its wheels' sliding friction,
  and ``[scenario.parameters]`` the fields that map onto it (``ROBOT_FIELDS``).

A results bundle stores the robot inside the scenario (``robot_entry``: the MJCF's text, or the
robot file's table), so that a bundle reads back without the file, and a scenario's content
hash follows the robot's content (an edited file computes afresh).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path

from ddxval.compare.analysis.user_robot import from_mjcf, from_robot
from ddxval.compare.inputs.reading import read_text
from ddxval.compare.inputs.robot_toml import load_robot_file, robot_from_table, robot_table
from ddxval.compare.inputs.toml_kinds import STRING, TABLE, check_keys
from ddxval.errors import ModelError, ParameterError
from ddxval.robot_file import Robot
from ddxval.scenario_robot import ScenarioRobot

SUFFIXES = {".xml": "an MJCF", ".toml": "a robot file"}
"""The files a ``robot`` key may name, by suffix."""
ENTRY_KEYS = {"source": STRING, "mjcf": STRING, "file": TABLE}
"""The keys of a robot stored inside a scenario (``robot_entry``)."""
ROBOT_FIELDS: dict[str, str] = {
    "wheel_radius_m": "the wheels' radius",
    "half_axle_m": "half the track",
    "gravity_m_s2": "gravity",
    "viscous_friction_Nm_s_per_rad": "the wheel joints' damping",
    "rotor_inertia_kg_m2": "J: the wheel's spin inertia and the armature, which takes the change",
    "inductance_H": "a DC motor's L",
    "resistance_ohm": "a DC motor's R",
    "motor_constant_Nm_per_A": "a DC motor's k at the wheel, k x gear",
}
"""``[scenario.parameters]`` keys a robot file takes, and what each sets on it."""


def load_robot(where: str, value: object, base_dir: Path | None) -> ScenarioRobot:
    """The robot a scenario's ``robot`` key names: a path (relative to ``base_dir``, the
    scenario file's folder) or a stored entry (``robot_entry``); ``ParameterError`` naming the
    key, or the file's own error (``ModelError`` for an MJCF the reference cannot represent)."""
    if isinstance(value, dict):
        return _stored(where, value)
    if not isinstance(value, str) or not value:
        raise ParameterError("robot", value, "a file name (an MJCF .xml or a robot file .toml)",
                             where)  # fmt: skip
    path = Path(value) if base_dir is None else base_dir / value
    kind = SUFFIXES.get(path.suffix.lower())
    if kind is None:
        raise ParameterError("robot", value, "a file ending .xml (an MJCF) or .toml (a robot "
                             "file)", where)  # fmt: skip
    if path.suffix.lower() == ".toml":
        return from_robot(load_robot_file(path), value)
    return from_mjcf(value, read_text(path, "MJCF"))


def _stored(where: str, entry: Mapping[str, object]) -> ScenarioRobot:
    check_keys(where, "robot", entry, ENTRY_KEYS, ("source",))
    source = str(entry["source"])
    if ("mjcf" in entry) == ("file" in entry):
        raise ParameterError("robot", sorted(entry), "a stored robot: source and one of mjcf "
                             "(its text) or file (its robot file's table)", where)  # fmt: skip
    if "mjcf" in entry:
        try:
            return from_mjcf(source, str(entry["mjcf"]))
        except ModelError as error:
            raise ParameterError("robot.mjcf", source, str(error), where) from error
    return from_robot(robot_from_table(f"{where}: robot.file", entry["file"]), source)  # type: ignore[arg-type]


def robot_entry(robot: ScenarioRobot) -> dict[str, object]:
    """The robot as a scenario stores it in a bundle: its MJCF text, or its robot file's table
    (a robot file's twin is written from the robot again when read back)."""
    if robot.robot_file:
        return {"source": robot.source, "file": robot_table(robot.robot)}
    return {"source": robot.source, "mjcf": robot.mjcf_xml}


def adjusted(where: str, robot: ScenarioRobot, mu: object | None,
             overrides: Mapping[str, object]) -> ScenarioRobot:  # fmt: skip
    """The robot with a scenario's ``mu`` and ``[scenario.parameters]`` applied (a robot file's
    only: an MJCF runs as written, ``ParameterError`` naming the key)."""
    if mu is None and not overrides:
        return robot
    if not robot.robot_file:
        key = "mu" if mu is not None else f"parameters.{next(iter(overrides))}"
        raise ParameterError(key, mu if mu is not None else next(iter(overrides.values())),
                             "not set on an MJCF robot: the twin runs the file as written "
                             "(edit it, or import it into a robot file)", where)  # fmt: skip
    changed = robot.robot
    if mu is not None:
        contact = changed.contact
        friction = (mu, *contact.friction[1:])
        changed = _replaced(where, "mu", changed, contact=dataclasses.replace(
            contact, friction=friction))  # type: ignore[arg-type]
    for key, value in overrides.items():
        changed = _with_parameter(where, changed, key, value)
    return from_robot(changed, robot.source)


def _with_parameter(where: str, robot: Robot, key: str, value: object) -> Robot:
    """One ``[scenario.parameters]`` key applied to a robot file's robot (``ROBOT_FIELDS``)."""
    field = f"parameters.{key}"
    if key not in ROBOT_FIELDS:
        allowed = ("one of " + ", ".join(ROBOT_FIELDS) + " with a robot (the others are sums "
                   "of its parts: edit its robot file)")  # fmt: skip
        raise ParameterError(field, value, allowed, where)
    a = robot.actuator
    if key in ("inductance_H", "resistance_ohm", "motor_constant_Nm_per_A") and a.kind != "dcmotor":
        raise ParameterError(field, value, f"not set: the robot's actuators are {a.kind}s, not "
                             "DC motors", where)  # fmt: skip
    number = float(value)  # type: ignore[arg-type]
    if key == "wheel_radius_m":
        return _replaced(where, field, robot, wheel=dataclasses.replace(robot.wheel,
                                                                        radius_m=number))
    if key in ("half_axle_m", "gravity_m_s2"):
        name = "half_track_m" if key == "half_axle_m" else key
        return _replaced(where, field, robot, **{name: number})
    if key == "viscous_friction_Nm_s_per_rad":
        changes = {"damping_Nm_s_per_rad": number}
    elif key == "rotor_inertia_kg_m2":
        changes = {"armature_kg_m2": number - robot.wheel.spin_inertia_kg_m2}
    elif key == "inductance_H":
        changes = {"inductance_H": number}
    elif key == "resistance_ohm":
        changes = {"resistance_ohm": number}
    else:
        changes = {"motor_constant_Nm_per_A": number / abs(a.gear)}
    try:
        actuator = dataclasses.replace(a, **changes)
    except ParameterError as error:
        raise ParameterError(field, value, f"{error.allowed} ({ROBOT_FIELDS[key]})",
                             where) from error  # fmt: skip
    return _replaced(where, field, robot, actuator=actuator)


def _replaced(where: str, field: str, robot: Robot, **changes: object) -> Robot:
    try:
        return dataclasses.replace(robot, **changes)  # type: ignore[arg-type]
    except ParameterError as error:
        raise ParameterError(field, error.value, error.allowed, where) from error


def scenario_robot(where: str, table: Mapping[str, object],
                   base_dir: Path | None) -> ScenarioRobot | None:  # fmt: skip
    """The robot of a scenario's table (its ``robot`` key, with its ``mu`` and
    ``[scenario.parameters]`` applied: ``adjusted``), or None without one."""
    if "robot" not in table:
        return None
    robot = load_robot(where, table["robot"], base_dir)
    return adjusted(where, robot, table.get("mu"), table.get("parameters", {}))  # type: ignore[arg-type]
