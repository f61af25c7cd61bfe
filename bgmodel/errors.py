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


class ImplicitSolveError(SimulationFailedError):
    """Newton's method found no solution of an implicit system inside the equations (a
    nonlinear algebraic loop, a nonlinear elimination of dependent storage, an implicit law).

    Attributes:
        system: what the system is, e.g. "the algebraic loop through bonds b1, b2".
        arguments: the values of the symbols it depends on where it failed.
    """

    def __init__(self, system: str, arguments: dict[str, float],
                 time_s: float = float("nan")) -> None:  # fmt: skip
        self.system = system
        self.arguments = dict(arguments)
        shown = ", ".join(f"{k} = {v:.6g}" for k, v in list(self.arguments.items())[:8])
        super().__init__(
            time_s,
            f"Newton's method did not converge on {system}"
            + (f" (at {shown})" if shown else "")
            + "; its residuals may have no root there, or the previous solution is too far",
        )

    def at(self, time_s: float) -> ImplicitSolveError:
        """The same error, at the simulated time it happened."""
        return ImplicitSolveError(self.system, self.arguments, float(time_s))


class DomainError(SimulationFailedError):
    """A law left its domain along a run (the log of a negative amount, the square root of a
    negative number, a division by zero), so the state equations are NaN or infinite.

    Attributes:
        element: the element whose law it is ("" if the failing operation is in no law).
        operation: the failing sub-expression, as text.
        values: the values of what it depends on (states, inputs) at that time.
    """

    def __init__(self, time_s: float, element: str, operation: str, detail: str,
                 values: dict[str, float]) -> None:  # fmt: skip
        self.element = element
        self.operation = operation
        self.values = dict(values)
        where = f"the law of {element}" if element else "the state equations"
        shown = ", ".join(f"{k} = {v:.6g}" for k, v in list(self.values.items())[:8])
        super().__init__(
            time_s,
            f"{where} left its domain: {operation} {detail}" + (f" (at {shown})" if shown else ""),
        )


class ModeChangeLimitError(SimulationFailedError):
    """A hybrid run (``bgmodel.hybrid``) that changed mode more often than allowed: usually a
    Zeno accumulation (impacts ever closer together) or a chatter across a surface that a
    sliding mode should hold.

    Attributes:
        limit: the number of mode changes allowed.
    """

    def __init__(self, time_s: float, limit: int) -> None:
        self.limit = limit
        super().__init__(
            time_s,
            f"more than {limit} mode changes (a Zeno accumulation, or a chatter that a sliding "
            "mode would hold?)",
        )


class SlidingModeError(ValueError):
    """No Filippov sliding mode on a surface that does not attract both vector fields."""
