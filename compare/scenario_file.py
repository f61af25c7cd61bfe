"""Scenario files: TOML in, validated ``Scenario`` records out.

A scenario file holds one or more ``[[scenario]]`` tables (a TOML array of tables), each mapped
onto ``ddxval.scenario.Scenario``::

    [[scenario]]
    name = "paper_10_15"                  # required: letters, digits, '_' and '-'
    description = "U1 = 10 V, U2 = 15 V"  # optional, one sentence for reports
    duration_s = 20.0                     # required, 0 < duration_s <= 3600
    sample_period_s = 0.01                # optional (0.01): a whole number of MuJoCo timesteps
    mu = 0.6                              # optional (0.6): wheel-ground friction coefficient
    left_voltage = { type = "constant", voltage_V = 10.0 }   # required, U1(t)
    right_voltage = { type = "step", before_V = 0.0, after_V = 15.0, time_s = 0.5 }  # U2(t)

    [scenario.parameters]                 # optional RobotParameters overrides (not mu)
    mass_kg = 5.0

    [scenario.reference]                  # optional ReferenceOptions
    contact_law = "coulomb"               # paper | coulomb | rigid
    slip_scale_m_s = 0.01
    method = "LSODA"
    rtol = 1e-8
    atol = 1e-10

    [scenario.mujoco]                     # optional MujocoOptions
    variant = "planar"                    # planar | free
    casters = 2
    wheel_geometry = "sphere"             # sphere | cylinder
    timestep_s = 0.001
    integrator = "implicitfast"           # euler | implicit | implicitfast | rk4
    solref = [0.02, 1.0]
    solimp = [0.9, 0.95, 0.001, 0.5, 2.0]
    impratio = 1.0
    noslip_iterations = 0

Voltage profiles (``ddxval.voltage``), chosen by ``type``:
``constant`` (voltage_V), ``step`` (before_V, after_V, time_s), ``ramp`` (start_V, end_V,
start_s, end_s), ``table`` (times_s, voltages_V: equal-length arrays, times strictly
increasing), ``sine`` (offset_V, amplitude_V, frequency_Hz, optional phase_rad). Every time at
which a profile changes must lie within the run, [0, duration_s].

Every key of every table is checked; an unknown or missing key, a value of the wrong type or out
of range raises ``ParameterError`` naming the file, the scenario, the field and what is allowed.
The whole file is validated before any scenario is returned.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TypeVar

from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.scenario import MujocoOptions, ReferenceOptions, Scenario
from ddxval.voltage import Constant, PiecewiseLinear, Ramp, Sine, Step, VoltageProfile

BUILTIN_DIR = Path(__file__).with_name("scenarios")
"""The built-in suite: every ``*.toml`` here, read in file-name order."""

T = TypeVar("T")
Kind = tuple[str, Callable[[object], bool]]
"""A TOML value kind: its description for error messages and a test."""


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


NUMBER: Kind = ("a number", _is_number)
INTEGER: Kind = ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool))
STRING: Kind = ("a string", lambda v: isinstance(v, str))
TABLE: Kind = ("a table", lambda v: isinstance(v, dict))
NUMBERS: Kind = (
    "an array of numbers",
    lambda v: isinstance(v, list) and all(_is_number(x) for x in v),
)

SCENARIO_KEYS: dict[str, Kind] = {
    "name": STRING,
    "description": STRING,
    "duration_s": NUMBER,
    "sample_period_s": NUMBER,
    "mu": NUMBER,
    "left_voltage": TABLE,
    "right_voltage": TABLE,
    "parameters": TABLE,
    "reference": TABLE,
    "mujoco": TABLE,
}
REQUIRED_SCENARIO_KEYS: tuple[str, ...] = ("name", "duration_s", "left_voltage", "right_voltage")

PARAMETER_KEYS: dict[str, Kind] = {
    f.name: NUMBER for f in dataclasses.fields(RobotParameters) if f.name != "friction_coefficient"
}
"""RobotParameters fields a file may override; mu is set by the top-level ``mu`` key only."""

REFERENCE_KEYS: dict[str, Kind] = {
    "contact_law": STRING,
    "slip_scale_m_s": NUMBER,
    "method": STRING,
    "rtol": NUMBER,
    "atol": NUMBER,
}
MUJOCO_KEYS: dict[str, Kind] = {
    "variant": STRING,
    "casters": INTEGER,
    "wheel_geometry": STRING,
    "timestep_s": NUMBER,
    "integrator": STRING,
    "solref": NUMBERS,
    "solimp": NUMBERS,
    "impratio": NUMBER,
    "noslip_iterations": INTEGER,
}

VOLTAGE_TYPES: dict[str, tuple[Callable[..., VoltageProfile], tuple[str, ...], tuple[str, ...]]] = {
    "constant": (Constant, ("voltage_V",), ()),
    "step": (Step, ("before_V", "after_V", "time_s"), ()),
    "ramp": (Ramp, ("start_V", "end_V", "start_s", "end_s"), ()),
    "table": (PiecewiseLinear, ("times_s", "voltages_V"), ()),
    "sine": (Sine, ("offset_V", "amplitude_V", "frequency_Hz"), ("phase_rad",)),
}
"""Voltage profile ``type`` -> (constructor, required keys, optional keys)."""

VOLTAGE_KINDS: dict[str, Kind] = {"times_s": NUMBERS, "voltages_V": NUMBERS}
"""Kinds of voltage keys that are not a single number."""


def _check_keys(
    where: str,
    section: str,
    table: Mapping[str, object],
    kinds: Mapping[str, Kind],
    required: tuple[str, ...] = (),
) -> None:
    """Unknown keys, missing required keys and values of the wrong kind raise ParameterError."""
    prefix = f"{section}." if section else ""
    allowed = ", ".join(kinds)
    for key, value in table.items():
        if key not in kinds:
            raise ParameterError(f"{prefix}{key}", value, f"a known key: {allowed}", where)
        description, is_kind = kinds[key]
        if not is_kind(value):
            raise ParameterError(f"{prefix}{key}", value, description, where)
    for key in required:
        if key not in table:
            raise ParameterError(f"{prefix}{key}", None, f"{kinds[key][0]} (required key)", where)


def _build(where: str, section: str, build: Callable[..., T], **arguments: object) -> T:
    """``build(**arguments)``, its ParameterError restated with the file, scenario and section."""
    try:
        return build(**arguments)
    except ParameterError as error:
        field = f"{section}.{error.field}" if section else error.field
        raise ParameterError(field, error.value, error.allowed, where) from error


def _voltage(where: str, section: str, table: dict[str, object]) -> VoltageProfile:
    kind = table.get("type")
    if kind not in VOLTAGE_TYPES:
        allowed = "one of " + ", ".join(map(repr, VOLTAGE_TYPES))
        raise ParameterError(f"{section}.type", kind, allowed, where)
    build, required, optional = VOLTAGE_TYPES[kind]
    kinds = {"type": STRING} | {key: VOLTAGE_KINDS.get(key, NUMBER) for key in required + optional}
    _check_keys(where, section, table, kinds, required)
    arguments = {key: value for key, value in table.items() if key != "type"}
    return _build(where, section, build, **arguments)


def _scenario(where: str, table: dict[str, object]) -> Scenario:
    _check_keys(where, "", table, SCENARIO_KEYS, REQUIRED_SCENARIO_KEYS)
    sections = {key: table.get(key, {}) for key in ("parameters", "reference", "mujoco")}
    if "friction_coefficient" in sections["parameters"]:
        value = sections["parameters"]["friction_coefficient"]
        allowed = "not here: set the scenario's top-level mu key"
        raise ParameterError("parameters.friction_coefficient", value, allowed, where)
    _check_keys(where, "parameters", sections["parameters"], PARAMETER_KEYS)
    _check_keys(where, "reference", sections["reference"], REFERENCE_KEYS)
    _check_keys(where, "mujoco", sections["mujoco"], MUJOCO_KEYS)
    voltages = {
        side: _voltage(where, side, table[side]) for side in ("left_voltage", "right_voltage")
    }
    parameters = _build(where, "parameters", PAPER_PARAMETERS.replace, **sections["parameters"])
    mu = table.get("mu", PAPER_PARAMETERS.friction_coefficient)
    try:
        parameters = parameters.replace(friction_coefficient=mu)
    except ParameterError as error:
        raise ParameterError("mu", mu, error.allowed, where) from error
    scenario = _build(
        where,
        "",
        Scenario,
        name=table["name"],
        description=table.get("description", ""),
        duration_s=table["duration_s"],
        sample_period_s=table.get("sample_period_s", 0.01),
        parameters=parameters,
        reference=_build(where, "reference", ReferenceOptions, **sections["reference"]),
        mujoco=_build(where, "mujoco", MujocoOptions, **sections["mujoco"]),
        **voltages,
    )
    _check_timing(where, scenario)
    return scenario


def _check_timing(where: str, scenario: Scenario) -> None:
    """Voltage changes inside the run; output samples on whole MuJoCo steps."""
    for side in ("left_voltage", "right_voltage"):
        for time_s in getattr(scenario, side).breakpoints_s:
            if time_s > scenario.duration_s:
                allowed = f"<= duration_s = {scenario.duration_s} (a later change never acts)"
                raise ParameterError(f"{side} change time", time_s, allowed, where)
    steps = scenario.sample_period_s / scenario.mujoco.timestep_s
    if abs(steps - round(steps)) > 1e-9 * steps:
        allowed = (
            f"a whole multiple of mujoco.timestep_s = {scenario.mujoco.timestep_s} "
            "(MuJoCo's state exists only after whole steps)"
        )
        raise ParameterError("sample_period_s", scenario.sample_period_s, allowed, where)


def _label(index: int, table: dict[str, object]) -> str:
    name = table.get("name")
    return f"scenario {name!r}" if isinstance(name, str) else f"scenario #{index + 1}"


def load_scenario_file(path: str | Path) -> list[Scenario]:
    """Every scenario of a TOML scenario file, in file order, all validated.

    Raises:
        ParameterError: naming the file, the scenario and the field, for invalid TOML, an unknown
            or missing key, a wrong value, or two scenarios with one name.
    """
    path = Path(path)
    try:
        document = tomllib.loads(path.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as error:
        raise ParameterError("TOML syntax", str(error), "valid TOML 1.0", str(path)) from error
    tables = document.get("scenario")
    unknown = sorted(set(document) - {"scenario"})
    if unknown:
        allowed = "only [[scenario]] tables at the top level"
        raise ParameterError(unknown[0], document[unknown[0]], allowed, str(path))
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        allowed = "one or more [[scenario]] tables (a TOML array of tables)"
        raise ParameterError("scenario", tables, allowed, str(path))
    scenarios = [_scenario(f"{path}: {_label(i, t)}", t) for i, t in enumerate(tables)]
    _check_unique(scenarios, str(path))
    return scenarios


def _check_unique(scenarios: list[Scenario], where: str) -> None:
    seen: set[str] = set()
    for scenario in scenarios:
        if scenario.name in seen:
            raise ParameterError("name", scenario.name, "a name not used before", where)
        seen.add(scenario.name)


def builtin_scenarios() -> list[Scenario]:
    """The built-in suite: every scenario of ``compare/scenarios/*.toml``, in file-name order."""
    scenarios = [s for path in sorted(BUILTIN_DIR.glob("*.toml")) for s in load_scenario_file(path)]
    _check_unique(scenarios, str(BUILTIN_DIR))
    return scenarios


def scenario_names() -> list[str]:
    """Names of the built-in scenarios, in suite order."""
    return [scenario.name for scenario in builtin_scenarios()]


def builtin_scenario(name: str) -> Scenario:
    """One built-in scenario by name.

    Raises:
        ParameterError: if no built-in scenario has that name (the known names are listed).
    """
    scenarios = {scenario.name: scenario for scenario in builtin_scenarios()}
    if name not in scenarios:
        raise ParameterError("name", name, "one of " + ", ".join(scenarios), "built-in scenarios")
    return scenarios[name]
