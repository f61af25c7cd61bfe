"""The MuJoCo twin's options: how it simulates a scenario (each of these changes the answer)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

from ddxval.errors import ParameterError
from ddxval.scenario import check_one_of
from ddxval.soft_contact import SoftConstraint

Variant = Literal["planar", "free"]
VARIANTS: tuple[str, ...] = get_args(Variant)
Integrator = Literal["euler", "implicit", "implicitfast", "rk4"]
INTEGRATORS: tuple[str, ...] = get_args(Integrator)
WheelGeometry = Literal["sphere", "cylinder"]
WHEEL_GEOMETRIES: tuple[str, ...] = get_args(WheelGeometry)
MAX_TIMESTEP_S = 0.01


@dataclass(frozen=True)
class MujocoOptions:
    """How the MuJoCo twin simulates a scenario.

    Attributes:
        variant: ``planar`` (slides x, y, z and a yaw hinge) or ``free`` (free joint, casters).
        casters: number of passive frictionless casters in the ``free`` variant (1 or 2).
        wheel_geometry: ``sphere`` (one contact point) or ``cylinder`` (line contact, scrub).
        timestep_s: integration step, 0 < timestep_s <= 0.01.
        integrator: MuJoCo integrator.
        solref: contact (timeconst_s, dampratio).
        solimp: contact impedance (dmin, dmax, width_m, midpoint, power).
        impratio: frictional-to-normal impedance ratio.
        noslip_iterations: MuJoCo noslip solver iterations (0 disables it).
        tolerance: MuJoCo's solver tolerance (``mjOption.tolerance``, its default 1e-8): the
            Newton solver stops early once a step's cost improves by less than this. 0 solves
            every step's constraint problem exactly (the error budget's runs; about 1.5x the
            time where friction saturates, nearly free inside the friction cone).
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
    tolerance: float = 1e-8

    def __post_init__(self) -> None:
        where = "mujoco options"
        check_one_of(where, "variant", self.variant, VARIANTS)
        check_one_of(where, "wheel_geometry", self.wheel_geometry, WHEEL_GEOMETRIES)
        check_one_of(where, "integrator", self.integrator, INTEGRATORS)
        if self.casters not in (1, 2) or isinstance(self.casters, bool):
            raise ParameterError("casters", self.casters, "1 or 2", where)
        try:
            constraint = SoftConstraint(self.solref, self.solimp, self.impratio, self.timestep_s)
        except ParameterError as error:
            raise ParameterError(error.field, error.value, error.allowed, where) from error
        if self.timestep_s > MAX_TIMESTEP_S:
            allowed = f"0 < timestep_s <= {MAX_TIMESTEP_S}"
            raise ParameterError("timestep_s", self.timestep_s, allowed, where)
        object.__setattr__(self, "solref", constraint.solref)
        object.__setattr__(self, "solimp", constraint.solimp)
        if isinstance(self.noslip_iterations, bool) or not isinstance(self.noslip_iterations, int):
            raise ParameterError(
                "noslip_iterations", self.noslip_iterations, "an integer >= 0", where
            )
        if self.noslip_iterations < 0:
            raise ParameterError(
                "noslip_iterations", self.noslip_iterations, "an integer >= 0", where
            )

        tolerance = self.tolerance
        if isinstance(tolerance, bool) or not isinstance(tolerance, (int, float)):
            raise ParameterError("tolerance", tolerance, "a finite number >= 0", where)
        if not math.isfinite(tolerance) or tolerance < 0:
            raise ParameterError("tolerance", tolerance, "a finite number >= 0", where)
        object.__setattr__(self, "tolerance", float(tolerance))

    @property
    def soft_constraint(self) -> SoftConstraint:
        """The wheel-floor contact's constraint settings, as MuJoCo reads them."""
        return SoftConstraint(self.solref, self.solimp, self.impratio, self.timestep_s)
