"""Constitutive laws: signals inside laws, resistor laws inverted for the causality they need,
accurate advice on loops, and the reaction resistor Re."""

from __future__ import annotations

import numpy as np
import pytest

from bgmodel import (
    BondGraph,
    C,
    DerivativeCausalityError,
    I,
    OneJunction,
    R,
    Re,
    Se,
    ZeroJunction,
    compile_model,
    derive_equations,
    exp,
    log,
    simulate,
    user_function,
)
from bgmodel.expr import symbol, symbols_in


def test_a_resistor_modulated_by_a_detector_signal_compiles_and_runs() -> None:
    # R:r has e = (R0 s) f with s the effort of 0_v, held at V = 2 by Se:V: a resistance of
    # R0 V = 3. Se:U = 3 -> 1_i (I:L = 0.5, R:r): i(t) = U/3 (1 - exp(-3 t / L)).
    g = BondGraph("modulated")
    s = symbol("s", "signal")
    g.add(Se("V", 2.0), ZeroJunction("0_v"), R("load", 1.0))
    g.bond("V", "0_v")
    g.bond("0_v", "load")
    g.detect_effort("s", "0_v")
    g.add(Se("U", 3.0), OneJunction("1_i"), I("L", 0.5),
          R("r", effort_of_flow=lambda f: 1.5 * s * f))  # fmt: skip
    g.bond("U", "1_i")
    g.bond("1_i", "L")
    g.bond("1_i", "r")
    eq = derive_equations(g)
    assert "s" not in {sym.name for d in eq.derivatives for sym in symbols_in(d)}
    t = np.linspace(0.0, 1.0, 11)
    result = simulate(compile_model(eq), (0.0, 1.0), t_eval=t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(result.flow("L"), 1.0 - np.exp(-6.0 * t), atol=1e-8)


def test_a_law_reading_the_resistors_own_current_settles_where_expected() -> None:
    # e = k s^2 f with s = the loop current f: e = k i^3. L di/dt = U - k i^3, so the current
    # settles at i = (U/k)^(1/3) = 2 for U = 8, k = 1.
    g = BondGraph("cubic")
    s = symbol("i", "signal")
    g.add(Se("U", 8.0), OneJunction("1"), I("L", 0.2), R("r", effort_of_flow=lambda f: s * s * f))
    g.bond("U", "1")
    g.bond("1", "L")
    g.bond("1", "r")
    g.detect_flow("i", "1")
    result = simulate(derive_equations(g), (0.0, 20.0), t_eval=[20.0], method="LSODA",
                      rtol=1e-10, atol=1e-12)  # fmt: skip
    assert result.signal("i")[-1] == pytest.approx(2.0, rel=1e-8)


def two_tanks(law: object) -> BondGraph:
    """C:c1 -> 0_1 -> 1_q (R:orifice, P = law(Q)) -> 0_2 -> C:c2, C = 2, tank 1 at P = 4."""
    g = BondGraph("tanks")
    g.add(ZeroJunction("0_1"), C("c1", 2.0, initial=8.0), OneJunction("1_q"),
          R("orifice", effort_of_flow=law), ZeroJunction("0_2"), C("c2", 2.0))  # fmt: skip
    for tail, head in (("0_1", "c1"), ("0_1", "1_q"), ("1_q", "orifice"), ("1_q", "0_2"),
                       ("0_2", "c2")):  # fmt: skip
        g.bond(tail, head)
    return g


@pytest.mark.parametrize("method", ["RK45", "LSODA"])
def test_an_orifice_given_as_pressure_of_flow_is_inverted_numerically(method: str) -> None:
    # P = k Q |Q|, k = 0.5, between tanks of C = 2 with pressure difference D. Both tanks keep
    # their states, so the orifice must give the flow: Q = sqrt(D / k). dD/dt = -2 Q / C, so
    # d sqrt(D)/dt = -1 / (C sqrt(k)) and sqrt(D(t)) = sqrt(D0) - t / (C sqrt(k)) with D0 = 4,
    # until the tanks level at t = 2 sqrt(2) s.
    eq = derive_equations(two_tanks(lambda q: 0.5 * q * abs(q)))
    assert [s.name for s in eq.states] == ["q_c1", "q_c2"] and eq.inverted == ["orifice"]
    t = np.linspace(0.0, 2.0, 21)
    result = simulate(eq, (0.0, 2.0), t_eval=t, method=method, rtol=1e-10, atol=1e-12)
    difference = result.effort("c1") - result.effort("c2")
    np.testing.assert_allclose(difference, (2.0 - t / (2.0 * np.sqrt(0.5))) ** 2, rtol=1e-7)
    np.testing.assert_allclose(result.state("c1") + result.state("c2"), 8.0, rtol=1e-12)


def test_a_one_way_law_that_cannot_be_inverted_is_named_with_the_remedy() -> None:
    curve = user_function("orifice_table", lambda q: 0.5 * q * np.abs(q))  # no derivative
    with pytest.raises(DerivativeCausalityError) as info:
        derive_equations(two_tanks(curve))
    message = str(info.value)
    assert "R:orifice" in message and "give it the other law too" in message


def test_a_nonlinear_loop_no_causality_avoids_is_solved_in_the_run() -> None:
    # Se -> 1_a (R1: e = 2 f + f^3) -> 0_b (R2) -> 1_c (I, R3): R1 and R2 meet without storage
    # between them; whichever causality they take, the loop stays nonlinear, so it is solved
    # by Newton. Steady state (dp/dt = 0): i through L and R3 with e_b = R3 i = i, the R1 flow
    # f = e_b / R2 + i = 4 i / 3, and U = 2 f + f^3 + e_b: 12 = 8 i / 3 + (4 i / 3)^3 + i.
    g = BondGraph("loop")
    g.add(Se("U", 12.0), OneJunction("1_a"), R("R1", effort_of_flow=lambda f: 2.0 * f + f**3))
    g.add(ZeroJunction("0_b"), R("R2", 3.0), OneJunction("1_c"), I("L", 0.5), R("R3", 1.0))
    for tail, head in (("U", "1_a"), ("1_a", "R1"), ("1_a", "0_b"), ("0_b", "R2"),
                       ("0_b", "1_c"), ("1_c", "L"), ("1_c", "R3")):  # fmt: skip
        g.bond(tail, head)
    eq = derive_equations(g)
    assert "Newton" in eq.to_text()
    result = simulate(eq, (0.0, 30.0), t_eval=[30.0], rtol=1e-11, atol=1e-12)
    (i,) = [r.real for r in np.roots([64 / 27, 0.0, 11 / 3, -12.0]) if abs(r.imag) < 1e-9]
    assert result.state("p_L")[-1] / 0.5 == pytest.approx(i, rel=1e-8)


@pytest.mark.parametrize("catalysed", [False, True])
def test_a_mass_action_reaction_relaxes_to_equilibrium_and_balances_energy(
    catalysed: bool,
) -> None:
    # A <=> B with chemical potentials e = RT ln(K q) (RT = 1): exp(e/RT) = K q, so the
    # mass-action flow is v = kappa (K_A a - K_B b); da/dt = -v, db/dt = v. With a + b = N,
    # a(t) = a_eq + (a0 - a_eq) exp(-kappa (K_A + K_B) t), a_eq = K_B N / (K_A + K_B).
    # Catalysed: the rate reads a detector signal, an enzyme level held at 0.5 by an Se, as
    # kappa = 0.5 s: the same closed form with kappa = 0.25.
    kappa, K_A, K_B, a0, b0 = 0.5, 2.0, 1.0, 3.0, 1.0

    def species(name: str, k: float, initial: float) -> C:
        return C(name, law=lambda q: log(k * q), energy=lambda q: q * log(k * q) - q,
                 initial=initial)  # fmt: skip

    g = BondGraph("A <=> B")
    reaction = Re("r", kappa)
    if catalysed:
        g.add(Se("enzyme", 0.5), ZeroJunction("0_e"), R("sink", 1.0))
        g.bond("enzyme", "0_e")
        g.bond("0_e", "sink")
        s = g.detect_effort("s", "0_e")
        reaction = Re("r", law=lambda e1, e2: 0.5 * s * (exp(e1) - exp(e2)))
        kappa = 0.25
    g.add(ZeroJunction("0_A"), species("A", K_A, a0), reaction, ZeroJunction("0_B"),
          species("B", K_B, b0))  # fmt: skip
    for tail, head in (("0_A", "A"), ("0_A", "r"), ("r", "0_B"), ("0_B", "B")):
        g.bond(tail, head)
    t = np.linspace(0.0, 3.0, 31)
    result = simulate(derive_equations(g), (0.0, 3.0), t_eval=t, rtol=1e-11, atol=1e-12,
                      energy=True)  # fmt: skip
    a_eq = K_B * (a0 + b0) / (K_A + K_B)
    rate = kappa * (K_A + K_B)
    np.testing.assert_allclose(result.state("A"), a_eq + (a0 - a_eq) * np.exp(-rate * t),
                               rtol=1e-8)  # fmt: skip
    assert np.all(result.power("r") >= 0.0)  # (e_A - e_B) v >= 0: the reaction dissipates
    if not catalysed:  # (the enzyme's source and sink add power of their own)
        assert np.max(np.abs(result.energy_balance_error())) < 1e-8
