"""Robot files: a ``ddxval.robot_file.Robot`` as TOML, written with where each number came from,
and read back with every key checked::

    name = "turtle"                       # the model's name
    source = "turtle.xml"                 # the MJCF it was read from ("" for none)
    chassis_joint = "free"                # free | planar
    half_track_m = 0.08                   # l: half the distance between the wheel centres
    gravity_m_s2 = 9.81
    left_direction = 1                    # +1: a positive control drives the wheel forward
    right_direction = -1

    [chassis]                             # every body welded to the chassis
    mass_kg = 1.2
    centre_of_mass_m = [-0.02, 0.0, 0.03] # robot frame: x forward, y left, z up, axle midpoint
    inertia_kg_m2 = [[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.02]]  # about it

    [wheel]
    shape = "cylinder"                    # sphere | cylinder | capsule | ellipsoid
    radius_m = 0.033
    width_m = 0.018
    mass_kg = 0.05
    spin_inertia_kg_m2 = 2.7e-5
    diameter_inertia_kg_m2 = 1.5e-5

    [actuator]
    kind = "velocity"                     # dcmotor | motor | velocity
    gear = 1.0
    gain = 2.0                            # motor, velocity (kv)
    damping_gain_Nm_s_per_rad = 2.0       # velocity (kv)
    resistance_ohm = 0.0                  # dcmotor: R, k, L
    motor_constant_Nm_per_A = 0.0
    inductance_H = 0.0
    control_range = [-6.0, 6.0]           # optional: MuJoCo's ctrlrange where ctrllimited
    force_range = [-1.5, 1.5]             # optional: its forcerange where forcelimited
    armature_kg_m2 = 0.0
    damping_Nm_s_per_rad = 0.0

    [contact]                             # the wheel-floor contact, as MuJoCo combines it
    friction = [1.0, 0.005, 0.0001]
    condim = 3
    solref = [0.02, 1.0]
    solimp = [0.9, 0.95, 0.001, 0.5, 2.0]

    [[casters]]                           # optional, any number
    kind = "ball"                         # support | ball
    position_m = [-0.1, 0.0, -0.023]
    radius_m = 0.01
    mass_kg = 0.005
    inertia_kg_m2 = 2e-7
    friction_coefficient = 1.0            # a ball's contact with the floor (a support's: 0)

    [mujoco]                              # the file's MuJoCo options (the twin's option names)
    timestep_s = 0.002
    integrator = "euler"

A bad file is refused whole, naming the file, the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path

from ddxval.compare.inputs.reading import read_toml
from ddxval.compare.inputs.toml_kinds import (
    NUMBER,
    NUMBERS,
    STRING,
    TABLE,
    Kind,
    check_keys,
)
from ddxval.compare.simulators import registered
from ddxval.errors import ParameterError
from ddxval.robot_file import Actuator, Caster, Contact, Robot, Wheel

TWIN = "mujoco"
"""The simulator whose options a robot file's ``[mujoco]`` table holds."""

TOP_KEYS: dict[str, Kind] = {
    "name": STRING,
    "source": STRING,
    "chassis_joint": STRING,
    "half_track_m": NUMBER,
    "gravity_m_s2": NUMBER,
    "left_direction": NUMBER,
    "right_direction": NUMBER,
    "chassis": TABLE,
    "wheel": TABLE,
    "actuator": TABLE,
    "contact": TABLE,
    "casters": ("an array of tables",
                lambda v: isinstance(v, list) and all(isinstance(x, dict) for x in v)),
    "mujoco": TABLE,
}
REQUIRED_TOP = ("name", "chassis_joint", "half_track_m", "chassis", "wheel", "actuator",
                "contact")  # fmt: skip
MATRIX: Kind = (
    "three arrays of three finite numbers",
    lambda v: isinstance(v, list) and len(v) == 3 and all(NUMBERS[1](r) and len(r) == 3 for r in v),
)
CHASSIS_KEYS: dict[str, Kind] = {"mass_kg": NUMBER, "centre_of_mass_m": NUMBERS,
                                 "inertia_kg_m2": MATRIX}  # fmt: skip
TABLE_FIELDS = {"chassis": "chassis_", "wheel": "", "actuator": "", "contact": ""}


def _kinds_of(record: type) -> dict[str, Kind]:
    """The TOML kind of each field of a record (numbers, strings, arrays, an optional range)."""
    kinds: dict[str, Kind] = {}
    for f in dataclasses.fields(record):
        default = f.default
        text = isinstance(default, str) or f.name in ("kind", "shape")
        arrays = f.name in ("friction", "solref", "solimp", "position_m", "control_range",
                            "force_range")  # fmt: skip
        kinds[f.name] = STRING if text else NUMBERS if arrays else NUMBER
    return kinds


def robot_toml(robot: Robot, sources: Mapping[str, str]) -> str:
    """The robot file of ``robot``, each number's comment saying where it was read
    (``sources``: robot file key -> where, ``ddxval.mjcf.importer.ImportedRobot.sources``)."""
    lines = [
        f"# ddxval robot file: {robot.name}, read by ddxval import-mjcf from {robot.source}",
        "# SI units. The robot's frame: origin at the axle midpoint (half-way between the wheel",
        "# centres), x forward, y to the left, z up. Each comment says where a number was read.",
        "",
    ]
    top = _top_level(robot)
    drive = "the sign of a positive control's drive, by the joint's axis and the gear"
    top_sources = {"chassis_joint": sources.get("chassis.joint", ""),
                   "left_direction": drive, "right_direction": drive}  # fmt: skip
    lines += [_line(key, value, top_sources.get(key, sources.get(key, ""))) for key, value
              in top.items()]  # fmt: skip
    chassis = {"mass_kg": robot.chassis_mass_kg,
               "centre_of_mass_m": list(robot.chassis_centre_of_mass_m),
               "inertia_kg_m2": [list(row) for row in robot.chassis_inertia_kg_m2]}  # fmt: skip
    lines += _table("chassis", chassis, sources)
    for name in ("wheel", "actuator", "contact"):
        record = getattr(robot, name)
        values = {f.name: _plain(getattr(record, f.name)) for f in dataclasses.fields(record)}
        lines += _table(name, {k: v for k, v in values.items() if v is not None}, sources)
    for index, caster in enumerate(robot.casters):
        values = {f.name: _plain(getattr(caster, f.name)) for f in dataclasses.fields(caster)}
        lines += ["", "[[casters]]" + _comment(sources.get(f"casters[{index}]", ""))]
        lines += [_line(key, value, sources.get(f"casters[{index}].{key}", ""))
                  for key, value in values.items()]  # fmt: skip
    lines += _table("mujoco", dict(robot.mujoco), {f"mujoco.{k}": "option" for k in robot.mujoco})
    return "\n".join(lines) + "\n"


def _top_level(robot: Robot) -> dict[str, object]:
    """The robot file's keys outside its tables."""
    return {"name": robot.name, "source": robot.source, "chassis_joint": robot.chassis_joint,
            "half_track_m": robot.half_track_m, "gravity_m_s2": robot.gravity_m_s2,
            "left_direction": robot.left_direction, "right_direction": robot.right_direction}


def _plain(value: object) -> object:
    return list(value) if isinstance(value, tuple) else value


def _table(name: str, values: Mapping[str, object], sources: Mapping[str, str]) -> list[str]:
    lines = ["", f"[{name}]"]
    lines += [_line(key, value, sources.get(f"{name}.{key}", "")) for key, value in
              values.items()]  # fmt: skip
    return lines


def _line(key: str, value: object, source: str) -> str:
    return f"{key} = {_value(value)}{_comment(source)}"


def _comment(source: str) -> str:
    return f"  # {source}" if source else ""


def _value(value: object) -> str:
    """TOML text of a value, numbers written to read back exactly (repr)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"no TOML text for {value!r} in a robot file")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    raise TypeError(f"no TOML text for {value!r}")


def load_robot_file(path: str | Path) -> Robot:
    """The robot of a robot file (module docstring), every key checked; ``ParameterError``
    naming the file, the key and what is allowed."""
    path = Path(path)
    return robot_from_table(str(path), read_toml(path, "robot"))


def robot_table(robot: Robot) -> dict[str, object]:
    """The robot as its robot file's table (``robot_from_table`` reads it back equal): how a
    scenario stores a robot file's robot in a results bundle."""
    table: dict[str, object] = {
        **_top_level(robot),
        "chassis": {"mass_kg": robot.chassis_mass_kg,
                    "centre_of_mass_m": list(robot.chassis_centre_of_mass_m),
                    "inertia_kg_m2": [list(row) for row in robot.chassis_inertia_kg_m2]},
    }  # fmt: skip
    for name in ("wheel", "actuator", "contact"):
        record = getattr(robot, name)
        values = {f.name: _plain(getattr(record, f.name)) for f in dataclasses.fields(record)}
        table[name] = {k: v for k, v in values.items() if v is not None}
    if robot.casters:
        table["casters"] = [{f.name: _plain(getattr(c, f.name)) for f in dataclasses.fields(c)}
                            for c in robot.casters]  # fmt: skip
    table["mujoco"] = dict(robot.mujoco)
    return table


def robot_from_table(where: str, table: Mapping[str, object]) -> Robot:
    """The robot of a robot file's table, every key checked (``load_robot_file``)."""
    check_keys(where, "", table, TOP_KEYS, REQUIRED_TOP)
    sections = {}
    for name, record in (("wheel", Wheel), ("actuator", Actuator), ("contact", Contact)):
        kinds = _kinds_of(record)
        required = tuple(f.name for f in dataclasses.fields(record)
                         if f.default is dataclasses.MISSING)  # fmt: skip
        check_keys(where, name, table[name], kinds, required)
        sections[name] = _build(where, name, record, table[name])
    check_keys(where, "chassis", table["chassis"], CHASSIS_KEYS, tuple(CHASSIS_KEYS))
    casters = []
    for index, caster in enumerate(table.get("casters", [])):
        section = f"casters[{index}]"
        kinds = _kinds_of(Caster)
        check_keys(where, section, caster, kinds, ("kind", "position_m", "radius_m"))
        casters.append(_build(where, section, Caster, caster))
    mujoco = dict(table.get("mujoco", {}))
    try:
        registered()[TWIN].options_type(**mujoco)
    except (TypeError, ParameterError) as error:
        raise ParameterError("mujoco", mujoco, f"the twin's options ({error})", where) from error
    chassis = table["chassis"]
    arguments = {key: table[key] for key in ("name", "source", "chassis_joint", "half_track_m",
                                             "gravity_m_s2", "left_direction", "right_direction")
                 if key in table}  # fmt: skip
    for key in ("left_direction", "right_direction"):
        if key in arguments and float(arguments[key]).is_integer():  # type: ignore[arg-type]
            arguments[key] = int(arguments[key])  # type: ignore[arg-type]
    return _build(where, "", Robot, {
        **arguments,
        "chassis_mass_kg": chassis["mass_kg"],
        "chassis_centre_of_mass_m": tuple(chassis["centre_of_mass_m"]),
        "chassis_inertia_kg_m2": tuple(tuple(row) for row in chassis["inertia_kg_m2"]),
        "casters": tuple(casters),
        "mujoco": mujoco,
        **sections,
    })


def _build(where: str, section: str, record: type, values: Mapping[str, object]) -> object:
    arguments = {key: tuple(value) if isinstance(value, list) and key != "casters" else value
                 for key, value in values.items()}  # fmt: skip
    try:
        return record(**arguments)
    except ParameterError as error:
        field = f"{section}.{error.field}" if section else error.field
        raise ParameterError(field, error.value, error.allowed, where) from error
