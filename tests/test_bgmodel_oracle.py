"""sympy as an independent oracle: the engine's state equations of random linear graphs against
sympy's solution of every bond's equations, written out here element by element."""

from __future__ import annotations

import random

import pytest
import sympy
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from bgmodel import (
    AlgebraicLoopError,
    BondGraph,
    CausalityConflictError,
    DerivativeCausalityError,
    derive_equations,
)
from bgmodel.sympy_export import equations_to_sympy, to_sympy
from tests.test_bgmodel_causality import small_graphs


def bond_equations(graph: BondGraph, states: dict[str, sympy.Symbol]) -> tuple[list, list]:
    """Every element's equations in the bond efforts e_b and flows f_b (sympy), with the
    storage elements' outputs given by their states (integral causality)."""
    e = {b: sympy.Symbol(f"e_{b}") for b in graph.bonds}
    f = {b: sympy.Symbol(f"f_{b}") for b in graph.bonds}
    eqs = []
    for name, element in graph.elements.items():
        bonds = graph.bonds_of(name)
        value = sympy.Symbol(name)
        if element.kind in ("Se", "Sf", "R", "I", "C"):
            b = bonds[0].name
            eqs.append({
                "Se": e[b] - value, "Sf": f[b] - value, "R": e[b] - value * f[b],
                "I": f[b] - states.get(name, 0) / value, "C": e[b] - states.get(name, 0) / value,
            }[element.kind])  # fmt: skip
        elif element.kind in ("TF", "GY"):
            one = next(b.name for b in bonds if b.head == name)
            two = next(b.name for b in bonds if b.tail == name)
            if element.kind == "TF":  # e1 = m e2, f2 = m f1
                eqs += [e[one] - value * e[two], f[two] - value * f[one]]
            else:  # e1 = g f2, e2 = g f1
                eqs += [e[one] - value * f[two], e[two] - value * f[one]]
        else:
            common, summed = (e, f) if element.kind == "0" else (f, e)
            first = bonds[0].name
            eqs += [common[b.name] - common[first] for b in bonds[1:]]
            eqs.append(sum((1 if b.head == name else -1) * summed[b.name] for b in bonds))
    return eqs, [*e.values(), *f.values()]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph=small_graphs(), seed=st.integers(0, 2**31 - 1))
def test_state_equations_of_random_graphs_equal_sympys_solution(
    graph: BondGraph, seed: int
) -> None:
    try:
        eq = derive_equations(graph)
    except (CausalityConflictError, DerivativeCausalityError, AlgebraicLoopError):
        assume(False)
        return
    assume(not eq.dependent)  # derivative causality is checked by hand elsewhere
    rng = random.Random(seed)
    point = {sympy.Symbol(n): sympy.Rational(rng.randint(1, 9), rng.randint(1, 5))
             for n in graph.elements}  # fmt: skip
    states = {s.element: sympy.Symbol(s.name, real=True) for s in eq.states}
    state_values = {sym: sympy.Rational(rng.randint(-9, 9), rng.randint(1, 4))
                    for sym in states.values()}  # fmt: skip
    eqs, unknowns = bond_equations(graph, states)
    eqs = [sympy.sympify(q).subs(point).subs(state_values) for q in eqs]
    solution = sympy.solve(eqs, unknowns, dict=True)
    real_point = {sympy.Symbol(str(k), real=True): v for k, v in point.items()}
    unique = len(solution) == 1 and len(solution[0]) == len(unknowns)
    unique = unique and not any(v.free_symbols for v in solution[0].values())
    pivots = [to_sympy(d.expr).subs(real_point).subs(state_values) for d in eq.denominators]
    if not unique:  # singular at this point (e.g. a loop gain of 1): so for the engine too
        assert 0 in pivots, "sympy finds the equations singular where the engine divides by none"
        return
    (values,) = solution
    engine = equations_to_sympy(eq)
    for state in eq.states:
        (bond,) = graph.bonds_of(state.element)
        variable = sympy.Symbol(("e_" if state.kind == "momentum" else "f_") + bond.name)
        expected = values[variable]
        derived = engine[states[state.element]].subs(real_point).subs(state_values)
        if not derived.is_finite:  # a pivot zero at this point only: simulate refuses it
            assert 0 in pivots
            continue
        assert float(derived) == pytest.approx(float(expected), rel=1e-12, abs=1e-12)
