"""The MuJoCo twin's options: how it simulates a scenario (each of these changes the answer)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

from ddxval.errors import ParameterError
from ddxval.scenario import check_one_of
from ddxval.soft_contact import CONES, Cone, SoftConstraint

Variant = Literal["planar", "free"]
VARIANTS: tuple[str, ...] = get_args(Variant)
Integrator = Literal["euler", "implicit", "implicitfast", "rk4"]
INTEGRATORS: tuple[str, ...] = get_args(Integrator)
WheelGeometry = Literal["sphere", "cylinder", "capsule", "ellipsoid"]
WHEEL_GEOMETRIES: tuple[str, ...] = get_args(WheelGeometry)
Solver = Literal["newton", "cg", "pgs"]
SOLVERS: tuple[str, ...] = get_args(Solver)
CONDIMS: tuple[int, ...] = (3, 4, 6)
"""Contact dimensionalities of the wheels: sliding friction (3), and torsional (4), and rolling
(6) friction as well."""
MAX_TIMESTEP_S = 0.01


@dataclass(frozen=True)
class MujocoOptions:
    """How the MuJoCo twin simulates a scenario.

    Attributes:
        variant: ``planar`` (slides x, y, z and a yaw hinge) or ``free`` (free joint, casters).
        casters: number of passive frictionless casters in the ``free`` variant (1 or 2).
        wheel_geometry: the wheel's collision shape: ``sphere`` (one contact point below its
            centre), ``cylinder`` or ``capsule`` (two contact points, at the ends of the line it
            touches the floor along: a turning wheel scrubs), ``ellipsoid`` (semi-axes r, half
            the wheel width, r: one contact point, found by MuJoCo's convex collision).
        timestep_s: integration step, 0 < timestep_s <= 0.01.
        integrator: MuJoCo integrator.
        solref: contact (timeconst_s, dampratio).
        solimp: contact impedance (dmin, dmax, width_m, midpoint, power).
        impratio: frictional-to-normal impedance ratio.
        cone: MuJoCo's friction cone, ``elliptic`` or ``pyramidal`` (MuJoCo's own default).
        condim: the wheel contacts' dimensionality: 3 (sliding friction), 4 (and torsional
            friction about the contact normal), 6 (and rolling friction about both tangents).
        torsional_friction_m: the wheel geoms' ``friction[1]``, m (MuJoCo's default 0.005):
            the torsional friction's torque per newton of normal force (condim 4 and 6).
        rolling_friction_m: the wheel geoms' ``friction[2]``, m (MuJoCo's default 0.0001):
            the rolling friction's torque per newton of normal force (condim 6).
        solver: MuJoCo's constraint solver, ``newton``, ``cg`` or ``pgs``.
        iterations: the solver's iteration cap (``mjOption.iterations``, default 100).
        ls_iterations: the line search's iteration cap of the Newton and CG solvers
            (``mjOption.ls_iterations``, default 50).
        noslip_iterations: the cap on MuJoCo's noslip sweeps (0 disables it): after the main
            solver, Gauss-Seidel sweeps over the contacts' friction rows with their regularisers
            R set to 0, from the main solver's forces, so that the wheels' contact points do
            not creep (``mjOption.noslip_iterations``).
        noslip_tolerance: the noslip sweeps stop once one improves the friction rows' cost by
            less than this (scaled as the main solver's; ``mjOption.noslip_tolerance``, MuJoCo's
            default 1e-6).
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
    cone: Cone = "elliptic"
    condim: int = 3
    torsional_friction_m: float = 0.005
    rolling_friction_m: float = 0.0001
    solver: Solver = "newton"
    iterations: int = 100
    ls_iterations: int = 50
    noslip_iterations: int = 0
    noslip_tolerance: float = 1e-6
    tolerance: float = 1e-8

    def __post_init__(self) -> None:
        where = "mujoco options"
        check_one_of(where, "variant", self.variant, VARIANTS)
        check_one_of(where, "wheel_geometry", self.wheel_geometry, WHEEL_GEOMETRIES)
        check_one_of(where, "integrator", self.integrator, INTEGRATORS)
        check_one_of(where, "cone", self.cone, CONES)
        check_one_of(where, "solver", self.solver, SOLVERS)
        if self.condim not in CONDIMS or isinstance(self.condim, bool):
            raise ParameterError("condim", self.condim, "3, 4 or 6", where)
        for name in ("torsional_friction_m", "rolling_friction_m"):
            object.__setattr__(self, name, _non_negative(where, name, getattr(self, name)))
        for name, least in (("iterations", 1), ("ls_iterations", 1), ("noslip_iterations", 0)):
            _check_count(where, name, getattr(self, name), least)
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
        for name in ("tolerance", "noslip_tolerance"):
            object.__setattr__(self, name, _non_negative(where, name, getattr(self, name)))

    @property
    def soft_constraint(self) -> SoftConstraint:
        """The wheel-floor contact's constraint settings, as MuJoCo reads them."""
        return SoftConstraint(self.solref, self.solimp, self.impratio, self.timestep_s, self.cone)


def _non_negative(where: str, name: str, value: object) -> float:
    """A finite number >= 0 (not a bool) as a float, else ParameterError naming the field."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(name, value, "a finite number >= 0", where)
    if not math.isfinite(value) or value < 0:
        raise ParameterError(name, value, "a finite number >= 0", where)
    return float(value)


def _check_count(where: str, name: str, value: object, least: int) -> None:
    """An integer (not a bool) >= ``least``, else ParameterError naming the field."""
    if isinstance(value, bool) or not isinstance(value, int) or value < least:
        raise ParameterError(name, value, f"an integer >= {least}", where)
