"""bgmodel: a bond-graph engine (elements, causality, state equations, simulation, drawing)
and, built with it, the seed paper's differential-drive robot as the reference simulator.

Typical use::

    from bgmodel import BondGraph, Se, I, R, OneJunction, derive_equations, simulate
    g = BondGraph("rl"); g.add(Se("U", 1.0), OneJunction("1"), I("L", 0.1), R("R", 2.0))
    g.bond("U", "1"); g.bond("1", "L"); g.bond("1", "R")
    eq = derive_equations(g); print(eq.to_text())
    result = simulate(eq, (0.0, 1.0))
"""

from bgmodel.causality import CausalGraph, assign_causality
from bgmodel.elements import (
    GY,
    MGY,
    MTF,
    TF,
    C,
    Element,
    I,
    Input,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
)
from bgmodel.equations import StateEquations, StateVariable, derive_equations
from bgmodel.errors import (
    AlgebraicLoopError,
    BondGraphError,
    CausalityConflictError,
    DerivativeCausalityError,
    SimulationFailedError,
)
from bgmodel.expr import cos, exp, sin, sqrt, tanh, user_function
from bgmodel.graph import Bond, BondGraph
from bgmodel.simulate import Model, SimulationResult, compile_model, simulate

__all__ = [
    "GY",
    "MGY",
    "MTF",
    "TF",
    "AlgebraicLoopError",
    "Bond",
    "BondGraph",
    "BondGraphError",
    "C",
    "CausalGraph",
    "CausalityConflictError",
    "DerivativeCausalityError",
    "Element",
    "I",
    "Input",
    "Model",
    "OneJunction",
    "R",
    "Se",
    "Sf",
    "SimulationFailedError",
    "SimulationResult",
    "StateEquations",
    "StateVariable",
    "ZeroJunction",
    "assign_causality",
    "compile_model",
    "cos",
    "derive_equations",
    "exp",
    "simulate",
    "sin",
    "sqrt",
    "tanh",
    "user_function",
]
