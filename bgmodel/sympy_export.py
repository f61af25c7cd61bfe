"""Conversion of engine expressions and state equations to sympy, for inspection and as an
independent check of the engine's own algebra (sympy is needed only when this is used).

Symbols become real sympy symbols of the same name; functions map to sympy's (user functions
to undefined sympy functions of their name), piecewise expressions to ``sympy.Piecewise``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from bgmodel.expr import Add, Const, Expr, Func, Mul, Piecewise, Pow, Sym, postorder

if TYPE_CHECKING:
    from bgmodel.equations import StateEquations


def _sympy() -> Any:
    try:
        import sympy
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise ImportError("to_sympy needs sympy: pip install sympy") from exc
    return sympy


def to_sympy(expr: Expr) -> Any:
    """``expr`` as a sympy expression."""
    sp = _sympy()
    builtins = {  # built-in names cannot be redefined, so a name says which function
        "sin": sp.sin, "cos": sp.cos, "tanh": sp.tanh, "exp": sp.exp, "log": sp.log,
        "sqrt": sp.sqrt, "sign": sp.sign, "abs": sp.Abs, "max": sp.Max, "min": sp.Min,
    }  # fmt: skip
    done: dict[int, Any] = {}
    for node in postorder([expr]):
        done[id(node)] = _convert(sp, builtins, node, done)
    return done[id(expr)]


def _number(sp: Any, value: float) -> Any:
    return sp.Integer(int(value)) if float(value).is_integer() else sp.Float(value)


def _convert(sp: Any, builtins: dict[str, Any], node: Expr, done: dict[int, Any]) -> Any:
    if isinstance(node, Const):
        return _number(sp, node.value)
    if isinstance(node, Sym):
        return sp.Symbol(node.name, real=True)
    if isinstance(node, Add):
        return sp.Add(*(done[id(t)] for t in node.terms))
    if isinstance(node, Mul):
        return sp.Mul(*(done[id(f)] for f in node.factors))
    if isinstance(node, Pow):
        exponent = node.exponent
        rational = sp.Integer(exponent) if isinstance(exponent, int) else sp.Rational(exponent)
        return sp.Pow(done[id(node.base)], rational)
    if isinstance(node, Func):
        args = [done[id(a)] for a in node.args]
        return builtins.get(node.name, sp.Function(node.name))(*args)
    if isinstance(node, Piecewise):
        pieces = []
        for value, c in zip(node.values, node.conditions, strict=True):
            lhs, rhs = done[id(c.lhs)], done[id(c.rhs)]
            pieces.append((done[id(value)], lhs < rhs if c.op == "<" else lhs <= rhs))
        pieces.append((done[id(node.otherwise)], True))
        return sp.Piecewise(*pieces)
    raise TypeError(node)


def equations_to_sympy(equations: StateEquations) -> dict[Any, Any]:
    """State symbol -> derivative, as sympy objects, in the order of the states."""
    return {to_sympy(s.symbol): to_sympy(d) for s, d in zip(
        equations.states, equations.derivatives, strict=True)}  # fmt: skip


__all__ = ["equations_to_sympy", "to_sympy"]
