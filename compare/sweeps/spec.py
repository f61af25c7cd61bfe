"""Sweep files: a base scenario and the axes to vary over it, validated like scenario files.

A sweep file (TOML) declares::

    [sweep]
    name = "voltage_friction"        # required: letters, digits, '_' and '-'
    description = "..."              # optional, one sentence for reports
    chunk_size = 50                  # optional (50): points per task and per Parquet file
    metrics = ["position_error_final_m", "drift_per_path_length"]
                                     # optional: metric keys (default: all but the
                                     # Frechet distances, 0.1 s a point each)
    uncertainty = false              # optional: each simulator's own numerical uncertainty
                                     # (MuJoCo at dt/2 and dt/4: 7x its work)
    budget = false                   # optional: each point's error-budget residual (needs
                                     # uncertainty = true; 4-5 reference solves at rtol 1e-10)

    [base]                           # required: one scenario table, as in a scenario file
    name = "base"                    # (each point is named <sweep name>-<index>)
    duration_s = 20.0
    left_voltage = { type = "constant", voltage_V = 10.0 }
    right_voltage = { type = "constant", voltage_V = 15.0 }
    reference = { contact_law = "coulomb", method = "BDF" }

    [grid]                           # optional: axes crossed with each other
    U1_V = { from = -15.0, to = 15.0, steps = 7 }          # steps >= 2, scale "linear"/"log"
    mu = { values = [0.05, 0.1, 0.3, 0.6, 1.0] }           # or explicit values
    "reference.contact_law" = { values = ["paper", "coulomb"] }

    [random]                         # optional: a random design, crossed with the grid
    design = "lhs"                   # lhs (Latin hypercube) | sobol (scrambled, 2^m points)
    points = 64
    seed = 0
    [random.axes]
    "parameters.mass_kg" = { distribution = "normal", mean = 5.0, std = 0.25 }
    "parameters.motor_constant_Nm_per_A" = { distribution = "uniform", low = 0.09, high = 0.11 }
    "parameters.resistance_ohm" = { distribution = "lognormal", median = 0.5, sigma = 0.05,
                                    low = 0.4, high = 0.6 }

    [tolerance]                      # optional: the user's tolerance per metric, drawn on maps
    drift_per_path_length = 0.01     # (default: this one, "within 1% of path")

    [[map]]                          # optional: agreement maps over two grid axes
    x = "U1_V"
    y = "U2_V"
    at = { mu = 0.6 }                # optional: other grid axes held at one of their values;
                                     # axes not held are reduced to their worst case (max)
    metrics = ["drift_per_path_length"]   # optional (default: position_error_final_m,
                                     # drift_per_path_length, final_heading_error_rad and, with
                                     # budgets, budget_residual_m)

Axes name a value of the base table: ``U1_V`` / ``U2_V`` (the left / right voltage, made
constant), ``mu``, ``duration_s``, ``sample_period_s``, ``parameters.<field>``,
``left_voltage.<key>`` / ``right_voltage.<key>`` (a number of the base's profile) and
``<simulator>.<option>`` (``reference.rtol``, ``mujoco.timestep_s``, ``reference.soft.impratio``
...). A dotted name may be quoted (``"parameters.mass_kg" = {...}``) or written as nested
tables. Distributions: ``uniform`` (low, high), ``normal`` (mean, std), ``lognormal`` (median,
sigma of its logarithm); ``low`` and ``high`` bound (truncate) any of them.

The points are the grid's cartesian product (the first axis varying slowest) crossed with the
random design's samples. Every key is checked, and every value of every axis is tried on the
base scenario before anything runs: a bad file is refused with the file, the axis, the field and
what is allowed named. A point that still cannot be built (two axes that clash) is recorded as a
failed point. Each point has a content hash (``content_hash.point_hash``, the result cache's
too): its scenario table without name and description, the options that change its results,
the package versions and ddxval's source digest.
"""

from __future__ import annotations

import copy
import dataclasses
import itertools
import math
import os
import typing
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ddxval.compare.inputs.commands import UNIT_FREE_KEYS
from ddxval.compare.inputs.reading import read_toml
from ddxval.compare.inputs.robot_key import load_robot, robot_entry
from ddxval.compare.inputs.scenario_file import (
    INTEGER,
    NUMBER,
    PARAMETER_KEYS,
    STRING,
    TABLE,
    VOLTAGE_TYPES,
    Kind,
    check_keys,
    kind_of,
    scenario_from_table,
    scenario_table,
)
from ddxval.compare.pipeline.content_hash import point_hash, result_options
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.simulators import HOW_TO_LOAD, registered
from ddxval.errors import ParameterError
from ddxval.scenario import MAX_NAME_BYTES, Scenario

if TYPE_CHECKING:
    from scipy.stats._distn_infrastructure import rv_continuous_frozen

DEFAULT_CHUNK_SIZE = 50
FRECHET_METRICS = ("frechet_m", "frechet_partial_m")
DEFAULT_METRICS = tuple(key for key in METRICS if key not in FRECHET_METRICS)
"""Every metric but the Frechet distances (about 0.1 s a point each, as much as MuJoCo's run)."""
BUDGET_RESIDUAL = "budget_residual_m"
"""The error budget's final residual, m: a map metric of sweeps with ``budget = true``."""
BUDGET_OPEN = "budget_open"
"""1 where the error budget is open, 0 where it closes: a map metric of sweeps with budgets
(a map cell, the worst of its points, is open if any of them is)."""
OFF_CONTACT = "off_contact_share"
"""The compared simulator's share of time a wheel is off the floor (the larger of the two
wheels'; NaN for a simulator that does not report it): a map metric of every sweep."""
BUDGET_METRICS = (BUDGET_RESIDUAL, BUDGET_OPEN)
MAP_METRICS = ("position_error_final_m", "drift_per_path_length", "final_heading_error_rad")
DEFAULT_TOLERANCES = {"drift_per_path_length": 0.01}
VOLTAGE_AXES = {"U1_V": "left_voltage", "U2_V": "right_voltage"}
"""Axis shorthands: a constant voltage of the left (wheel 1) / right (wheel 2) motor, V."""
DESIGNS = ("lhs", "sobol")
DISTRIBUTIONS: dict[str, tuple[str, ...]] = {
    "uniform": ("low", "high"),
    "normal": ("mean", "std"),
    "lognormal": ("median", "sigma"),
}
"""Distribution -> its required keys (``low`` and ``high`` are optional bounds for all)."""

MEASURED_DURATION_S = 20.0
"""Simulated time of the points whose cost ``benchmarks/bench_sweep.py`` measured, s."""
CORE_S_DEFAULT = 0.153
"""Core-seconds a 20 s point costs with the default metrics (bench_sweep.py, this 2-core
machine; every cost scales with the simulated time)."""
CORE_S_FRECHET = 0.321 - 0.153
"""What the two Frechet distances add to a 20 s point, core-s."""
CORE_S_UNCERTAINTY = 2.12 - CORE_S_DEFAULT
"""What each simulator's numerical uncertainty adds (MuJoCo's levels dt ... dt/4 solved to
round-off, finer where a wheel leaves the floor), core-s: the CPU time of
``voltage_friction.toml`` with ``uncertainty = true`` (294 points of 10 s, 312 CPU-s), scaled to
20 s. Points that slide cost more, points inside the friction cone less."""
CORE_S_BUDGET = 6.21 - 2.12
"""What the error budget adds on top of the uncertainties, core-s: the same sweep with
``budget = true`` too (913 CPU-s), scaled to 20 s."""
DEFAULT_MAX_POINTS = 100_000
"""The largest sweep run without ``--max-points`` (about 2 h of 20 s points on 2 cores)."""

BOOL: Kind = ("true or false", lambda v: isinstance(v, bool))
INTEGER_KIND: Kind = ("an integer", lambda v: isinstance(v, int) and not isinstance(v, bool))
SCALARS: Kind = (
    "an array of numbers, strings or booleans",
    lambda v: isinstance(v, list) and all(isinstance(x, int | float | str) for x in v),
)
SWEEP_KEYS: dict[str, Kind] = {
    "name": STRING,
    "description": STRING,
    "chunk_size": INTEGER_KIND,
    "metrics": ("an array of strings", lambda v: isinstance(v, list)),
    "uncertainty": BOOL,
    "budget": BOOL,
}
TOP_KEYS: dict[str, Kind] = {
    "sweep": TABLE,
    "base": TABLE,
    "grid": TABLE,
    "random": TABLE,
    "tolerance": TABLE,
    "map": ("an array of [[map]] tables", lambda v: isinstance(v, list)),
}
GRID_KEYS: dict[str, Kind] = {
    "from": NUMBER,
    "to": NUMBER,
    "steps": INTEGER_KIND,
    "scale": STRING,
    "values": SCALARS,
}
RANDOM_KEYS: dict[str, Kind] = {
    "design": STRING,
    "points": INTEGER_KIND,
    "seed": INTEGER_KIND,
    "axes": TABLE,
}
DISTRIBUTION_KEYS: dict[str, Kind] = {
    "distribution": STRING,
    "low": NUMBER,
    "high": NUMBER,
    "mean": NUMBER,
    "std": NUMBER,
    "median": NUMBER,
    "sigma": NUMBER,
}
MAP_KEYS: dict[str, Kind] = {
    "x": STRING,
    "y": STRING,
    "at": TABLE,
    "metrics": ("an array of strings", lambda v: isinstance(v, list)),
}


@dataclass(frozen=True)
class GridAxis:
    """A grid axis: its name (a path into the base table) and its values, in order."""

    name: str
    values: tuple[float | str, ...]


@dataclass(frozen=True)
class RandomAxis:
    """A random axis: its distribution, truncated to [low, high].

    Attributes:
        name: a path into the base table.
        distribution: a key of ``DISTRIBUTIONS``.
        parameters: the distribution's own keys (e.g. mean and std), in the axis' unit.
        low, high: bounds (-inf, inf when not given; lognormal is >= 0 anyway).
    """

    name: str
    distribution: str
    parameters: Mapping[str, float]
    low: float = -math.inf
    high: float = math.inf

    @property
    def frozen(self) -> rv_continuous_frozen:
        from scipy import stats  # imported when needed: it takes most of the CLI's start-up

        p = self.parameters
        if self.distribution == "uniform":
            return stats.uniform(loc=p["low"], scale=p["high"] - p["low"])
        if self.distribution == "normal":
            return stats.norm(loc=p["mean"], scale=p["std"])
        return stats.lognorm(s=p["sigma"], scale=p["median"])

    def values(self, unit: np.ndarray) -> np.ndarray:
        """Samples from points ``unit`` of the unit interval, by the truncated inverse CDF."""
        law = self.frozen
        with np.errstate(all="ignore"), warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            lo, hi = law.cdf(self.low), law.cdf(self.high)
            return np.asarray(law.ppf(lo + unit * (hi - lo)), dtype=float)


@dataclass(frozen=True)
class RandomDesign:
    """A Latin hypercube or scrambled Sobol design of ``points`` samples over ``axes``."""

    design: str
    points: int
    seed: int
    axes: tuple[RandomAxis, ...]

    @cached_property
    def samples(self) -> np.ndarray:
        """The design's values, shape (points, len(axes)), in the axes' units."""
        from scipy.stats import qmc

        d = len(self.axes)
        engine = (
            qmc.LatinHypercube(d, rng=self.seed)
            if self.design == "lhs"
            else qmc.Sobol(d, scramble=True, rng=self.seed)
        )
        unit = engine.random(self.points)
        return np.column_stack([axis.values(unit[:, j]) for j, axis in enumerate(self.axes)])


@dataclass(frozen=True)
class MapSpec:
    """An agreement map: ``metrics`` over grid axes ``x`` and ``y``, others held (``at``) or
    reduced to their worst case."""

    x: str
    y: str
    at: Mapping[str, float | str]
    metrics: tuple[str, ...]

    @property
    def title(self) -> str:
        held = ", ".join(f"{k} = {v}" for k, v in self.at.items())
        return f"{self.y} over {self.x}" + (f" at {held}" if held else "")

    @property
    def slug(self) -> str:
        parts = [self.x, self.y, *(f"{k}-{v}" for k, v in self.at.items())]
        return "__".join(parts).replace(".", "_")


@dataclass(frozen=True)
class Point:
    """One point of a sweep.

    Attributes:
        index: its position in the design (grid-major, then random sample).
        coordinates: axis name -> value.
        scenario: the validated scenario, or None if it could not be built.
        error: why it could not be built ("" if it could).
        hash: its content hash (``content_hash.point_hash``).
    """

    index: int
    coordinates: Mapping[str, float | str]
    scenario: Scenario | None
    error: str
    hash: str


@dataclass(frozen=True)
class PointOptions:
    """What to compute for each point (all a task needs of its sweep besides the points)."""

    metrics: tuple[str, ...] = DEFAULT_METRICS
    uncertainty: bool = False
    budget: bool = False


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file (module docstring)."""

    name: str
    description: str
    source: str
    base: Mapping[str, object]
    grid: tuple[GridAxis, ...]
    random: RandomDesign | None
    chunk_size: int = DEFAULT_CHUNK_SIZE
    metrics: tuple[str, ...] = DEFAULT_METRICS
    uncertainty: bool = False
    budget: bool = False
    tolerances: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_TOLERANCES))
    maps: tuple[MapSpec, ...] = ()

    @property
    def axes(self) -> list[str]:
        """Every axis name: the grid's, then the random design's."""
        return [a.name for a in self.grid] + [a.name for a in self.random_axes]

    @property
    def random_axes(self) -> tuple[RandomAxis, ...]:
        return self.random.axes if self.random else ()

    @property
    def n_random(self) -> int:
        return self.random.points if self.random else 1

    @property
    def size(self) -> int:
        """Number of points."""
        return math.prod(len(a.values) for a in self.grid) * self.n_random

    @property
    def shape(self) -> str:
        """The design's shape, e.g. "7 x 7 x 6" or "7 x 32 samples"."""
        parts = [str(len(a.values)) for a in self.grid]
        if self.random:
            parts.append(f"{self.random.points} samples")
        return " x ".join(parts)

    def estimated_core_seconds(self) -> float:
        """A rough cost of the whole design, core-s (``core_seconds_per_point`` at the mean
        simulated time of the points)."""
        duration = float(self.base["duration_s"])  # type: ignore[arg-type]
        for axis in self.grid:
            if axis.name == "duration_s":
                duration = float(np.mean(axis.values))  # type: ignore[arg-type]
        for j, axis in enumerate(self.random_axes):
            if axis.name == "duration_s":
                duration = float(np.mean(self.random.samples[:, j]))  # type: ignore[union-attr]
        per_point = core_seconds_per_point(duration, self.metrics, self.uncertainty, self.budget)
        return per_point * self.size

    @property
    def point_options(self) -> PointOptions:
        return PointOptions(self.metrics, self.uncertainty, self.budget)

    @property
    def map_metrics(self) -> tuple[str, ...]:
        """The metrics maps may show: the computed ones, and the budget residual with budgets."""
        return point_metrics(self.metrics, self.budget)

    def options(self) -> dict[str, object]:
        """What, besides its scenario, a point's results depend on (it enters its hash):
        ``content_hash.result_options`` of this sweep's options and the loaded simulators."""
        return result_options(self.metrics, self.uncertainty, self.budget, registered())

    def coordinates(self, index: int) -> dict[str, float | str]:
        """Axis values of point ``index``."""
        grid_index, sample = divmod(index, self.n_random)
        shape = [len(a.values) for a in self.grid]
        cell = np.unravel_index(grid_index, shape) if shape else ()
        values: dict[str, float | str] = {
            axis.name: axis.values[int(i)] for axis, i in zip(self.grid, cell, strict=True)
        }
        if self.random:
            row = self.random.samples[sample]
            values |= {a.name: float(v) for a, v in zip(self.random.axes, row, strict=True)}
        return values

    def point(self, index: int) -> Point:
        """Point ``index``: its scenario (or why it has none) and its hash."""
        coordinates = self.coordinates(index)
        table = point_table(self.base, coordinates, f"{self.name}-{index}", self.budget)
        try:
            scenario = scenario_from_table(f"{self.source}: point {index}", table)
        except ParameterError as error:
            return Point(index, coordinates, None, str(error), point_hash(table, self.options()))
        canonical = scenario_table(scenario)
        return Point(index, coordinates, scenario, "", point_hash(canonical, self.options()))

    def points(self) -> Iterator[Point]:
        """Every point, in design order, built one at a time."""
        for index in range(self.size):
            yield self.point(index)


def point_table(
    base: Mapping[str, object], coordinates: Mapping[str, object], name: str, budget: bool
) -> dict[str, object]:
    """The scenario table of a point: the base with each axis value set, named ``name``."""
    table = copy.deepcopy(dict(base))
    table["name"] = name
    table.pop("description", None)
    if budget and not table.get("budget"):
        table["budget"] = "report"
    for axis, value in coordinates.items():
        if axis in VOLTAGE_AXES:
            table[VOLTAGE_AXES[axis]] = {"type": "constant", "voltage_V": value}
            continue
        *parents, leaf = axis.split(".")
        node = table
        for key in parents:
            node = node.setdefault(key, {})  # type: ignore[assignment]
        node[leaf] = value
    return table


def _flatten(where: str, table: Mapping[str, object], leaf_keys: set[str],
             prefix: str = "") -> dict[str, dict[str, object]]:  # fmt: skip
    """Axis name -> its table; nested tables without an axis key are dotted name groups."""
    axes: dict[str, dict[str, object]] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if not isinstance(value, dict):
            raise ParameterError(name, value, "an axis table, e.g. { from = 0, to = 1, steps = 5 }",
                                 where)  # fmt: skip
        if leaf_keys & set(value) or not value:
            axes[name] = value
        else:
            axes |= _flatten(where, value, leaf_keys, f"{name}.")
    return axes


def _with_stored_robot(source: str, base: dict[str, object], folder: Path) -> dict[str, object]:
    """The base with its ``robot`` file (relative to the sweep file's ``folder``) stored in it
    (``robot_entry``): every point then carries the robot's content, and its hash follows it."""
    if not isinstance(base.get("robot"), str):
        return base
    robot = load_robot(f"{source}: [base]", base["robot"], folder)
    return {**base, "robot": robot_entry(robot)}


def axis_names(base: Mapping[str, object]) -> list[str]:
    """The axes a base table can vary (module docstring)."""
    names = [*VOLTAGE_AXES, "mu", "duration_s", "sample_period_s"]
    names += [f"parameters.{key}" for key in PARAMETER_KEYS]
    for side in ("left_voltage", "right_voltage"):
        profile = base.get(side)
        kind = profile.get("type") if isinstance(profile, dict) else None
        if kind in VOLTAGE_TYPES:
            _, required, optional = VOLTAGE_TYPES[kind]
            names += [f"{side}.{key}" for key in (*required, *optional)
                      if key not in ("times_s", "voltages_V")]  # fmt: skip
    for side in ("left_command", "right_command"):
        profile = base.get(side)
        kind = profile.get("type") if isinstance(profile, dict) else None
        names += [f"{side}.{key}" for key in UNIT_FREE_KEYS.get(kind, {})  # type: ignore[arg-type]
                  if key not in ("times_s", "values")]  # fmt: skip
    for name, simulator in registered().items():
        names += [f"{name}.{key}" for key in _option_fields(simulator.options_type)]
    return names


def _option_fields(options_type: type, prefix: str = "") -> list[str]:
    """Dotted names of an options record's fields, nested records' fields included."""
    hints = typing.get_type_hints(options_type)
    names = []
    for f in dataclasses.fields(options_type):
        hint = hints[f.name]
        if isinstance(hint, type) and dataclasses.is_dataclass(hint):
            names += _option_fields(hint, f"{prefix}{f.name}.")
        else:
            names.append(f"{prefix}{f.name}")
    return names


def axis_kind(name: str) -> Kind:
    """The TOML kind of the value an axis sets: a number, except for simulator options, whose
    kind follows their field's type (``mujoco.noslip_iterations`` an integer...)."""
    simulator, _, option = name.partition(".")
    options_type = registered()[simulator].options_type if simulator in registered() else None
    if options_type is None:
        return NUMBER
    *parents, leaf = option.split(".")
    try:
        for parent in parents:
            options_type = typing.get_type_hints(options_type)[parent]
        return kind_of(typing.get_type_hints(options_type)[leaf])
    except (KeyError, TypeError):  # not an option: refused by name elsewhere
        return NUMBER


def _axis_value(where: str, key: str, value: object, kind: Kind) -> float | int | str | bool:
    """One value of an axis, checked against the kind of what it sets (a number becomes a float,
    so that 1 and 1.0 are one point; an integer option keeps its integers)."""
    if kind is NUMBER:
        if not NUMBER[1](value):
            raise ParameterError(key, value, "a finite number (this axis sets a number)", where)
        return float(value)  # type: ignore[arg-type]
    if kind is INTEGER and not (isinstance(value, int) and not isinstance(value, bool)):
        raise ParameterError(key, value, "an integer (this axis sets an integer option)", where)
    return value  # type: ignore[return-value]


def _check_axis_name(where: str, name: str, known: Sequence[str]) -> None:
    prefix = name.split(".")[0]
    if name not in known and "." in name and prefix not in {"parameters", "left_voltage",
                                                             "right_voltage", *registered()}:
        raise ParameterError("axis", name, f"an axis of {HOW_TO_LOAD} ({prefix!r} is not)", where)
    if name not in known:
        allowed = "a known axis: " + ", ".join(known)
        raise ParameterError("axis", name, allowed, where)


def _grid_axis(where: str, name: str, table: dict[str, object]) -> GridAxis:
    check_keys(where, "", table, GRID_KEYS)
    kind = axis_kind(name)
    if "values" in table:
        extra = sorted(set(table) & {"from", "to", "steps", "scale"})
        if extra:
            raise ParameterError(extra[0], table[extra[0]], "either values or from/to/steps",
                                 where)  # fmt: skip
        values = tuple(table["values"])  # type: ignore[arg-type]
        if not values:
            raise ParameterError("values", [], "at least one value", where)
        if len(set(map(repr, values))) != len(values):
            raise ParameterError("values", list(values), "distinct values", where)
        checked = tuple(
            _axis_value(where, f"values[{i}]", v, kind) for i, v in enumerate(values)
        )
        if len(set(map(repr, checked))) != len(checked):
            raise ParameterError("values", list(values), "distinct values", where)
        return GridAxis(name, checked)
    for key in ("from", "to", "steps"):
        if key not in table:
            raise ParameterError(key, None, f"{GRID_KEYS[key][0]} (required without values)",
                                 where)  # fmt: skip
    if kind is not NUMBER and kind is not INTEGER:
        allowed = f"values = [...] (this axis sets {kind[0]}, not a number)"
        raise ParameterError("from", table["from"], allowed, where)
    if kind is INTEGER:
        for key in ("from", "to"):
            _axis_value(where, key, table[key], kind)
    steps, low, high = table["steps"], float(table["from"]), float(table["to"])  # type: ignore[arg-type]
    if steps < 2:  # type: ignore[operator]
        raise ParameterError("steps", steps, "an integer >= 2 (one value: values = [x])", where)
    scale = table.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise ParameterError("scale", scale, "'linear' or 'log'", where)
    if low == high:
        raise ParameterError("to", high, f"a value other than from = {low}", where)
    if scale == "log":
        if low <= 0 or high <= 0:
            raise ParameterError("from" if low <= 0 else "to", low if low <= 0 else high,
                                 "a number > 0 (scale = 'log')", where)  # fmt: skip
        values = np.geomspace(low, high, steps)  # type: ignore[arg-type]
    else:
        with np.errstate(over="ignore", invalid="ignore"):
            values = np.linspace(low, high, steps)  # type: ignore[arg-type]
    if not np.isfinite(values).all():
        raise ParameterError("to", high, f"a value whose distance from from = {low} is a finite "
                             "number", where)  # fmt: skip
    if kind is INTEGER:
        if not np.array_equal(values, np.round(values)):
            allowed = (f"from, to and steps giving whole numbers (this axis sets an integer "
                       f"option; e.g. steps = {int(abs(high - low)) + 1})")  # fmt: skip
            raise ParameterError("steps", steps, allowed, where)
        return GridAxis(name, tuple(int(v) for v in values))
    return GridAxis(name, tuple(float(v) for v in values))


def _random_axis(where: str, name: str, table: dict[str, object]) -> RandomAxis:
    check_keys(where, "", table, DISTRIBUTION_KEYS, ("distribution",))
    kind = table["distribution"]
    if kind not in DISTRIBUTIONS:
        allowed = "one of " + ", ".join(map(repr, DISTRIBUTIONS))
        raise ParameterError("distribution", kind, allowed, where)
    own = DISTRIBUTIONS[kind]  # type: ignore[index]
    if kind == "uniform":
        for key in own:
            if key not in table:
                raise ParameterError(key, None, "a number (required for uniform)", where)
        bounds: tuple[str, ...] = ()
    else:
        bounds = ("low", "high")
        for key in own:
            if key not in table:
                raise ParameterError(key, None, f"a number (required for {kind})", where)
    unknown = sorted(set(table) - {"distribution", *own, *bounds})
    if unknown:
        allowed = f"the keys of {kind}: " + ", ".join(("distribution", *own, *bounds))
        raise ParameterError(unknown[0], table[unknown[0]], allowed, where)
    parameters = {key: float(table[key]) for key in own}  # type: ignore[arg-type]
    if axis_kind(name) is not NUMBER:
        allowed = f"an axis that sets a number ({name} sets {axis_kind(name)[0]}: use [grid])"
        raise ParameterError("axis", name, allowed, where)
    for key in ("std", "sigma", "median"):
        if key in parameters and not parameters[key] > 0:
            raise ParameterError(key, parameters[key], "a number > 0", where)
    low = float(table.get("low", -math.inf))  # type: ignore[arg-type]
    high = float(table.get("high", math.inf))  # type: ignore[arg-type]
    if not low < high:
        raise ParameterError("high", high, f"a number > low = {low}", where)
    if kind == "uniform" and not math.isfinite(parameters["high"] - parameters["low"]):
        raise ParameterError("high", parameters["high"], "a number whose distance from low is "
                             "a finite number", where)  # fmt: skip
    axis = RandomAxis(name, kind, parameters, low, high)  # type: ignore[arg-type]
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        law = axis.frozen
        mass = law.cdf(high) - law.cdf(low)
    if not mass > 1e-9:
        key = "low" if "low" in table else "high" if "high" in table else own[0]
        raise ParameterError(key, table[key], f"bounds that hold some probability of {kind}",
                             where)  # fmt: skip
    spread = axis.values(np.array([1e-9, 0.5, 1.0 - 1e-9]))
    if not np.isfinite(spread).all():
        key = own[-1]
        raise ParameterError(key, table[key], f"a value for which {kind}'s samples are finite "
                             "numbers (set low and high)", where)  # fmt: skip
    return axis


def _random_design(where: str, table: dict[str, object]) -> RandomDesign:
    check_keys(where, "random", table, RANDOM_KEYS, ("design", "points", "axes"))
    design, points, seed = table["design"], table["points"], table.get("seed", 0)
    if design not in DESIGNS:
        raise ParameterError("random.design", design, "'lhs' or 'sobol'", where)
    if points < 1:  # type: ignore[operator]
        raise ParameterError("random.points", points, "an integer >= 1", where)
    if design == "sobol" and points & (points - 1):  # type: ignore[operator]
        allowed = "a power of 2 for design = 'sobol' (its balance needs 2^m points)"
        raise ParameterError("random.points", points, allowed, where)
    if seed < 0:  # type: ignore[operator]
        raise ParameterError("random.seed", seed, "an integer >= 0", where)
    axes = _flatten(f"{where}: [random.axes]", table["axes"], {"distribution"})  # type: ignore[arg-type]
    if not axes:
        raise ParameterError("random.axes", {}, "at least one axis with a distribution", where)
    built = tuple(
        _random_axis(f"{where}: random axis {name!r}", name, axis) for name, axis in axes.items()
    )
    return RandomDesign(design, points, seed, built)  # type: ignore[arg-type]


def _try_values(source: str, base: Mapping[str, object], name: str, values: Sequence[object],
                what: str) -> None:  # fmt: skip
    """Each value of an axis on the base scenario: a bad one raises naming the axis."""
    for value in values:
        table = point_table(base, {name: value}, "check", False)
        scenario_from_table(f"{source}: {what} {name!r} = {value!r}", table)


def _metric_list(where: str, field_name: str, value: object, allowed: Sequence[str]) -> tuple:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value) or not value:
        raise ParameterError(field_name, value, "a non-empty array of: " + ", ".join(allowed),
                             where)  # fmt: skip
    for item in value:
        if item not in allowed:
            raise ParameterError(field_name, item, "one of " + ", ".join(allowed), where)
    if len(set(value)) != len(value):
        raise ParameterError(field_name, value, "each metric once", where)
    return tuple(value)


def _map(where: str, table: object, grid: Sequence[GridAxis], metrics: Sequence[str]) -> MapSpec:
    if not isinstance(table, dict):
        raise ParameterError("map", table, "[[map]] tables", where)
    check_keys(where, "", table, MAP_KEYS, ("x", "y"))
    axes = {a.name: a for a in grid}
    usable = [a.name for a in grid if len(a.values) >= 2]
    for key in ("x", "y"):
        if table[key] not in usable:
            allowed = "a grid axis with two or more values: " + (", ".join(usable) or "none")
            raise ParameterError(key, table[key], allowed, where)
    if table["x"] == table["y"]:
        raise ParameterError("y", table["y"], f"an axis other than x = {table['x']!r}", where)
    at = dict(table.get("at", {}))
    for name, value in at.items():
        if name not in axes or name in (table["x"], table["y"]):
            others = [a for a in axes if a not in (table["x"], table["y"])]
            raise ParameterError(f"at.{name}", value, "another grid axis: " + ", ".join(others),
                                 where)  # fmt: skip
        if value not in axes[name].values:
            allowed = "one of its grid values: " + ", ".join(map(repr, axes[name].values))
            raise ParameterError(f"at.{name}", value, allowed, where)
    default = [m for m in (*MAP_METRICS, *BUDGET_METRICS, OFF_CONTACT) if m in metrics]
    chosen = (
        _metric_list(where, "metrics", table["metrics"], metrics)
        if "metrics" in table
        else tuple(default)
    )
    if not chosen:
        raise ParameterError("metrics", [], "metrics this sweep computes: " + ", ".join(metrics),
                             where)  # fmt: skip
    return MapSpec(table["x"], table["y"], at, chosen)


def point_metrics(metrics: tuple[str, ...], budget: bool) -> tuple[str, ...]:
    """What a sweep's maps may show: its metrics, the off-contact share, with budgets theirs."""
    return (*metrics, OFF_CONTACT, *(BUDGET_METRICS if budget else ()))


def core_seconds_per_point(duration_s: float, metrics: Sequence[str], uncertainty: bool,
                           budget: bool) -> float:  # fmt: skip
    """A rough cost of one point, core-s: the benchmark's costs scaled to its simulated time."""
    cost = CORE_S_DEFAULT
    cost += CORE_S_FRECHET * (sum(m in FRECHET_METRICS for m in metrics) / len(FRECHET_METRICS))
    cost += CORE_S_UNCERTAINTY * uncertainty + CORE_S_BUDGET * budget
    return cost * duration_s / MEASURED_DURATION_S


def duration_text(seconds: float) -> str:
    """A duration as people say it: "40 s", "12 min", "3.5 h", "2.1 days"."""
    if seconds < 1:
        return "under 1 s"
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    if seconds < 48 * 3600:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def _axis_length(table: Mapping[str, object]) -> int:
    """How many values a grid axis table declares (0 if it is malformed: refused later)."""
    values, steps = table.get("values"), table.get("steps")
    if isinstance(values, list):
        return len(values)
    return steps if isinstance(steps, int) and not isinstance(steps, bool) and steps > 0 else 0


def _check_size(source: str, points: int, max_points: int | None, duration_s: float,
                metrics: Sequence[str], uncertainty: bool, budget: bool) -> None:  # fmt: skip
    """Refuse a design of more than ``max_points`` points, saying how long it would take."""
    if max_points is None or points <= max_points:
        return
    seconds = core_seconds_per_point(duration_s, metrics, uncertainty, budget) * points
    cores = os.cpu_count() or 1
    allowed = (f"at most {max_points} points (--max-points; this design would take roughly "
               f"{duration_text(seconds / cores)} on {cores} cores: pass --max-points {points} "
               "to run it anyway)")  # fmt: skip
    raise ParameterError("points", points, allowed, source)


def load_sweep(path: str | Path, max_points: int | None = None) -> SweepSpec:
    """The validated sweep of a sweep file (module docstring): ``read_sweep``, then every axis
    value tried on the base (``check_axis_values``).

    Raises:
        ParameterError: naming the file, the section or axis, the field and what is allowed.
    """
    spec = read_sweep(path, max_points)
    check_axis_values(spec)
    return spec


def check_axis_values(spec: SweepSpec) -> None:
    """Each value of each grid axis, and each random axis' extremes, tried on the base scenario
    once (not per point): a bad value raises naming the axis and the value."""
    for axis in spec.grid:
        _try_values(spec.source, spec.base, axis.name, axis.values, "grid axis")
    if spec.random is not None:
        for j, axis in enumerate(spec.random.axes):
            column = spec.random.samples[:, j]
            extremes = sorted({float(column.min()), float(column.max())})
            _try_values(spec.source, spec.base, axis.name, extremes, "random axis")


def read_sweep(path: str | Path, max_points: int | None = None) -> SweepSpec:
    """A sweep file read and checked except for trying each axis value on the base, which
    ``check_axis_values`` does: fast whatever the size, so the size can be told first.

    Args:
        max_points: refuse a design of more points (its size known before any axis is
            expanded or sampled); None: no limit.

    Raises:
        ParameterError: naming the file, the section or axis, the field and what is allowed.
    """
    source = str(path)
    document = read_toml(path, "sweep")
    check_keys(source, "", document, TOP_KEYS, ("sweep", "base"))
    settings = _sweep_settings(source, document["sweep"])  # type: ignore[arg-type]
    base = _with_stored_robot(source, document["base"], Path(path).parent)  # type: ignore[arg-type]
    base_scenario = scenario_from_table(f"{source}: [base]", base)
    if settings.budget and not base_scenario.budget:
        scenario_from_table(f"{source}: [base]", {**base, "budget": "report"})  # type: ignore[dict-item]
    known = axis_names(base)  # type: ignore[arg-type]
    grid_tables = _flatten(f"{source}: [grid]", document.get("grid", {}), set(GRID_KEYS))  # type: ignore[arg-type]
    def check_size(points: int) -> None:
        _check_size(source, points, max_points, base_scenario.duration_s, settings.metrics,
                    settings.uncertainty, settings.budget)  # fmt: skip

    grid = _grid(source, grid_tables, known, check_size)  # type: ignore[arg-type]
    random = None
    if "random" in document:
        size = math.prod(len(a.values) for a in grid)
        random = _random(source, document["random"], grid_tables, known, size, check_size)  # type: ignore[arg-type]
    if not grid and random is None:
        raise ParameterError("grid", None, "a [grid] or a [random] design (or both)", source)
    computed = point_metrics(settings.metrics, settings.budget)
    tolerances = _tolerances(source, document, computed)
    maps = tuple(
        _map(f"{source}: map #{i + 1}", table, grid, computed)
        for i, table in enumerate(document.get("map", []))  # type: ignore[arg-type]
    )
    if not maps and len([a for a in grid if len(a.values) >= 2]) >= 2:
        first, second = [a for a in grid if len(a.values) >= 2][:2]
        maps = (_map(source, {"x": first.name, "y": second.name}, grid, computed),)
    spec = SweepSpec(
        name=settings.name,
        description=settings.description,
        source=source,
        base=base,  # type: ignore[arg-type]
        grid=tuple(grid),
        random=random,
        chunk_size=settings.chunk_size,
        metrics=settings.metrics,
        uncertainty=settings.uncertainty,
        budget=settings.budget,
        tolerances=tolerances,
        maps=maps,
    )
    return spec


@dataclass(frozen=True)
class _Settings:
    """The ``[sweep]`` table, checked."""

    name: str
    description: str
    chunk_size: int
    metrics: tuple[str, ...]
    uncertainty: bool
    budget: bool


def _check_name_length(where: str, name: str) -> None:
    """Each point is a scenario named ``<name>-<index>``: the name leaves room for the index."""
    longest = MAX_NAME_BYTES - len("-") - len(str(DEFAULT_MAX_POINTS * 10))
    if len(name.encode()) > longest:
        allowed = (f"at most {longest} bytes of UTF-8 (each point is a scenario named "
                   f"<name>-<index>, and a scenario name holds {MAX_NAME_BYTES})")  # fmt: skip
        raise ParameterError("name", f"{name[:24]}... ({len(name.encode())} bytes)", allowed,
                             where)  # fmt: skip


def _sweep_settings(source: str, settings: dict[str, object]) -> _Settings:
    check_keys(f"{source}: [sweep]", "", settings, SWEEP_KEYS, ("name",))
    where = f"{source}: [sweep]"
    name = settings["name"]
    if not name or not all(c.isalnum() or c in "_-" for c in name):  # type: ignore[union-attr]
        raise ParameterError("name", name, "letters, digits, '_' and '-' only", where)
    _check_name_length(where, name)  # type: ignore[arg-type]
    chunk_size = settings.get("chunk_size", DEFAULT_CHUNK_SIZE)
    if chunk_size < 1:  # type: ignore[operator]
        raise ParameterError("chunk_size", chunk_size, "an integer >= 1", where)
    metrics = (
        _metric_list(where, "metrics", settings["metrics"], list(METRICS))  # type: ignore[arg-type]
        if "metrics" in settings
        else DEFAULT_METRICS
    )
    uncertainty = settings.get("uncertainty", False)
    budget = settings.get("budget", False)
    if budget and not uncertainty:
        allowed = "false unless uncertainty = true (a budget needs both converged estimates)"
        raise ParameterError("budget", budget, allowed, where)
    description = settings.get("description", "")
    return _Settings(name, description, chunk_size, metrics, uncertainty, budget)  # type: ignore[arg-type]


def _grid(source: str, grid_tables: dict[str, dict[str, object]], known: Sequence[str],
          check_size: Callable[[int], None]) -> list[GridAxis]:  # fmt: skip
    """The grid's axes, the design's size checked before each axis is expanded."""
    grid = []
    size = 1
    for axis_name, table in grid_tables.items():
        _check_axis_name(f"{source}: [grid]", axis_name, known)
        size *= _axis_length(table)
        check_size(size)
        grid.append(_grid_axis(f"{source}: grid axis {axis_name!r}", axis_name, table))
    return grid


def _random(
    source: str,
    table: dict[str, object],
    grid_tables: dict[str, dict[str, object]],
    known: Sequence[str],
    grid_size: int,
    check_size: Callable[[int], None],
) -> RandomDesign:
    """The random design, the design's size checked before anything is sampled."""
    draws = table.get("points") if isinstance(table, dict) else None
    if isinstance(draws, int) and draws > 0:
        check_size(grid_size * draws)
    random = _random_design(source, table)
    for axis in random.axes:
        _check_axis_name(f"{source}: [random.axes]", axis.name, known)
        if axis.name in grid_tables:
            raise ParameterError("axis", axis.name, "an axis not also on the grid",
                                 f"{source}: [random.axes]")  # fmt: skip
    return random


def _tolerances(source: str, document: dict[str, object],
                computed: tuple[str, ...]) -> dict[str, float]:  # fmt: skip
    tolerances = dict(DEFAULT_TOLERANCES) if "tolerance" not in document else {}
    tolerances = {k: v for k, v in tolerances.items() if k in computed}
    for key, value in document.get("tolerance", {}).items():  # type: ignore[attr-defined]
        if key not in computed:
            raise ParameterError(key, value, "a metric this sweep computes: " + ", ".join(computed),
                                 f"{source}: [tolerance]")  # fmt: skip
        if isinstance(value, bool) or not isinstance(value, int | float) or not value > 0:
            raise ParameterError(key, value, "a number > 0", f"{source}: [tolerance]")
        tolerances[key] = float(value)
    return tolerances


def chunks(points: Iterator[Point], size: int) -> Iterator[list[Point]]:
    """Consecutive lists of ``size`` points (the last may be shorter)."""
    iterator = iter(points)
    while chunk := list(itertools.islice(iterator, size)):
        yield chunk
