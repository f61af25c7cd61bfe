"""Tracing a NaN or an infinity in the state equations back to the law that produced it.

A law evaluated outside its domain (the log of a negative amount, the square root of a
negative number, a division by zero) makes the derivatives NaN or infinite, and a solver then
fails far from the cause, or returns NaN silently. When the right-hand side is not finite,
``domain_error`` evaluates every sub-expression of the equations at that point and finds the
innermost one that is not finite while all its arguments are: the operation that left its
domain. The element whose law contains it (the smallest such law), the operation, its
arguments' values and the symbols it depends on make a ``DomainError``. This runs only on
failure; the normal path pays one finiteness check of the derivatives per call.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

import numpy as np

from bgmodel.codegen import Compiled
from bgmodel.equations import StateEquations
from bgmodel.errors import DomainError
from bgmodel.expr import Const, Expr, Func, Pow, Sym, children, postorder, to_text


class Model(Protocol):
    """What is needed of a compiled model (``bgmodel.simulate.Model``)."""

    equations: StateEquations

    def cached(self, name: str, outputs: Sequence[Expr]) -> Compiled: ...


def domain_error(
    model: Model, t: float, x: Sequence[float], p: Sequence[object], u: Sequence[object]
) -> DomainError | None:
    """The error describing why the derivatives are not finite at (t, x), or None if they
    are (or if no single operation is to blame, e.g. a sum overflowing)."""
    eq = model.equations
    nodes = [n for n in postorder(eq.derivatives) if not isinstance(n, Const)]
    compiled = model.cached("diagnose", nodes)
    with np.errstate(all="ignore"):
        raw = compiled(t, np.asarray(x, dtype=float), p, u)
    values = {id(n): float(np.ravel(np.asarray(v, dtype=float))[0]) for n, v in zip(nodes, raw,
              strict=True)}  # fmt: skip
    for node in nodes:
        if np.isfinite(values[id(node)]):
            continue
        kids = [k for k in children(node) if not isinstance(k, Const)]
        if all(np.isfinite(values[id(k)]) for k in kids):
            return _describe(model, t, node, values)
    return None


def _describe(model: Model, t: float, node: Expr, values: dict[int, float]) -> DomainError:
    value = values[id(node)]
    if isinstance(node, Sym):
        operation = f"the {node.kind} {node.name}"
        detail = f"is {value}"
    elif isinstance(node, Func):
        operation = to_text(node)
        shown = ", ".join(f"{to_text(a)} = {_value(a, values):.6g}" for a in node.args)
        detail = f"is {value} for {shown}"
    elif isinstance(node, Pow) and node.exponent < 0:
        operation = to_text(node)
        detail = f"divides by {to_text(node.base)} = {_value(node.base, values):.6g}"
    elif isinstance(node, Pow):
        operation = to_text(node)
        detail = f"is {value} for {to_text(node.base)} = {_value(node.base, values):.6g}"
    else:
        operation = to_text(node)
        detail = f"overflows to {value}"
    symbols = sorted((s for s in postorder([node]) if isinstance(s, Sym) and s.kind != "param"),
                     key=lambda s: s.name)  # fmt: skip
    at = {s.name: values[id(s)] for s in symbols if id(s) in values}
    return DomainError(t, _owner(model, node), operation, detail, at)


def _value(e: Expr, values: dict[int, float]) -> float:
    return e.value if isinstance(e, Const) else values[id(e)]


def _owner(model: Model, node: Expr) -> str:
    """The label of the element with the smallest law containing ``node`` ("" if none)."""
    eq = model.equations
    best: tuple[int, str] | None = None
    for name, exprs in eq.laws.items():
        inside = postorder(exprs)
        if any(n is node for n in inside) and (best is None or len(inside) < best[0]):
            best = (len(inside), name)
    if best is None:
        return ""
    graph = eq.causality.graph if eq.causality is not None else None
    return graph.elements[best[1]].label if graph is not None else best[1]


__all__ = ["domain_error"]
