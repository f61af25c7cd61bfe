"""Scenario files: TOML in, validated ``Scenario`` records out (and back, for results bundles).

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
    budget = "check"                      # optional: explain its divergence step by step; "check":
                                          # CI requires the budget to close, "report": shown only
    group = "paper_mu_sweep"              # optional: scenarios sharing a group form one finding
    baseline = "coulomb_10_15"            # optional: the scenario this one changes one thing of
    paper_figures = [5, 6]                # optional: the seed paper's figures it reproduces

    [scenario.parameters]                 # optional RobotParameters overrides (not mu)
    mass_kg = 5.0

    [scenario.reference]                  # optional: the bond-graph reference's options
    contact_law = "coulomb"               # paper | coulomb | rigid | soft
    slip_scale_m_s = 0.01
    soft_effects = ["rolling_radius", "side_slip", "contact_inertia", "friction_cone",
                    "normal_dynamics"]    # soft law only (the default: all)
    bounce_speed_m_s = 1e-4               # soft law with normal_dynamics
    method = "LSODA"
    rtol = 1e-8
    atol = 1e-10
    wheel_load_N = 0.0                    # soft law: a wheel's rest load and its contact's A,
    wheel_inverse_inertia_1_kg = 0.0      #   0: the planar twin's (m g / 2, 1/m + l^2/(3 Iz))
    roll_lever_m = 0.0                    # soft law with a wheel load: the roll load transfer's
    wheel_spin_inertia_kg_m2 = 0.0        #   CM height and wheel spin inertia (0: no roll)
    cm_ahead_of_axle_m = 0.0              # the centre of mass ahead of the axle (not cone law)
    yaw_inertia_kg_m2 = 0.0               # Iz about the centre of mass (0: the parameters')
    sink_lag_s = 0.0                      # with a roll transfer: the sinks' lag behind the loads
    lever_rate = true                     # false (with a lag): contact inertia on rho dw/dt alone
    load_following_creep = false          # with a lag: creep, contact mass at each wheel's load
    roll_heave_1_N = 0.0                  # with a roll transfer: each wheel's k_h dN^2 more
    pitch_arm_m = 0.0                     # with a lag: the pitch load transfer's caster arm
    roll_lateral_force = false            # with the load-following creep: F_lat from the rows
    caster_rolling_masses_kg = []         # with a wheel load: ball casters' I_b / r_b^2, kg,
    caster_centres_ahead_m = []           #   at their centres ahead of the axle, m
    ball_creep = false                    # soft law with side-slip and balls: their contacts' creep
    ball_rolling_radius_m = 0.0           # one creeping ball on the attitude's caster: its rest
                                          #   rolling radius (0: its rolling mass fixed)
    attitude = false                      # with a lag: the chassis' pitch and roll move its CM,
    cm_height_m = 0.0                     #   L above the axle; on one caster its arm, its sink's
    caster_arm_m = 0.0                    #   slope and half curvature in its load
    caster_sink_slope_m_per_N = 0.0
    caster_sink_curve_m_per_N2 = 0.0
    contact_offsets_m = [0.0]             # soft law: each wheel's contact points, offsets along
                                          #   the axle, m ([-0.01, 0.01]: a cylinder's two ends)
    torsional_friction_m = 0.0            # soft law, planar: MuJoCo's torsional row (0: none)
    rolling_friction_m = 0.0              # soft law, planar: MuJoCo's rolling row (0: none)
    noslip = false                        # soft law, planar: hard friction rows (MuJoCo noslip)

    [scenario.reference.soft]             # optional, soft law: the MuJoCo settings it reproduces
    solref = [0.02, 1.0]                  # default: those of this scenario's [scenario.mujoco]
    solimp = [0.9, 0.95, 0.001, 0.5, 2.0]
    impratio = 1.0
    timestep_s = 0.001
    cone = "elliptic"                     # elliptic | pyramidal

    [scenario.mujoco]                     # optional: the MuJoCo twin's options
    variant = "planar"                    # planar | free
    casters = 2
    wheel_geometry = "sphere"             # sphere | cylinder | capsule | ellipsoid
    timestep_s = 0.001
    integrator = "implicitfast"           # euler | implicit | implicitfast | rk4
    solref = [0.02, 1.0]
    solimp = [0.9, 0.95, 0.001, 0.5, 2.0]
    impratio = 1.0
    cone = "elliptic"                     # elliptic | pyramidal (MuJoCo's own default)
    condim = 3                            # 3 | 4 (torsional friction too) | 6 (and rolling)
    torsional_friction_m = 0.005          # the wheels' friction[1] (condim 4 and 6)
    rolling_friction_m = 0.0001           # the wheels' friction[2] (condim 6)
    solver = "newton"                     # newton | cg | pgs
    iterations = 100                      # the solver's iteration cap
    ls_iterations = 50                    # its line search's cap (newton, cg)
    noslip_iterations = 0                 # noslip's sweeps over the friction rows (0: off)
    noslip_tolerance = 1e-6               # they stop once a sweep improves less than this
    tolerance = 1e-8                      # Newton stops early below this; 0: exact

A table named after any other registered simulator (``ddxval.compare.simulators``) holds that
simulator's options, checked against the fields of its options record the same way.

Voltage profiles (``ddxval.voltage``), chosen by ``type``:
``constant`` (voltage_V), ``step`` (before_V, after_V, time_s), ``ramp`` (start_V, end_V,
start_s, end_s), ``table`` (times_s, voltages_V: equal-length arrays, times strictly
increasing), ``sine`` (offset_V, amplitude_V, frequency_Hz, optional phase_rad). Every time at
which a profile changes must lie within the run, [0, duration_s].

A scenario with ``budget = "check"`` whose twin has a setting no budget step models yet is
refused, naming the setting: its budget could not close.

Every key of every table is checked; an unknown or missing key, a value of the wrong type or out
of range raises ``ParameterError`` naming the file, the scenario, the field and what is allowed.
The whole file is validated before any scenario is returned; a ``baseline`` must name a
scenario of the same file (or of the built-in suite, for the built-in files).

``scenario_table`` turns a scenario back into such a table (a dict), and ``scenario_from_table``
reads one with the same checks: results bundles store their scenarios that way.
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import types
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal, TypeVar

from ddxval.compare.analysis.budget import unexplained_settings
from ddxval.compare.analysis.matching import with_twin_soft_default
from ddxval.compare.analysis.user_robot import ROBOT_GEOMETRY, twin_options
from ddxval.compare.analysis.user_robot import reference_options as robot_reference_options
from ddxval.compare.inputs.commands import as_voltage_table, command_key, command_table
from ddxval.compare.inputs.reading import read_toml
from ddxval.compare.inputs.robot_key import robot_entry, scenario_robot
from ddxval.compare.inputs.toml_kinds import (
    BOOLEAN,
    INTEGER,
    NUMBER,
    NUMBERS,
    STRING,
    STRINGS,
    TABLE,
    Kind,
    check_keys,
)
from ddxval.compare.simulators import HOW_TO_LOAD, REFERENCE, TWIN, registered
from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.scenario import Scenario
from ddxval.scenario_robot import ScenarioRobot
from ddxval.voltage import Constant, PiecewiseLinear, Ramp, Sine, Step, VoltageProfile

BUILTIN_DIR = Path(__file__).with_name("scenarios")
"""The built-in suite: every ``*.toml`` here, read in file-name order."""

T = TypeVar("T")
SCENARIO_KEYS: dict[str, Kind] = {
    "name": STRING,
    "description": STRING,
    "duration_s": NUMBER,
    "sample_period_s": NUMBER,
    "mu": NUMBER,
    "left_voltage": TABLE,
    "right_voltage": TABLE,
    "left_command": TABLE,
    "right_command": TABLE,
    "robot": ("a file name, or a stored robot's table",
              lambda v: isinstance(v, str) or isinstance(v, dict)),
    "parameters": TABLE,
    "budget": STRING,
    "group": STRING,
    "baseline": STRING,
    "paper_figures": (
        "an array of integers",
        lambda v: (
            isinstance(v, list) and all(isinstance(x, int) and not isinstance(x, bool) for x in v)
        ),
    ),
}
"""Top-level keys of a scenario table besides the simulators' option tables."""
REQUIRED_SCENARIO_KEYS: tuple[str, ...] = ("name", "duration_s")
"""Besides one of ``left_voltage`` and ``left_command``, and of the right ones (``_command``)."""

PARAMETER_KEYS: dict[str, Kind] = {
    f.name: NUMBER for f in dataclasses.fields(RobotParameters) if f.name != "friction_coefficient"
}
"""RobotParameters fields a file may override; mu is set by the top-level ``mu`` key only."""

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


def _build(where: str, section: str, build: Callable[..., T], **arguments: object) -> T:
    """``build(**arguments)``, its ParameterError restated with the file, scenario and section."""
    try:
        return build(**arguments)
    except ParameterError as error:
        field = f"{section}.{error.field}" if section else error.field
        raise ParameterError(field, error.value, error.allowed, where) from error


def _robot_options(where: str, table: dict[str, object], robot: ScenarioRobot,
                   options: dict[str, object]) -> dict[str, object]:  # fmt: skip
    """The twin's and the reference's options on a robot: the robot's own, where the
    scenario's tables set none (``twin_options``, ``robot_reference_options``)."""
    simulators = registered()
    given = _option_arguments(where, TWIN, simulators[TWIN].options_type,
                              table.get(TWIN, {}))  # type: ignore[arg-type]  # fmt: skip
    configured = options.get(REFERENCE, simulators[REFERENCE].options_type())
    twin = _build(where, TWIN, twin_options, robot=robot.robot, given=given)
    return {
        TWIN: twin,
        REFERENCE: _build(where, REFERENCE, robot_reference_options, robot=robot.robot,
                          options=configured, given=table.get(REFERENCE, {}), twin=twin),
    }


def _command(where: str, side: str, table: dict[str, object],
             robot: ScenarioRobot | None) -> VoltageProfile:  # fmt: skip
    """One side's profile: its ``<side>_voltage`` (a DC motor's, in V) or its ``<side>_command``
    (unit-free keys, ``commands``), exactly one of them."""
    voltage, command = f"{side}_voltage", f"{side}_command"
    if voltage not in table and command not in table:
        allowed = f"a table (required key), or {command} in the actuator's own unit"
        raise ParameterError(voltage, None, allowed, where)
    if voltage in table and command in table:
        allowed = f"exactly one of {voltage} (V) and {command} (the actuator's own unit)"
        raise ParameterError(voltage, table[voltage], allowed, where)
    if voltage in table:
        if robot is not None and robot.robot.actuator.kind != "dcmotor":
            unit = robot.robot.actuator.command_unit
            allowed = (f"{command}: the robot's actuators are {robot.robot.actuator.kind}s, "
                       f"commanded in {unit}, not V")  # fmt: skip
            raise ParameterError(voltage, table[voltage], allowed, where)
        return _voltage(where, voltage, table[voltage])  # type: ignore[arg-type]
    given = table[command]
    try:
        return _voltage(where, command, as_voltage_table(given))  # type: ignore[arg-type]
    except ParameterError as error:
        kind = given.get("type")  # type: ignore[union-attr]
        raise ParameterError(command_key(error.field, kind), error.value, error.allowed.replace(
            "_V", ""), where) from error  # fmt: skip


def _voltage(where: str, section: str, table: dict[str, object]) -> VoltageProfile:
    kind = table.get("type")
    if kind not in VOLTAGE_TYPES:
        allowed = "one of " + ", ".join(map(repr, VOLTAGE_TYPES))
        raise ParameterError(f"{section}.type", kind, allowed, where)
    build, required, optional = VOLTAGE_TYPES[kind]
    kinds = {"type": STRING} | {key: VOLTAGE_KINDS.get(key, NUMBER) for key in required + optional}
    check_keys(where, section, table, kinds, required)
    arguments = {key: value for key, value in table.items() if key != "type"}
    return _build(where, section, build, **arguments)


def kind_of(hint: object) -> Kind:
    """The TOML kind of an options field from its type annotation."""
    origin = typing.get_origin(hint)
    if hint is bool:
        return BOOLEAN
    if hint is int:
        return INTEGER
    if hint is float:
        return NUMBER
    if hint is str or origin is Literal:
        return STRING
    if origin is tuple:
        items = typing.get_args(hint)
        item = items[0] if items else float
        is_text = item is str or typing.get_origin(item) is Literal
        return STRINGS if is_text else NUMBERS
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return TABLE
    raise TypeError(f"options field type {hint!r} has no TOML form")


@functools.cache
def _fields_of(options_type: type) -> tuple[dict[str, object], dict[str, Kind]]:
    """An options record's type hints and TOML kinds by field (resolved once: resolving the
    annotations costs more than the rest of reading a scenario)."""
    hints = typing.get_type_hints(options_type)
    kinds = {f.name: kind_of(hints[f.name]) for f in dataclasses.fields(options_type)}
    return hints, kinds


def _options(where: str, section: str, options_type: type[T], table: dict[str, object]) -> T:
    """An options record from its table: every key checked, nested records read recursively."""
    return _build(where, section, options_type,
                  **_option_arguments(where, section, options_type, table))  # fmt: skip


def _option_arguments(where: str, section: str, options_type: type,
                      table: dict[str, object]) -> dict[str, object]:  # fmt: skip
    """An options record's arguments from its table (``_options``)."""
    hints, kinds = _fields_of(options_type)
    check_keys(where, section, table, kinds)
    arguments: dict[str, object] = {}
    for key, value in table.items():
        hint = hints[key]
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            arguments[key] = _options(where, f"{section}.{key}", hint, value)  # type: ignore[arg-type]
        else:
            arguments[key] = tuple(value) if isinstance(value, list) else value
    return arguments


def scenario_from_table(where: str, table: dict[str, object],
                        base_dir: Path | None = None) -> Scenario:  # fmt: skip
    """One validated scenario from its table (module docstring); errors name ``where``; a
    ``robot`` file is found relative to ``base_dir`` (the scenario file's folder)."""
    simulators = registered()
    kinds = SCENARIO_KEYS | dict.fromkeys(simulators, TABLE)
    for key, value in table.items():
        if key not in kinds and isinstance(value, dict):
            allowed = f"a known key, or the options of {HOW_TO_LOAD} ({key!r} is not)"
            raise ParameterError(key, value, allowed, where)
    check_keys(where, "", table, kinds, REQUIRED_SCENARIO_KEYS)
    overrides = table.get("parameters", {})
    if "friction_coefficient" in overrides:
        value = overrides["friction_coefficient"]
        allowed = "not here: set the scenario's top-level mu key"
        raise ParameterError("parameters.friction_coefficient", value, allowed, where)
    check_keys(where, "parameters", overrides, PARAMETER_KEYS)
    robot = scenario_robot(where, table, base_dir)
    voltages = {f"{side}_voltage": _command(where, side, table, robot)
                for side in ("left", "right")}  # fmt: skip
    if robot is None:
        parameters = _build(where, "parameters", PAPER_PARAMETERS.replace, **overrides)
        mu = table.get("mu", PAPER_PARAMETERS.friction_coefficient)
        try:
            parameters = parameters.replace(friction_coefficient=mu)
        except ParameterError as error:
            raise ParameterError("mu", mu, error.allowed, where) from error
    else:
        parameters = robot.robot.shared_parameters
    options = {
        name: _options(where, name, simulator.options_type, table[name])
        for name, simulator in simulators.items()
        if name in table and (robot is None or name != TWIN)
    }
    if robot is not None:
        options |= _robot_options(where, table, robot, options)
    scenario = _build(
        where,
        "",
        Scenario,
        name=table["name"],
        description=table.get("description", ""),
        duration_s=table["duration_s"],
        sample_period_s=table.get("sample_period_s", 0.01),
        parameters=parameters,
        options=options,
        budget=table.get("budget", ""),
        group=table.get("group", ""),
        baseline=table.get("baseline", ""),
        paper_figures=tuple(table.get("paper_figures", ())),
        robot=robot,
        **voltages,
    )
    reference_table = table.get(REFERENCE, {})
    soft_given = isinstance(reference_table, dict) and "soft" in reference_table
    scenario = with_twin_soft_default(scenario, soft_given)
    _check_timing(where, scenario)
    _check_budget_explains(where, scenario)
    return scenario


def _check_budget_explains(where: str, scenario: Scenario) -> None:
    """A ``budget = "check"`` must be able to close: refused where the twin has a setting that no
    budget step models (``unexplained_settings``), naming it."""
    unexplained = unexplained_settings(scenario)
    if scenario.budget == "check" and unexplained:
        allowed = (f"'report' or none: no budget step models {', '.join(unexplained)} yet, so "
                   "the budget could not close")  # fmt: skip
        raise ParameterError("budget", scenario.budget, allowed, where)


def _check_timing(where: str, scenario: Scenario) -> None:
    """Voltage changes inside the run; output samples on whole steps of every fixed-step solver."""
    for side in ("left_voltage", "right_voltage"):
        for time_s in getattr(scenario, side).breakpoints_s:
            if time_s > scenario.duration_s:
                allowed = f"<= duration_s = {scenario.duration_s} (a later change never acts)"
                raise ParameterError(f"{side} change time", time_s, allowed, where)
    for name, simulator in registered().items():
        options = scenario.options_for(name, simulator.options_type)
        timestep = getattr(options, "timestep_s", None)
        if timestep is None:
            continue
        steps = scenario.sample_period_s / timestep
        if abs(steps - round(steps)) > 1e-9 * steps:
            allowed = (
                f"a whole multiple of {name}.timestep_s = {timestep} "
                f"({name}'s state exists only after whole steps)"
            )
            raise ParameterError("sample_period_s", scenario.sample_period_s, allowed, where)


def _label(index: int, table: dict[str, object]) -> str:
    name = table.get("name")
    short = isinstance(name, str) and len(name) <= 40
    return f"scenario {name!r}" if short else f"scenario #{index + 1}"


def load_scenario_file(path: str | Path) -> list[Scenario]:
    """Every scenario of a TOML scenario file, in file order, all validated.

    Raises:
        ParameterError: naming the file, the scenario and the field, for an unreadable file,
            invalid TOML, an unknown or missing key, a wrong value, two scenarios with one
            name, or a baseline the file does not define.
    """
    scenarios = _scenarios_of(Path(path))
    check_scenario_set(scenarios, str(path))
    return scenarios


def _scenarios_of(path: Path) -> list[Scenario]:
    document = read_toml(path, "scenario")
    tables = document.get("scenario")
    unknown = sorted(set(document) - {"scenario"})
    if unknown:
        allowed = "only [[scenario]] tables at the top level"
        raise ParameterError(unknown[0], document[unknown[0]], allowed, str(path))
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        allowed = "one or more [[scenario]] tables (a TOML array of tables)"
        raise ParameterError("scenario", tables, allowed, str(path))
    return [scenario_from_table(f"{path}: {_label(i, t)}", t, path.parent)
            for i, t in enumerate(tables)]  # fmt: skip


def check_scenario_set(scenarios: Sequence[Scenario], where: str) -> None:
    """Names unique; every baseline names a scenario of the set (and not itself)."""
    seen: set[str] = set()
    for scenario in scenarios:
        if scenario.name in seen:
            raise ParameterError("name", scenario.name, "a name not used before", where)
        seen.add(scenario.name)
    for scenario in scenarios:
        if scenario.baseline and scenario.baseline not in seen:
            allowed = "the name of a scenario defined alongside: " + ", ".join(sorted(seen))
            raise ParameterError(
                "baseline", scenario.baseline, allowed, f"{where}: {scenario.name}"
            )


def builtin_scenarios() -> list[Scenario]:
    """The built-in suite: every scenario of ``compare/inputs/scenarios/*.toml``, in file-name
    order."""
    scenarios = [s for path in sorted(BUILTIN_DIR.glob("*.toml")) for s in _scenarios_of(path)]
    check_scenario_set(scenarios, str(BUILTIN_DIR))
    return scenarios


def builtin_scenario(name: str) -> Scenario:
    """One built-in scenario by name.

    Raises:
        ParameterError: if no built-in scenario has that name (the known names are listed).
    """
    scenarios = {scenario.name: scenario for scenario in builtin_scenarios()}
    if name not in scenarios:
        raise ParameterError("name", name, "one of " + ", ".join(scenarios), "built-in scenarios")
    return scenarios[name]


def profile_table(profile: VoltageProfile) -> dict[str, object]:
    """A voltage profile as its scenario-file table (a ramp is written as its table)."""
    if isinstance(profile, Constant):
        return {"type": "constant", "voltage_V": profile.voltage_V}
    if isinstance(profile, Step):
        return {"type": "step", "before_V": profile.before_V, "after_V": profile.after_V,
                "time_s": profile.time_s}  # fmt: skip
    if isinstance(profile, PiecewiseLinear):
        return {"type": "table", "times_s": list(profile.times_s),
                "voltages_V": list(profile.voltages_V)}  # fmt: skip
    if isinstance(profile, Sine):
        return {"type": "sine", "offset_V": profile.offset_V, "amplitude_V": profile.amplitude_V,
                "frequency_Hz": profile.frequency_Hz, "phase_rad": profile.phase_rad}  # fmt: skip
    raise TypeError(f"no scenario-file form for the voltage profile {profile!r}")


def _plain(value: object) -> object:
    """Dataclasses as dicts and tuples as lists, recursively: TOML and JSON values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(item) for item in value]
    if isinstance(value, types.MappingProxyType | dict):
        return {key: _plain(item) for key, item in value.items()}
    return value


def scenario_table(scenario: Scenario) -> dict[str, object]:
    """The scenario as a scenario-file table; ``scenario_from_table`` reads it back equal."""
    parameters = {
        f.name: getattr(scenario.parameters, f.name)
        for f in dataclasses.fields(RobotParameters)
        if f.name != "friction_coefficient"
    }
    table: dict[str, object] = {
        "name": scenario.name,
        "description": scenario.description,
        "duration_s": scenario.duration_s,
        "sample_period_s": scenario.sample_period_s,
        "mu": scenario.friction_coefficient,
        "left_voltage": profile_table(scenario.left_voltage),
        "right_voltage": profile_table(scenario.right_voltage),
        "parameters": parameters,
        "budget": scenario.budget,
        "group": scenario.group,
        "baseline": scenario.baseline,
        "paper_figures": list(scenario.paper_figures),
    }
    for name, options in scenario.options.items():
        table[name] = _plain(options)
    if scenario.robot is not None:
        table = _robot_table(scenario, table)
    return {key: value for key, value in table.items() if not _is_empty_default(key, value)}


def _robot_table(scenario: Scenario, table: dict[str, object]) -> dict[str, object]:
    """A robot scenario's table: the robot stored in it (``robot_entry``), its commands with
    unit-free keys, and of the options only what the scenario sets beyond the robot's own (its
    parameters, friction and centre of mass are the robot's)."""
    robot = scenario.robot
    assert robot is not None
    table = {key: value for key, value in table.items() if key not in ("parameters", "mu")}
    table["robot"] = robot_entry(robot)
    for side in ("left", "right"):
        table[f"{side}_command"] = command_table(table.pop(f"{side}_voltage"))  # type: ignore[arg-type]
    own = _plain(twin_options(robot.robot, {}))
    if isinstance(table.get(TWIN), dict):
        table[TWIN] = {k: v for k, v in table[TWIN].items() if own.get(k) != v}  # type: ignore[union-attr]
    if isinstance(table.get(REFERENCE), dict):
        table[REFERENCE] = {k: v for k, v in table[REFERENCE].items()  # type: ignore[union-attr]
                            if k not in ROBOT_GEOMETRY}  # fmt: skip
    return table


def scenario_content(scenario: Scenario) -> str:
    """A content hash of a scenario: its table without name and description (what its results
    depend on), each simulator's options and the robot parameters only where they differ from
    their defaults (so a new option with a default changes no hash), 16 hex digits of a
    SHA-256. Tolerance files keep it per scenario, so that bands measured on one scenario never
    bound another that only shares its name."""
    table = {k: v for k, v in scenario_table(scenario).items() if k not in ("name", "description")}
    defaults = {name: _plain(simulator.options_type()) for name, simulator in registered().items()}
    defaults["parameters"] = {k: v for k, v in _plain(PAPER_PARAMETERS).items()  # type: ignore[union-attr]
                              if k != "friction_coefficient"}  # fmt: skip
    for key, default in defaults.items():
        if isinstance(table.get(key), dict) and isinstance(default, dict):
            table[key] = {k: v for k, v in table[key].items() if default.get(k) != v}  # type: ignore[union-attr]
    text = json.dumps(table, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _is_empty_default(key: str, value: object) -> bool:
    return (key in ("group", "baseline", "budget") and value == "") or (
        key == "paper_figures" and value == []
    )
