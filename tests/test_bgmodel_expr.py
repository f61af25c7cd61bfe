"""The expression language: canonical forms, rounding residues, copies across processes,
function definitions, real powers, min/max/piecewise, and sympy as an independent oracle."""

from __future__ import annotations

import copy
import math
import multiprocessing
import pickle
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest
import sympy
from hypothesis import assume, given, settings
from hypothesis import strategies as st

import bgmodel
from bgmodel import BondGraph, I, OneJunction, R, Se, compile_model, derive_equations, simulate
from bgmodel.codegen import compile_function
from bgmodel.expr import (
    ZERO,
    Const,
    Expr,
    Substitution,
    const,
    cos,
    diff,
    exp,
    jacobian,
    piecewise,
    positive,
    sin,
    solve_affine,
    sqrt,
    substitute,
    symbol,
    tanh,
    user_function,
)
from bgmodel.sympy_export import equations_to_sympy, to_sympy

a, b, c = (symbol(n, "param") for n in "abc")
x, y = symbol("x", "state"), symbol("y", "state")
SX, SY = sympy.Symbol("x", real=True), sympy.Symbol("y", real=True)
SA, SB, SC = (sympy.Symbol(n, real=True) for n in "abc")


def evaluate(expr: Expr, **values: float) -> float:
    """The value of ``expr`` with states x, y and parameters a, b, c given by name."""
    f = compile_function("f", [expr], ["x", "y"], ["a", "b", "c"], [])
    state = [values.get("x", 0.0), values.get("y", 0.0)]
    return float(f(0.0, state, [values.get(k, 1.0) for k in "abc"], [])[0])


def test_products_and_sums_are_canonical() -> None:
    assert a * b - b * a is ZERO
    assert (a + x) * b is (x + a) * b
    assert x * (y * a) is (a * x) * y
    assert (x + y + a) - (a + y + x) is ZERO


def test_a_singular_loop_through_commuted_products_is_refused_not_nan() -> None:
    # z = (1 + a*b - b*a) z + c: (I - A) = b*a - a*b = 0, a singular system. Without canonical
    # ordering the pivot would be the non-zero expression b*a - a*b and the "solution" NaN.
    z = symbol("z", "unknown")
    with pytest.raises(ZeroDivisionError):
        solve_affine([(1 + a * b - b * a) * z + c], [z])


def test_rounding_residues_cancel() -> None:
    assert 0.1 * x + 0.2 * x - 0.3 * x is ZERO  # 0.1 + 0.2 - 0.3 = 5.55e-17 in floats
    assert const(0.1) + 0.2 - 0.3 is ZERO
    assert x * (1 / 3) * 3 is x


def test_derivatives_are_remembered_and_forgotten_past_their_limit(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    f = sin(x * y) * exp(a * x) + x * y
    first = diff(f, x)
    assert diff(f, x) is first
    assert diff(f * y, x) is first * y  # f's nodes remembered, f * y's new
    monkeypatch.setattr(bgmodel.expr, "MAX_DERIVATIVES", 0)  # forgotten at every call
    assert diff(f, x) is first and diff(f, y) is diff(f, y)
    assert evaluate(first, x=0.5, y=2.0) == pytest.approx(
        2.0 * math.cos(1.0) * math.exp(0.5) + math.sin(1.0) * math.exp(0.5) + 2.0
    )


def test_a_jacobian_is_each_rows_derivative_by_each_variable(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(bgmodel.expr, "MAX_DERIVATIVES", 0)  # no derivative remembered between
    z = symbol("z", "state")
    rows = [sin(x * y) * exp(a * x) + x * y, tanh(y) + c, a * b, piecewise((x, y < 0), otherwise=z)]
    expected = [[diff(r, v) for v in (x, y, z)] for r in rows]
    assert jacobian(rows, [x, y, z]) == expected
    assert jacobian(rows, []) == [[], [], [], []] and jacobian([], [x]) == []


def test_a_substitution_over_several_calls_is_substitute_of_each() -> None:
    mapping = {x: a * y + 1}
    groups = [[sin(x) * y, x * x], [exp(x) + sin(x) * y], [a], [x]]
    swapped = Substitution(mapping)
    assert [swapped(g) for g in groups] == [substitute(g, mapping) for g in groups]


def test_pickled_and_copied_expressions_are_the_same_nodes() -> None:
    e = sin(a * x) / (1 + x * x) + piecewise((x, x < a), otherwise=b) + bgmodel.maximum(x, y)
    assert pickle.loads(pickle.dumps(e)) is e
    assert copy.deepcopy(e) is e and copy.copy(e) is e
    eq = derive_equations(rl_circuit())
    assert pickle.loads(pickle.dumps(eq.derivatives)) == eq.derivatives


def _derivatives_in_a_worker() -> list[Expr]:
    return derive_equations(rl_circuit()).derivatives


def test_expressions_cross_a_process_pool() -> None:
    context = multiprocessing.get_context("fork")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        remote = pool.submit(_derivatives_in_a_worker).result()
    assert remote == derive_equations(rl_circuit()).derivatives


def rl_circuit(law: object = None) -> BondGraph:
    """Se:U -> 1 (I:L, R:r): L di/dt = U - r(i)."""
    g = BondGraph("rl")
    g.add(Se("U", 2.0), OneJunction("1"), I("L", 0.5))
    g.add(R("r", 4.0) if law is None else R("r", effort_of_flow=law))
    g.bond("U", "1")
    g.bond("1", "L")
    g.bond("1", "r")
    return g


def test_redefining_a_user_function_leaves_models_compiled_before_alone() -> None:
    # r(i) = 2 i first: with U = 2, L = 0.5, the current settles at i = 1 (p = 0.5).
    double = user_function("gain_curve", lambda u: 2.0 * u, lambda u: const(2.0))
    model = compile_model(derive_equations(rl_circuit(law=double)))
    triple = user_function("gain_curve", lambda u: 3.0 * u, lambda u: const(3.0))  # r(i) = 3 i
    t = np.array([0.0, 20.0])
    result = simulate(model, (0, 20), t_eval=t, method="LSODA", rtol=1e-10, atol=1e-12)
    assert result.state("p_L")[-1] == pytest.approx(0.5, rel=1e-8)
    # resistor effort r(i) = 2 i = 2 at the end, read through a function compiled later
    assert result.effort("r")[-1] == pytest.approx(2.0, rel=1e-8)
    fresh = compile_model(derive_equations(rl_circuit(law=triple)))
    again = simulate(fresh, (0, 20), t_eval=t, method="LSODA", rtol=1e-10, atol=1e-12)
    assert again.state("p_L")[-1] == pytest.approx(0.5 * 2 / 3, rel=1e-8)  # i = U/3


def test_real_powers() -> None:
    assert evaluate(x**0.5, x=6.25) == pytest.approx(2.5, rel=1e-15)
    assert evaluate((x**2) ** 0.5, x=-2.0) == pytest.approx(2.0)  # |x|, not x
    assert (x**0.5) ** 2 is x
    assert diff(x**1.5, x) is 1.5 * x**0.5
    assert evaluate(x**-0.5, x=4.0) == pytest.approx(0.5)
    assert const(4.0) ** 0.5 is const(2.0)
    with pytest.raises(ValueError, match="not real"):
        const(-4.0) ** 0.5
    with pytest.raises(TypeError, match="exponents must be numbers"):
        x**y  # type: ignore[operator]


def test_min_max_piecewise_and_their_derivatives() -> None:
    clip = piecewise((-1.0, x < -1), (x, x <= 1), otherwise=1.0)
    for value, expected in ((-3.0, -1.0), (-1.0, -1.0), (0.25, 0.25), (1.0, 1.0), (7.0, 1.0)):
        assert evaluate(clip, x=value) == expected
    assert evaluate(diff(clip, x), x=0.3) == 1.0 and evaluate(diff(clip, x), x=2.0) == 0.0
    top = bgmodel.maximum(x, 2 * y)
    assert evaluate(top, x=1.0, y=3.0) == 6.0 and evaluate(top, x=7.0, y=3.0) == 7.0
    assert evaluate(diff(top, y), x=1.0, y=3.0) == 2.0  # d max(x, 2y)/dy = 2 where 2y > x
    assert evaluate(bgmodel.minimum(x, y), x=1.0, y=-3.0) == -3.0
    assert piecewise((x, const(1.0) < 2), otherwise=y) is x  # a condition known to hold
    with pytest.raises(TypeError, match="no truth value"):
        bool(x < y)
    assert repr(clip) == "piecewise((-1, x < -1), (x, x <= 1), otherwise=1)"


def test_abs_sign_log_are_exported_and_work() -> None:
    assert evaluate(abs(x), x=-2.5) == 2.5
    assert evaluate(bgmodel.absolute(x), x=-2.5) == 2.5
    assert evaluate(bgmodel.sign(x), x=-2.5) == -1.0
    assert evaluate(bgmodel.log(x), x=math.e**3) == pytest.approx(3.0)
    assert diff(bgmodel.log(x), x) is 1 / x


def test_the_scalar_flavour_matches_numpy_and_survives_domain_errors() -> None:
    e = bgmodel.sqrt(x) + bgmodel.log(y) + x**0.5 + tanh(x) / (1 + y)
    numpy_f = compile_function("f", [e], ["x", "y"], [], [])
    scalar_f = compile_function("f", [e], ["x", "y"], [], [], "scalar")
    for point in ([2.0, 3.0], [0.3, 0.7]):
        assert scalar_f(0.0, point, [], [])[0] == pytest.approx(numpy_f(0.0, point, [], [])[0])
    assert math.isnan(scalar_f(0.0, [-1.0, 1.0], [], [])[0])  # sqrt(-1): NaN, as numpy


# --------------------------------------------------------------------------- sympy as oracle

LEAVES = [(x, SX), (y, SY), (a, SA), (b, SB)]


@st.composite
def expression_pairs(draw: st.DrawFn, depth: int = 3) -> tuple[Expr, object]:
    """The same random expression built with the engine and with sympy, side by side."""
    if depth == 0 or draw(st.integers(0, 3)) == 0:
        if draw(st.booleans()):
            n = draw(st.integers(-3, 3))
            return const(n), sympy.Integer(n)
        return draw(st.sampled_from(LEAVES))
    op = draw(st.sampled_from(["+", "-", "*", "/", "^", "sin", "exp", "cos"]))
    left, s_left = draw(expression_pairs(depth - 1))
    if op == "exp" and isinstance(left, Const):
        assume(abs(left.value) < 50)  # exp(exp(3)) folds to a constant too large for floats
    if op in ("sin", "exp", "cos"):
        ours = {"sin": sin, "exp": exp, "cos": cos}[op](left)
        return ours, getattr(sympy, op)(s_left)
    if op == "^":
        n = draw(st.integers(2, 3))
        return left**n, s_left**n
    right, s_right = draw(expression_pairs(depth - 1))
    if op == "+":
        return left + right, s_left + s_right
    if op == "-":
        return left - right, s_left - s_right
    if op == "*":
        return left * right, s_left * s_right
    return left / (1 + right * right), s_left / (1 + s_right**2)


@settings(max_examples=60, deadline=None)
@given(pair=expression_pairs(), point=st.tuples(*[st.floats(-2.0, 2.0)] * 4))
def test_simplification_and_differentiation_agree_with_sympy(
    pair: tuple[Expr, object], point: tuple[float, ...]
) -> None:
    ours, theirs = pair
    values = dict(zip((SX, SY, SA, SB), point, strict=True))
    # the engine's simplified form is the same function as sympy's unsimplified one
    assert float(to_sympy(ours).evalf(subs=values)) == pytest.approx(
        float(sympy.sympify(theirs).evalf(subs=values)), rel=1e-9, abs=1e-9
    )
    # and its derivative is sympy's derivative
    for ours_var, their_var in ((x, SX), (a, SA)):
        mine = float(to_sympy(diff(ours, ours_var)).evalf(subs=values))
        reference = float(sympy.diff(theirs, their_var).evalf(subs=values))
        assert mine == pytest.approx(reference, rel=1e-8, abs=1e-8)


def test_state_equations_to_sympy_equal_the_hand_derivation() -> None:
    # L di/dt = U - r i with p = L i: dp/dt = U - r p / L.
    eq = derive_equations(rl_circuit())
    equations = equations_to_sympy(eq)
    p, U, r, L = (sympy.Symbol(n, real=True) for n in ("p_L", "U", "r", "L"))
    assert list(equations) == [p]
    assert sympy.simplify(equations[p] - (U - r * p / L)) == 0


def test_positive_by_form_is_only_what_no_real_value_can_make_zero() -> None:
    # x^2 + 1 >= 1 and sqrt(x^2 + y^2 + 1e-200) >= 1e-100 for every real x, y; exp > 0; a
    # product or power of positive factors is positive. x^2, |x|, x + 1, x^2 - 1 and
    # a x^2 + 1 (a may be negative) can each be zero.
    for e in (x * x + 1.0, sqrt(x * x + y * y + 1e-200), exp(x), 2.0 * exp(x) * (x * x + 1.0),
              (y * y + 3.0) ** -1.5):  # fmt: skip
        assert positive(e), e
    for e in (x * x, abs(x), x + 1.0, x * x - 1.0, a * x * x + 1.0, sqrt(x), const(0.0)):
        assert not positive(e), e


def test_a_denominator_positive_by_form_is_not_watched() -> None:
    # e = F / (v^2 + 1) on the block's junction: m dv/dt = F - F / (v^2 + 1) divides by
    # v^2 + 1 >= 1, which no state can make zero: nothing to watch along a run.
    g = BondGraph("soft spot")
    g.add(Se("F", 1.0), OneJunction("1"), I("m", 1.0),
          R("r", effort_of_flow=lambda f: 1.0 / (f * f + 1.0)))
    g.bond("F", "1")
    g.bond("1", "m")
    g.bond("1", "r")
    assert [d.expr for d in derive_equations(g).denominators if d.varies] == []
