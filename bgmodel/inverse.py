"""Numerical inversion of a one-variable constitutive law, as an expression function.

A resistor given as ``e = phi(f)`` whose causality needs ``f = phi^-1(e)`` (an orifice written
P = phi(Q) between two tanks) gets ``inverse_function``: a ``Function`` of (e, *others) whose
value solves phi(f; others) = e for f by safeguarded Newton iteration (bisection when Newton
leaves the bracket), and whose derivatives the engine knows: d f / d e = 1 / phi'(f) and
d f / d other = -(d phi / d other) / phi'(f), so Jacobians stay analytic.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from bgmodel.codegen import compile_function
from bgmodel.expr import Expr, Function, Sym, apply, diff, substitute, symbol, symbols_in

MAX_ITERATIONS = 200


def inverse_function(name: str, body: Expr, z: Sym) -> tuple[Function, tuple[Sym, ...]]:
    """The inverse of ``body`` (an expression of ``z`` and other symbols) in ``z``.

    Returns the function and the other symbols, which are its arguments after the target:
    ``apply(function, target, *others)`` solves body(z; others) = target for z.
    """
    others = tuple(sorted(symbols_in(body) - {z}, key=lambda s: s.key))
    slope = diff(body, z)
    # Compile body and slope as functions of plain positional variables (z, a0, a1, ...).
    plain = [symbol(f"a{i}", "state") for i in range(len(others) + 1)]
    renamed = substitute([body, slope], dict(zip((z, *others), plain, strict=True)))
    law = compile_function(f"law_{_ident(name)}", renamed, [s.name for s in plain], [], [],
                           "scalar")  # fmt: skip
    solve = _solver(lambda x: law.evaluate(0.0, x, (), ()), name)

    def partials(target: Expr, *args: Expr) -> tuple[Expr, ...]:
        root = apply(function, target, *args)
        at_root = dict(zip((z, *others), (root, *args), strict=True))
        slope_at = substitute([slope], at_root)[0]
        rest = substitute([diff(body, s) for s in others], at_root)
        return (1 / slope_at, *(-d / slope_at for d in rest))

    function = Function(
        f"{_ident(name)}_inverse",
        np.vectorize(solve, otypes=[float]),
        partials,
        rf"\phi_{{{name}}}^{{-1}}",
        solve,
        arity=len(others) + 1,
    )
    return function, others


def _ident(name: str) -> str:
    return "".join(c if c.isalnum() else "_" for c in name)


def _solver(law: Callable[[list[float]], tuple], name: str) -> Callable[..., float]:
    """target, *args -> z with law(z, *args)[0] == target (NaN if no root is bracketed)."""
    last = [0.0]  # successive calls ask for nearby roots: start from the previous one

    def residual(z: float, target: float, args: tuple[float, ...]) -> tuple[float, float]:
        value, slope = law([z, *args])
        return value - target, slope

    def solve(target: float, *args: float) -> float:
        target = float(target)
        rest = tuple(float(a) for a in args)
        z = last[0]
        r, slope = residual(z, target, rest)
        if r == 0.0:
            return z
        # Bracket the root: widen around the start until the residual changes sign.
        width = max(1.0, abs(z))
        lo = hi = z
        r_lo = r_hi = r
        for _ in range(MAX_ITERATIONS):
            lo, hi = z - width, z + width
            r_lo, r_hi = residual(lo, target, rest)[0], residual(hi, target, rest)[0]
            if r_lo * r_hi <= 0.0 or not math.isfinite(width):
                break
            width *= 2.0
        if not (r_lo * r_hi <= 0.0):
            return math.nan
        if r_lo > 0.0:  # orient the bracket: residual(lo) <= 0 <= residual(hi)
            lo, hi = hi, lo
        for _ in range(MAX_ITERATIONS):
            r, slope = residual(z, target, rest)
            if r == 0.0:
                break
            if r < 0.0:
                lo = z
            else:
                hi = z
            step = r / slope if slope else math.inf
            candidate = z - step
            if not (min(lo, hi) < candidate < max(lo, hi)):
                candidate = 0.5 * (lo + hi)  # Newton left the bracket: bisect
            if abs(candidate - z) <= 4e-16 * max(abs(z), abs(candidate)) or candidate == z:
                z = candidate
                break
            z = candidate
        last[0] = z
        return z

    solve.__name__ = f"{_ident(name)}_inverse"
    return solve
