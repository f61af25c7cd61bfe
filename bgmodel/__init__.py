"""bgmodel: a bond-graph engine (elements, causality, state equations, simulation, drawing).

The engine stands alone (it imports nothing of the project); the paper's differential-drive
robot built with it is the ``reference`` package.

Typical use::

    from bgmodel import BondGraph, Se, I, R, OneJunction, derive_equations, simulate
    g = BondGraph("rl"); g.add(Se("U", 1.0), OneJunction("1"), I("L", 0.1), R("R", 2.0))
    g.bond("U", "1"); g.bond("1", "L"); g.bond("1", "R")
    eq = derive_equations(g); print(eq.to_text())
    result = simulate(eq, (0.0, 1.0)); result.flow("R")

Beyond explicit equations: nonlinear algebraic loops (laws reading each other through
detectors, a diode in series with a resistor) and nonlinear eliminations of dependent storage
are solved by Newton inside the right-hand side (``implicit_solution`` is the same mechanism
for a user's own implicit law), and so are the accelerations of a graph with an IR-field
(``IR``: a multiport whose efforts are a law of its ports' flow derivatives, e.g. a contact
force projected onto a friction cone); sources of t or profiles with ``derivative()`` may drive
dependent storage; ``simulate`` switches which storage keeps the state where a choice turns
singular, and names the law behind a NaN (``DomainError``). Laws that change form along a run
(contact made and lost, stick and slip) are hybrid systems: ``simulate_hybrid`` integrates
named modes joined by guarded transitions with reset maps, and ``filippov_sliding`` gives the
sliding mode on a surface both sides' fields push towards (``bgmodel.hybrid``). A long
right-hand side runs as machine code (``bgmodel.native``, through LLVM), with the values of its
Python to the bit.
"""

from bgmodel.causality import CausalGraph, assign_causality
from bgmodel.elements import (
    GY,
    IR,
    MGY,
    MTF,
    TF,
    C,
    Element,
    I,
    Input,
    OneJunction,
    R,
    Re,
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
    DomainError,
    ImplicitSolveError,
    ModeChangeLimitError,
    SimulationFailedError,
    SingularReductionError,
    SlidingModeError,
)
from bgmodel.expr import (
    TIME,
    absolute,
    cos,
    exp,
    log,
    maximum,
    minimum,
    piecewise,
    sign,
    sin,
    sqrt,
    symbol,
    tanh,
    user_function,
)
from bgmodel.graph import Bond, BondGraph
from bgmodel.hybrid import Guard, HybridResult, Mode, filippov_sliding, simulate_hybrid, to_mode
from bgmodel.implicit import implicit_solution
from bgmodel.simulate import Model, SimulationResult, compile_model, simulate

__all__ = [
    "GY",
    "IR",
    "MGY",
    "MTF",
    "TF",
    "TIME",
    "AlgebraicLoopError",
    "Bond",
    "BondGraph",
    "BondGraphError",
    "C",
    "CausalGraph",
    "CausalityConflictError",
    "DerivativeCausalityError",
    "DomainError",
    "Element",
    "Guard",
    "HybridResult",
    "I",
    "ImplicitSolveError",
    "Input",
    "Mode",
    "ModeChangeLimitError",
    "Model",
    "OneJunction",
    "R",
    "Re",
    "Se",
    "Sf",
    "SimulationFailedError",
    "SimulationResult",
    "SingularReductionError",
    "SlidingModeError",
    "StateEquations",
    "StateVariable",
    "ZeroJunction",
    "absolute",
    "assign_causality",
    "compile_model",
    "cos",
    "derive_equations",
    "exp",
    "filippov_sliding",
    "implicit_solution",
    "log",
    "maximum",
    "minimum",
    "piecewise",
    "sign",
    "simulate",
    "simulate_hybrid",
    "sin",
    "sqrt",
    "symbol",
    "tanh",
    "to_mode",
    "user_function",
]
