"""Errors of the bond-graph engine, each a class users can catch by name."""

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
