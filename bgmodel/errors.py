"""Errors of the bond-graph engine, each a class users can catch by name.

The engine stands alone: these are its only errors, and nothing here knows of the projects
that use it (they translate ``SimulationFailedError`` into their own errors if they wish).
"""

from __future__ import annotations


class BondGraphError(ValueError):
    """A graph that is malformed (unknown element, wrong number or orientation of bonds...)."""


class CausalityConflictError(BondGraphError):
    """Two elements impose the same variable (e.g. two effort sources on one 0-junction)."""

    def __init__(self, message: str, elements: tuple[str, ...]) -> None:
        self.elements = elements
        super().__init__(message)


class DerivativeCausalityError(BondGraphError):
    """Storage elements in derivative causality that the engine cannot reduce."""

    def __init__(self, message: str, elements: tuple[str, ...]) -> None:
        self.elements = elements
        super().__init__(message)


class AlgebraicLoopError(BondGraphError):
    """An algebraic loop the engine cannot solve (nonlinear, or singular)."""

    def __init__(self, message: str, bonds: tuple[str, ...]) -> None:
        self.bonds = bonds
        super().__init__(message)


class SimulationFailedError(RuntimeError):
    """A simulation that produced no trustworthy result.

    Attributes:
        time_s: the simulated time reached when it failed.
        reason: why, in the solver's words or the engine's (e.g. a singular reduction).
    """

    def __init__(self, time_s: float, reason: str) -> None:
        self.time_s = time_s
        self.reason = reason
        super().__init__(f"simulation failed at t = {time_s:.6g} s: {reason}")


class SingularReductionError(SimulationFailedError):
    """The state equations divide by an expression that reached zero along the run: the
    chosen independent states are a singular coordinate there (e.g. a dependent inertia whose
    flow is recovered through a modulated transformer whose modulus vanishes).

    Attributes:
        denominator: the expression, as text.
        elements: the elements whose reduction divides by it.
    """

    def __init__(self, time_s: float, denominator: object, elements: tuple[str, ...],
                 why: str) -> None:  # fmt: skip
        self.denominator = str(denominator)
        self.elements = elements
        super().__init__(
            time_s,
            f"the state equations divide by {self.denominator}, which reached zero: {why}",
        )
