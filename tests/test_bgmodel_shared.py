"""Shared sub-expressions named for printing (``bgmodel.shared``)."""

from __future__ import annotations

from bgmodel.expr import Substitution, cos, sin, symbol, to_text
from bgmodel.shared import MIN_NODES, share_subexpressions

a, b, c, d, e, f, h, k = (symbol(name, "param") for name in "abcdefhk")


def test_a_large_sub_expression_used_twice_is_named_once() -> None:
    # t = e + a b + c d is 8 nodes written out (the sum, e, two products of two symbols):
    # used by both roots, it is named x1 and each root is written with the name.
    t = a * b + c * d + e
    shared = share_subexpressions([t * f, sin(t)])
    assert MIN_NODES == 8
    assert [(name.name, to_text(value)) for name, value in shared.definitions] == [
        ("x1", "e + a*b + c*d")
    ]
    assert [to_text(root) for root in shared.roots] == ["f*x1", "sin(x1)"]


def test_small_or_single_sub_expressions_stay_written_out() -> None:
    # a + b (3 nodes) repeats but is small; a b + c d + e (8 nodes) is large but used once.
    roots = [(a + b) * f, sin(a + b), cos(a * b + c * d + e)]
    shared = share_subexpressions(roots)
    assert shared.definitions == ()
    assert shared.roots == tuple(roots)


def test_a_name_inside_a_named_expression_counts_once() -> None:
    # s = h sin(t) + k (13 nodes) is used twice; t (8 nodes) only inside s, so once where
    # printed: s is named and t is not. A root is never named, even where another root uses
    # it: then the largest part it shares is (h sin(t), 11 nodes, printed twice).
    t = a * b + c * d + e
    s = h * sin(t) + k
    shared = share_subexpressions([s * f, cos(s)])
    assert [to_text(value) for _, value in shared.definitions] == ["k + h*sin(e + a*b + c*d)"]
    shared = share_subexpressions([s, cos(s)])
    assert [value for _, value in shared.definitions] == [h * sin(t)]
    assert [to_text(root) for root in shared.roots] == ["k + x1", "cos(k + x1)"]


def test_nested_names_are_defined_before_they_are_used() -> None:
    # t repeats outside s as well (in the third root), so both are named: t first.
    t = a * b + c * d + e
    s = h * sin(t) + k
    shared = share_subexpressions([s * f, cos(s), t * k])
    assert [(n.name, to_text(v)) for n, v in shared.definitions] == [
        ("x1", "e + a*b + c*d"),
        ("x2", "k + h*sin(x1)"),
    ]
    assert [to_text(root) for root in shared.roots] == ["f*x2", "cos(x2)", "k*x1"]


def test_names_avoid_the_equations_own_symbols() -> None:
    x1 = symbol("x1", "param")
    t = a * b + c * d + x1
    shared = share_subexpressions([t * f, sin(t)])
    assert [name.name for name, _ in shared.definitions] == ["w1"]


def test_the_soft_robots_equations_are_the_same_with_the_names_put_back() -> None:
    # Substituting each definition back, last name first, rebuilds the very (interned)
    # right-hand sides; and the printed equations are several times shorter.
    from ddxval.reference.robot import GraphStructure, robot_model

    equations = robot_model(GraphStructure("soft")).equations
    shared = share_subexpressions(equations.derivatives)
    assert len(shared.definitions) >= 10
    roots = list(shared.roots)
    for name, value in reversed(shared.definitions):
        roots = Substitution({name: value})(roots)
    assert roots == list(equations.derivatives)
    written = sum(len(to_text(r)) for r in equations.derivatives)
    printed = sum(len(to_text(r)) for r in shared.roots)
    printed += sum(len(to_text(v)) for _, v in shared.definitions)
    assert printed < written / 3
