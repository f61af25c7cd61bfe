"""A scenario: what every simulator is asked to simulate, as plain validated data.

A ``Scenario`` holds the robot parameters (friction coefficient included), the two motor
voltage profiles, the duration and output sample period, and one options record per simulator,
keyed by the simulator's name (``options["mujoco"]``, ``options["reference"]``...). Each
simulator defines its own options record and reads only its own entry; none knows the others
exist. A simulator without an entry runs on its defaults.

A scenario may carry a user's own ``robot`` (``ddxval.scenario_robot.ScenarioRobot``): both
simulators are then built from it, ``parameters`` holds its numbers
(``ddxval.robot_file.Robot.shared_parameters``), and the two profiles are its actuators'
commands, in their own control unit (``command_unit``: V for DC motors, N m before the gear for
torque motors, rad/s for velocity servos).

Four fields declare what a study does with the scenario (read by ``compare``, ignored by the
simulators): ``budget`` (explain its divergence step by step: ``check`` when the explanation
must close, ``report`` to show how far it gets), ``group`` (scenarios that share a group name
form one finding, e.g. a friction sweep), ``baseline`` (the scenario this one changes one
assumption of) and ``paper_figures`` (the seed paper's figures it reproduces).
"""

from __future__ import annotations

import dataclasses
import math
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TypeVar

import numpy as np
from numpy.typing import NDArray

from ddxval.checks import check_one_of, check_positive
from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.scenario_robot import ScenarioRobot
from ddxval.voltage import Constant, VoltageProfile

Options = TypeVar("Options")
BUDGET_ROLES: tuple[str, ...] = ("", "check", "report")
"""``Scenario.budget``: none, a budget that must close, a budget shown for what it reaches."""
PAPER_FIGURES: tuple[int, ...] = (4, 5, 6)
"""The seed paper's result figures a scenario can reproduce (``Scenario.paper_figures``)."""
FILE_NAME_MAX_BYTES = 255
"""The longest file name Linux file systems (ext4, xfs, btrfs, tmpfs) hold: NAME_MAX, bytes."""
NAME_DECORATION = ".scenario_.png.XXXXXXXX.tmp"
"""What surrounds a scenario name in the longest file name made from it: the report's figure
``scenario_<name>.png``, written under the temporary name ``.scenario_<name>.png.<8>.tmp``."""
MAX_NAME_BYTES = FILE_NAME_MAX_BYTES - len(NAME_DECORATION)
"""The longest scenario name, in UTF-8 bytes (228: 228 ASCII letters, 76 CJK characters), so
that every file named after a scenario can be written."""


def _check_name(where: str, field_name: str, value: object, *, empty_ok: bool = False) -> None:
    if not isinstance(value, str) or (not value and not empty_ok):
        raise ParameterError(field_name, value, "a non-empty name", where)
    if not all(c.isalnum() or c in "_-" for c in value):
        raise ParameterError(field_name, value, "letters, digits, '_' and '-' only", where)
    size = len(value.encode())
    if size > MAX_NAME_BYTES:
        shown = f"{value[:24]}... ({size} bytes)"
        allowed = (f"at most {MAX_NAME_BYTES} bytes of UTF-8 (files are named after it and a file "
                   f"name holds {FILE_NAME_MAX_BYTES})")  # fmt: skip
        raise ParameterError(field_name, shown, allowed, where)


@dataclass(frozen=True)
class Scenario:
    """One experiment: parameters, voltages, duration, per-simulator options, study roles.

    Attributes:
        name: short identifier (letters, digits, ``_`` and ``-``).
        duration_s: simulated time, 0 < duration_s <= 3600.
        left_voltage: U1(t), the left motor (wheel 1) terminal voltage (with a ``robot``, its
            left actuator's command, in ``command_unit``).
        right_voltage: U2(t), the right motor (wheel 2) terminal voltage (or command).
        description: one sentence for reports.
        parameters: the robot; ``parameters.friction_coefficient`` is the scenario's mu.
        sample_period_s: spacing of the common output time grid.
        options: simulator name -> that simulator's options record (read-only mapping).
        budget: ``""`` (no error budget), ``"check"`` (an error budget that must close) or
            ``"report"`` (an error budget shown for how far it gets).
        group: name of the finding group this scenario belongs to ("" for none).
        baseline: name of the scenario this one varies one assumption of ("" for none).
        paper_figures: which of the seed paper's Figs. 4, 5, 6 this scenario is part of.
        robot: a user's own robot both simulators are built from, or None for the paper's.
    """

    name: str
    duration_s: float
    left_voltage: VoltageProfile
    right_voltage: VoltageProfile
    description: str = ""
    parameters: RobotParameters = PAPER_PARAMETERS
    sample_period_s: float = 0.01
    options: Mapping[str, object] = field(default_factory=dict)
    budget: str = ""
    group: str = ""
    baseline: str = ""
    paper_figures: tuple[int, ...] = ()
    robot: ScenarioRobot | None = None

    def __post_init__(self) -> None:
        where = f"scenario {self.name!r}" if len(str(self.name)) <= 40 else "scenario"
        _check_name(where, "name", self.name)
        check_positive(where, "duration_s", self.duration_s)
        if self.duration_s > 3600:
            raise ParameterError("duration_s", self.duration_s, "0 < duration_s <= 3600", where)
        check_positive(where, "sample_period_s", self.sample_period_s)
        if self.sample_period_s > self.duration_s:
            raise ParameterError(
                "sample_period_s", self.sample_period_s, f"<= duration_s = {self.duration_s}", where
            )
        check_one_of(where, "budget", self.budget, BUDGET_ROLES)
        _check_name(where, "group", self.group, empty_ok=True)
        _check_name(where, "baseline", self.baseline, empty_ok=True)
        if self.baseline == self.name:
            raise ParameterError("baseline", self.baseline, "another scenario's name", where)
        figures = tuple(self.paper_figures)
        if any(f not in PAPER_FIGURES or isinstance(f, bool) for f in figures):
            allowed = "a list of " + ", ".join(map(str, PAPER_FIGURES))
            raise ParameterError("paper_figures", list(figures), allowed, where)
        object.__setattr__(self, "paper_figures", tuple(sorted(set(figures))))
        object.__setattr__(self, "options", types.MappingProxyType(dict(self.options)))
        if self.robot is not None and not isinstance(self.robot, ScenarioRobot):
            raise ParameterError("robot", self.robot, "a ScenarioRobot, or None", where)

    @property
    def command_unit(self) -> str:
        """The unit of the two command profiles: V, or the robot's actuators' control unit."""
        return "V" if self.robot is None else self.robot.robot.actuator.command_unit

    @property
    def friction_coefficient(self) -> float:
        """The scenario's wheel-ground friction coefficient mu."""
        return self.parameters.friction_coefficient

    @property
    def sample_times_s(self) -> NDArray[np.float64]:
        """The output grid 0, dt, 2 dt, ..., ending exactly at duration_s, shape (n_samples,)."""
        n = math.floor(self.duration_s / self.sample_period_s + 1e-9)
        t = np.arange(n + 1) * self.sample_period_s
        if self.duration_s - t[-1] > 1e-9 * self.duration_s:
            t = np.append(t, self.duration_s)
        t[-1] = self.duration_s
        return t

    def sample_steps(self, time_step_s: float, option: str) -> NDArray[np.int64]:
        """The step count n_k of each sample time t_k = n_k dt of a fixed-step simulator;
        ``ParameterError`` naming its ``option`` if dt does not divide every sample time."""
        t = self.sample_times_s
        steps = np.rint(t / time_step_s)
        if np.any(np.abs(steps * time_step_s - t) > 1e-9 * np.maximum(1.0, t)):
            raise ParameterError(
                option,
                time_step_s,
                f"a divisor of every sample time (sample_period_s = {self.sample_period_s}, "
                f"duration_s = {self.duration_s})",
                f"scenario {self.name!r}",
            )
        return steps.astype(np.int64)

    def options_for(self, simulator: str, options_type: type[Options]) -> Options:
        """The options record of ``simulator``, or ``options_type()`` (its defaults) if none."""
        options = self.options.get(simulator)
        if options is None:
            return options_type()
        if not isinstance(options, options_type):
            raise ParameterError(
                f"options[{simulator!r}]", options, f"a {options_type.__name__}", self.name
            )
        return options

    def with_options(self, simulator: str, options: object) -> Scenario:
        """A copy whose options record for ``simulator`` is ``options``."""
        return self.replace(options={**self.options, simulator: options})

    def replace(self, **changes: object) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]

    def __reduce__(self) -> tuple[object, tuple[dict[str, object]]]:
        """Pickle with the options as a plain dict (a read-only mapping view cannot be)."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        values["options"] = dict(self.options)
        return _scenario_from_fields, (values,)


def _scenario_from_fields(values: dict[str, object]) -> Scenario:
    return Scenario(**values)  # type: ignore[arg-type]


def paper_scenario(
    name: str, left_V: float, right_V: float, mu: float = 0.6, duration_s: float = 20.0
) -> Scenario:
    """A constant-voltage scenario of the paper's kind (Figs. 4 to 6), simulators' defaults."""
    return Scenario(
        name=name,
        description=f"U1 = {left_V:g} V, U2 = {right_V:g} V, mu = {mu:g}",
        duration_s=duration_s,
        left_voltage=Constant(left_V),
        right_voltage=Constant(right_V),
        parameters=PAPER_PARAMETERS.replace(friction_coefficient=mu),
    )
