"""Nonlinear algebraic loops and nonlinear eliminations, solved by Newton inside the
right-hand side (``bgmodel.implicit``), against closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.special import lambertw

from bgmodel import (
    TIME,
    BondGraph,
    C,
    I,
    ImplicitSolveError,
    OneJunction,
    R,
    Se,
    Sf,
    compile_model,
    derive_equations,
    exp,
    implicit_solution,
    simulate,
    symbol,
    tanh,
)
from bgmodel.codegen import compile_function
from bgmodel.expr import const, diff, user_function

R_S, I_S, U_T = 1.0e3, 1.0e-12, 0.025852  # series resistor (ohm), diode saturation (A), kT/q (V)


def diode_current(u: np.ndarray) -> np.ndarray:
    """The current of U -> R_s -> diode, i = I_s (exp(u_d / U_T) - 1), u_d = U - R_s i.

    With y = i + I_s: U + R_s I_s = R_s y + U_T ln(y / I_s), i.e.
    (R_s y / U_T) exp(R_s y / U_T) = (R_s I_s / U_T) exp((U + R_s I_s) / U_T), so
    y = (U_T / R_s) W((R_s I_s / U_T) exp((U + R_s I_s) / U_T)) (principal branch)."""
    argument = R_S * I_S / U_T * np.exp((u + R_S * I_S) / U_T)
    return U_T / R_S * lambertw(argument).real - I_S


def diode_circuit(source: object, capacitor: bool = False) -> BondGraph:
    """Se:U -> 1 (R:Rs, R:D[, C:C]): a series loop without storage (with C: one state)."""
    g = BondGraph("diode")
    g.add(Se("U", source), OneJunction("1"), R("Rs", R_S),
          R("D", flow_of_effort=lambda u: I_S * (exp(u / U_T) - 1.0)))  # fmt: skip
    g.bond("U", "1")
    g.bond("1", "Rs")
    g.bond("1", "D")
    if capacitor:
        g.add(C("C", 1.0e-6))
        g.bond("1", "C")
    g.integrate("charge", g.detect_flow("i", "1"))
    return g


def test_the_series_diode_loop_is_solved_to_its_lambert_w_closed_form() -> None:
    eq = derive_equations(diode_circuit(1.0))
    assert eq.loops and eq.newton and "algebraic loop" in eq.newton[0]
    model = compile_model(eq)
    current = eq.signals["i"]
    u = np.concatenate([np.linspace(-5.0, 0.5, 12), np.linspace(0.5, 10.0, 40)])
    p = [eq.parameters[k] for k in model.parameter_names]
    vector = model.function("i", [current])
    index = model.parameter_names.index("U")
    # the numpy flavour on the whole array of voltages at once
    values = vector(0.0, [0.0], [u if k == index else v for k, v in enumerate(p)], [])[0]
    np.testing.assert_allclose(values, diode_current(u), rtol=1e-12, atol=1e-12 * I_S)
    # the scalar flavour, one voltage at a time (each warm-started from the last)
    scalar = model.function("i", [current], "scalar")
    for ui in (-3.0, 0.0, 0.3, 0.6, 5.0, 10.0, 0.7):
        (value,) = scalar(0.0, [0.0], [ui if k == index else v for k, v in enumerate(p)], [])
        assert value == pytest.approx(float(diode_current(np.array(ui))), rel=1e-12, abs=1e-24)


def test_the_loop_inside_a_run_follows_the_closed_form_at_every_step() -> None:
    # With C in series, the loop sees U(t) - q/C: i(t) = diode_current(U(t) - q(t)/C), and the
    # integrator "charge" of i equals q.
    eq = derive_equations(diode_circuit(4.0 + TIME, capacitor=True))
    assert [s.element for s in eq.states] == ["C", "charge"]
    t = np.linspace(0.0, 2e-3, 41)
    result = simulate(eq, (0.0, 2e-3), t_eval=t, method="LSODA", rtol=1e-10, atol=1e-16)
    q = result.state("q_C")
    expected = diode_current(4.0 + t - q / 1.0e-6)
    np.testing.assert_allclose(result.signal("i"), expected, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(result.state("charge"), q, rtol=1e-7, atol=1e-14)


def test_a_loop_without_root_raises_naming_the_loop_and_the_time() -> None:
    # R1 (1 ohm... here 0.1) in series with R2: f = -(e^2) - 1, e = U - R1 f: the loop is
    # R1^2 f^2 + (1 - 2 U R1) f + U^2 + 1 = 0, real roots while the discriminant
    # 1 - 4 U R1 - 4 R1^2 >= 0, i.e. U <= (1 - 4 R1^2) / (4 R1) = 2.4 V for R1 = 0.1 ohm.
    g = BondGraph("no root")
    g.add(Se("U", TIME), OneJunction("1"), R("R1", 0.1),
          R("R2", flow_of_effort=lambda e: -(e * e) - 1.0))  # fmt: skip
    for tail, head in (("U", "1"), ("1", "R1"), ("1", "R2")):
        g.bond(tail, head)
    g.integrate("charge", g.detect_flow("i", "1"))
    with pytest.raises(ImplicitSolveError) as info:
        simulate(derive_equations(g), (0.0, 3.0), max_step=0.01)
    assert 2.39 <= info.value.time_s <= 2.42
    assert "algebraic loop through bonds" in str(info.value)
    assert "t = 2.4" in str(info.value)


def test_nonlinear_accelerations_of_dependent_storage_are_solved_by_newton() -> None:
    # Se:F -> 1 (I:M, I:m2, R:D) with D's effort c s^3 modulated by the effort s = m2 dv/dt
    # on m2's bond: m2 is dependent (same flow as M), and with a = dv/dt,
    # M a = F - m2 a - c (m2 a)^3: for M = m2 = c = 1, F = 2: a^3 + 2 a - 2 = 0, a constant
    # acceleration, so p_M(t) = M a t.
    g = BondGraph("cubic drag")
    g.add(Se("F", 2.0), OneJunction("1"), I("M", 1.0), I("m2", 1.0))
    s = g.detect_effort("s", "m2")
    g.add(R("D", effort_of_flow=lambda f: 1.0 * s**3))
    for tail, head in (("F", "1"), ("1", "M"), ("1", "m2"), ("1", "D")):
        g.bond(tail, head)
    eq = derive_equations(g, keep_states=["M"])
    assert eq.dependent == ["m2"] and "dependent storage m2" in eq.newton[0]
    (a,) = [r.real for r in np.roots([1.0, 0.0, 2.0, -2.0]) if abs(r.imag) < 1e-12]
    t = np.linspace(0.0, 1.0, 11)
    result = simulate(eq, (0.0, 1.0), t_eval=t, method="BDF", rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(result.state("p_M"), a * t, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(result.effort("m2"), a, rtol=1e-12)


def test_implicit_solution_is_a_public_mechanism_with_analytic_derivatives() -> None:
    # z^3 + z = a has one real root; dz/da = 1 / (3 z^2 + 1) by the implicit function theorem.
    a, z = symbol("a", "param"), symbol("z", "unknown")
    (root,) = implicit_solution("cubic", [z**3 + z - a], [z], description="z^3 + z = a")
    f = compile_function("f", [root, diff(root, a)], [], ["a"], [])
    values = np.array([-10.0, -1.0, 0.0, 2.0, 30.0])
    solved, slope = f(0.0, [], [values], [])
    np.testing.assert_allclose(solved**3 + solved, values, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(slope, 1.0 / (3 * solved**2 + 1.0), rtol=1e-14)


def test_a_two_unknown_system_is_solved_jointly() -> None:
    # x^2 + y^2 = r^2 and y = x^3 (r = 2): x^2 + x^6 = 4 has the positive root x with
    # x^2 = w, w^3 + w - 4 = 0; Newton from (1, 1) finds it.
    r, x, y = symbol("r", "param"), symbol("x", "unknown"), symbol("y", "unknown")
    roots = implicit_solution("circle", [x**2 + y**2 - r**2, y - x**3], [x, y], guess=[1.0, 1.0])
    f = compile_function("g", roots, [], ["r"], [], "scalar")
    (w,) = [v.real for v in np.roots([1.0, 0.0, 1.0, -4.0]) if abs(v.imag) < 1e-12]
    xs, ys = f(0.0, [], [2.0], [])
    assert xs == pytest.approx(np.sqrt(w), rel=1e-14) and ys == pytest.approx(w**1.5, rel=1e-14)


def test_a_system_whose_jacobian_needs_pivoting_is_solved_on_floats() -> None:
    # z2 = a, z1^3 + z1 = 2 z2 + 8 (a = 1: z1^3 + z1 = 10, z1 = 2): dF/dz has a zero on its
    # diagonal, [[0, 1], [3 z1^2 + 1, -2]], so the elimination must swap its rows.
    a = symbol("a", "param")
    z1, z2 = symbol("z1", "unknown"), symbol("z2", "unknown")
    roots = implicit_solution("pivot", [z2 - a, z1**3 + z1 - 2.0 * z2 - 8.0], [z1, z2])
    f = compile_function("h", roots, [], ["a"], [], "scalar")
    assert f(0.0, [], [1.0], []) == pytest.approx((2.0, 1.0), rel=1e-15)


def test_a_multiport_law_of_coupled_resistors_is_solved_inside_the_rhs() -> None:
    # A contact-like law in two resistors that read each other through detectors: friction
    # F_t = mu N tanh(v / v_s) on the sliding mass, and a normal load N = m g + k F_t^2 that
    # grows with it (a sliding wheel loading its contact). The loop F_t = a (m g + k F_t^2),
    # a = mu tanh(v / v_s), has the root continuous at a = 0:
    # F_t = (1 - sqrt(1 - 4 k a^2 m g)) / (2 k a); and m dv/dt = F - F_t.
    mass, g_, mu, v_s, k, force = 2.0, 9.81, 0.4, 0.05, 0.01, 3.0
    g = BondGraph("coupled contact")
    normal, tangential = symbol("N", "signal"), symbol("Ft", "signal")  # detected below
    g.add(Se("F", force), OneJunction("1_v"), I("m", mass), OneJunction("1_n"), Sf("still", 0.0),
          R("friction", effort_of_flow=lambda f: mu * normal * tanh(f / v_s)),
          R("normal", effort_of_flow=lambda f: mass * g_ + k * tangential**2))  # fmt: skip
    for tail, head in (("F", "1_v"), ("1_v", "m"), ("1_v", "friction"), ("still", "1_n"),
                       ("1_n", "normal")):  # fmt: skip
        g.bond(tail, head)
    assert g.detect_effort("N", "normal") is normal
    assert g.detect_effort("Ft", "friction") is tangential
    eq = derive_equations(g)
    assert eq.newton, "the two laws form a nonlinear loop"
    model = compile_model(eq)
    parameters = [eq.parameters[name] for name in model.parameter_names]
    for p in (-0.3, -0.01, 0.0, 0.02, 0.5):
        a = mu * np.tanh(p / mass / v_s)
        friction = 0.0 if a == 0 else (1 - np.sqrt(1 - 4 * k * a**2 * mass * g_)) / (2 * k * a)
        (dp,) = model.rhs(0.0, [p], parameters, [])
        assert dp == pytest.approx(force - friction, rel=1e-13, abs=1e-13)


def test_a_solve_computes_the_parts_free_of_its_unknowns_once() -> None:
    # z^3 + z = f(a) with f(a) = 2 a, at a = 1.5: z^3 + z = 3, z = 1.2134... (Cardano). Newton
    # from 0 takes several iterations (z = 3, 2.04, 1.45, ...), but f(a), free of the unknown,
    # is an argument of the solve: computed once, not at every iteration and trial.
    calls = []

    def counted(u: float) -> float:
        calls.append(u)
        return 2.0 * u

    f = user_function("counted_double", lambda u: 2.0 * u, lambda u: const(2.0),
                      scalar=counted)  # fmt: skip
    a, z = symbol("a", "state"), symbol("z", "unknown")
    (root,) = implicit_solution("cubic_of_a", [z * z * z + z - f(a)], [z])
    (value,) = compile_function("root", [root], ["a"], [], [], "scalar")(0.0, [1.5], [], [])
    cardano = np.cbrt(1.5 + np.sqrt(2.25 + 1 / 27)) + np.cbrt(1.5 - np.sqrt(2.25 + 1 / 27))
    assert value == pytest.approx(cardano, rel=1e-14)
    assert calls == [1.5]
