"""A scenario: what both simulators are asked to simulate, as plain validated data.

A ``Scenario`` holds the robot parameters (friction coefficient included), the two motor
voltage profiles, the duration and output sample period, and one options record per simulator:
``ReferenceOptions`` for the bond-graph reference (contact law, solver) and ``MujocoOptions`` for
the MuJoCo twin (chassis variant, integrator, timestep, contact softness). The simulators read
only their own options; neither knows the other exists.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.voltage import Constant, VoltageProfile

ContactLaw = Literal["paper", "coulomb", "rigid"]
CONTACT_LAWS: tuple[str, ...] = get_args(ContactLaw)
Variant = Literal["planar", "free"]
VARIANTS: tuple[str, ...] = get_args(Variant)
Integrator = Literal["euler", "implicit", "implicitfast", "rk4"]
INTEGRATORS: tuple[str, ...] = get_args(Integrator)
WheelGeometry = Literal["sphere", "cylinder"]
WHEEL_GEOMETRIES: tuple[str, ...] = get_args(WheelGeometry)


def _positive(where: str, name: str, value: float) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "a real number > 0", where)
    if not math.isfinite(value) or value <= 0:
        raise ParameterError(name, value, "a finite number > 0", where)


def _one_of(where: str, name: str, value: object, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ParameterError(name, value, "one of " + ", ".join(map(repr, allowed)), where)


@dataclass(frozen=True)
class ReferenceOptions:
    """How the bond-graph reference simulates a scenario.

    Attributes:
        contact_law: wheel-ground law. ``paper``: linear damper F = S*slip with the paper's
            S = mu*m*g/2 read as N s/m (an implied 1 m/s velocity scale). ``coulomb``:
            F = mu*N*tanh(slip/slip_scale_m_s). ``rigid``: no slip (derivative causality).
        slip_scale_m_s: the coulomb law's regularising velocity v_s.
        method: a ``scipy.integrate.solve_ivp`` method name.
        rtol, atol: solver tolerances.
    """

    contact_law: ContactLaw = "paper"
    slip_scale_m_s: float = 0.01
    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10

    def __post_init__(self) -> None:
        where = "reference options"
        _one_of(where, "contact_law", self.contact_law, CONTACT_LAWS)
        _one_of(where, "method", self.method, ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA"))
        for name in ("slip_scale_m_s", "rtol", "atol"):
            _positive(where, name, getattr(self, name))


@dataclass(frozen=True)
class MujocoOptions:
    """How the MuJoCo twin simulates a scenario (each of these changes the answer).

    Attributes:
        variant: ``planar`` (slides x, y, z and a yaw hinge) or ``free`` (free joint, casters).
        casters: number of passive frictionless casters in the ``free`` variant (1 or 2).
        wheel_geometry: ``sphere`` (one contact point) or ``cylinder`` (line contact, scrub).
        timestep_s: integration step.
        integrator: MuJoCo integrator.
        solref: contact (timeconst_s, dampratio).
        solimp: contact impedance (dmin, dmax, width_m, midpoint, power).
        impratio: frictional-to-normal impedance ratio.
        noslip_iterations: MuJoCo noslip solver iterations (0 disables it).
    """

    variant: Variant = "planar"
    casters: int = 2
    wheel_geometry: WheelGeometry = "sphere"
    timestep_s: float = 0.001
    integrator: Integrator = "implicitfast"
    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    impratio: float = 1.0
    noslip_iterations: int = 0

    def __post_init__(self) -> None:
        where = "mujoco options"
        _one_of(where, "variant", self.variant, VARIANTS)
        _one_of(where, "wheel_geometry", self.wheel_geometry, WHEEL_GEOMETRIES)
        _one_of(where, "integrator", self.integrator, INTEGRATORS)
        if self.casters not in (1, 2):
            raise ParameterError("casters", self.casters, "1 or 2", where)
        _positive(where, "timestep_s", self.timestep_s)
        if self.timestep_s > 0.01:
            raise ParameterError("timestep_s", self.timestep_s, "0 < timestep_s <= 0.01", where)
        object.__setattr__(self, "solref", tuple(float(v) for v in self.solref))
        object.__setattr__(self, "solimp", tuple(float(v) for v in self.solimp))
        if len(self.solref) != 2:
            raise ParameterError(
                "solref", self.solref, "two numbers (timeconst_s, dampratio)", where
            )
        for name, value in zip(("solref[0]", "solref[1]"), self.solref, strict=True):
            _positive(where, name, value)
        if len(self.solimp) != 5:
            raise ParameterError("solimp", self.solimp, "five numbers", where)
        dmin, dmax, width, mid, power = self.solimp
        if not (0 < dmin < 1 and 0 < dmax < 1 and dmin <= dmax):
            raise ParameterError("solimp", self.solimp, "0 < dmin <= dmax < 1", where)
        if not (width > 0 and 0 < mid < 1 and power >= 1):
            raise ParameterError(
                "solimp", self.solimp, "width > 0, 0 < midpoint < 1, power >= 1", where
            )
        _positive(where, "impratio", self.impratio)
        if isinstance(self.noslip_iterations, bool) or not isinstance(self.noslip_iterations, int):
            raise ParameterError(
                "noslip_iterations", self.noslip_iterations, "an integer >= 0", where
            )
        if self.noslip_iterations < 0:
            raise ParameterError(
                "noslip_iterations", self.noslip_iterations, "an integer >= 0", where
            )


@dataclass(frozen=True)
class Scenario:
    """One experiment: parameters, voltages, duration and per-simulator options.

    Attributes:
        name: short identifier (letters, digits, ``_`` and ``-``).
        description: one sentence for reports.
        duration_s: simulated time, 0 < duration_s <= 3600.
        left_voltage: U1(t), the left motor (wheel 1) terminal voltage.
        right_voltage: U2(t), the right motor (wheel 2) terminal voltage.
        parameters: the robot; ``parameters.friction_coefficient`` is the scenario's mu.
        sample_period_s: spacing of the common output time grid.
        reference: bond-graph reference options.
        mujoco: MuJoCo twin options.
    """

    name: str
    duration_s: float
    left_voltage: VoltageProfile
    right_voltage: VoltageProfile
    description: str = ""
    parameters: RobotParameters = PAPER_PARAMETERS
    sample_period_s: float = 0.01
    reference: ReferenceOptions = field(default_factory=ReferenceOptions)
    mujoco: MujocoOptions = field(default_factory=MujocoOptions)

    def __post_init__(self) -> None:
        where = f"scenario {self.name!r}"
        if not self.name or not all(c.isalnum() or c in "_-" for c in self.name):
            raise ParameterError("name", self.name, "letters, digits, '_' and '-' only", where)
        _positive(where, "duration_s", self.duration_s)
        if self.duration_s > 3600:
            raise ParameterError("duration_s", self.duration_s, "0 < duration_s <= 3600", where)
        _positive(where, "sample_period_s", self.sample_period_s)
        if self.sample_period_s > self.duration_s:
            raise ParameterError(
                "sample_period_s", self.sample_period_s, f"<= duration_s = {self.duration_s}", where
            )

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

    def replace(self, **changes: object) -> Scenario:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)  # type: ignore[arg-type]


def paper_scenario(
    name: str, left_V: float, right_V: float, mu: float = 0.6, duration_s: float = 20.0
) -> Scenario:
    """A constant-voltage scenario of the paper's kind (Figs. 4 to 6)."""
    return Scenario(
        name=name,
        description=f"U1 = {left_V:g} V, U2 = {right_V:g} V, mu = {mu:g}",
        duration_s=duration_s,
        left_voltage=Constant(left_V),
        right_voltage=Constant(right_V),
        parameters=PAPER_PARAMETERS.replace(friction_coefficient=mu),
    )
