"""Building graphs: parts with ports, direct bonds with the implied junction, direction rules at
bond time, removal, detectors on any bond, results by name, inputs checked when given."""

from __future__ import annotations

import numpy as np
import pytest

from bgmodel import (
    GY,
    TF,
    BondGraph,
    BondGraphError,
    C,
    I,
    Input,
    OneJunction,
    R,
    Se,
    ZeroJunction,
    compile_model,
    derive_equations,
    simulate,
)

# Free-running DC motor: w = U k / (R B + k^2) = 10 * 0.1 / (0.5 * 0.1 + 0.01) = 16.667 rad/s.
W10 = 10 * 0.1 / (0.5 * 0.1 + 0.1**2)


def motor_and_wheel() -> BondGraph:
    """Se:U -> 1_i (I:L, R:R) -> GY:k -> 1_w (I:J, R:B) -> TF:r, the rim as port ``rim``."""
    part = BondGraph("motor and wheel")
    part.add(Se("U", Input()), OneJunction("1_i"), I("L", 0.05), R("R", 0.5), GY("k", 0.1))
    part.add(OneJunction("1_w"), I("J", 0.2), R("B", 0.1), TF("r", 0.05))
    for tail, head in (("U", "1_i"), ("1_i", "L"), ("1_i", "R"), ("1_i", "k"), ("k", "1_w"),
                       ("1_w", "J"), ("1_w", "B"), ("1_w", "r")):  # fmt: skip
        part.bond(tail, head)
    part.port("rim", "r")
    part.detect_flow("w", "1_w")
    return part


def cart() -> BondGraph:
    """Two motor-and-wheel parts pushing one mass, as a cart would."""
    g = BondGraph("cart")
    g.add(OneJunction("1_v"), I("m", 5.0))
    g.bond("1_v", "m")
    radius = g.param("radius", 0.05)
    for side in ("left", "right"):
        ports = g.include(motor_and_wheel(), side, bind={"r": radius})
        assert ports == {"rim": f"{side}.r"}
        g.bond(f"{side}.rim", "1_v")
    return g


def test_a_part_used_twice_flattens_into_one_graph_with_prefixed_names() -> None:
    g = cart()
    assert {"left.L", "right.L", "left.1_w", "right.r", "m"} <= set(g.elements)
    assert "left.r" not in g.parameters and g.parameters["radius"] == 0.05  # bound, shared
    assert g.parameters["left.R"] == 0.5 and "left.U" in derive_equations(g).inputs
    eq = derive_equations(g)
    # The rim speeds r w are both v: both wheels are rigidly coupled to the mass (inserted
    # first, so it keeps the state) and become dependent.
    assert sorted(eq.dependent) == ["left.J", "right.J"]
    # Equal voltages: at steady state no force acts on the mass, each motor runs free.
    result = simulate(eq, (0.0, 60.0), inputs={"left.U": 10.0, "right.U": 10.0}, t_eval=[60.0],
                      method="LSODA", rtol=1e-10, atol=1e-12)  # fmt: skip
    assert result.signal("left.w")[-1] == pytest.approx(W10, rel=1e-6)
    assert result.signal("right.w")[-1] == pytest.approx(W10, rel=1e-6)
    assert result.flow("1_v")[-1] == pytest.approx(0.05 * W10, rel=1e-6)


def test_parts_reject_unknown_bindings_and_clashing_prefixes() -> None:
    g = BondGraph("g")
    with pytest.raises(BondGraphError, match="'radius' is no parameter of it"):
        g.include(motor_and_wheel(), "a", bind={"radius": 1.0})
    g.include(motor_and_wheel(), "a")
    with pytest.raises(BondGraphError, match="already used"):
        g.include(motor_and_wheel(), "a")


def test_a_resistor_bonded_directly_to_a_capacitor_gets_the_implied_junction() -> None:
    # R and C share one effort and exchange one flow: dq/dt = -q / (R C), q = q0 exp(-t/RC).
    g = BondGraph("rc")
    g.add(R("R", 2.0), C("C", 0.5, initial=3.0))
    g.bond("R", "C")
    assert list(g.implied) == ["0_R_C"]
    t = np.linspace(0.0, 2.0, 11)
    result = simulate(derive_equations(g), (0.0, 2.0), t_eval=t, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(result.state("C"), 3.0 * np.exp(-t), rtol=1e-8)
    np.testing.assert_allclose(result.flow("R"), 3.0 * np.exp(-t) / 0.5 / 2.0, rtol=1e-8)


def test_a_capacitor_and_an_inertia_through_a_transformer_oscillate() -> None:
    # C -- TF:n -> I: e1 = q/C = n e2 drives dp/dt = q/(n C); f1 = f2/n = p/(n I) drains C,
    # so q'' = -q / (n^2 I C): q = q0 cos(w t), w = 1 / (n sqrt(I C)) = 1/(2 * 0.5) = 1.
    g = BondGraph("C-TF-I")
    g.add(C("C", 0.5, initial=1.0), TF("n", 2.0), I("I", 0.5))
    g.bond("C", "n")  # C and the TF's first port both take power in: junction inserted
    g.bond("n", "I")  # the TF's second port gives power out to I: a direct bond
    assert len(g.implied) == 1
    t = np.linspace(0.0, 6.0, 61)
    result = simulate(derive_equations(g), (0.0, 6.0), t_eval=t, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(result.state("C"), np.cos(t), atol=1e-8)


def test_bond_direction_rules_are_checked_when_the_bond_is_made() -> None:
    g = BondGraph("rules")
    g.add(OneJunction("1"), C("c", 1.0), R("r", 1.0), Se("U", 1.0), TF("n", 2.0))
    with pytest.raises(BondGraphError, match=r"power must flow into C:c .*bond\('1', 'c'\)"):
        g.bond("c", "1")
    g.bond("1", "c")
    with pytest.raises(BondGraphError, match="C:c already has its 1 bond"):
        g.bond("1", "c")
    g.bond("1", "n")
    with pytest.raises(BondGraphError, match=r"bond\('n', '1'\)"):
        g.bond("1", "n")  # a second bond into the TF: it must be its way out
    with pytest.raises(BondGraphError, match="no element or port named 'x'"):
        g.bond("U", "x")


def test_bonds_can_be_removed_and_remade() -> None:
    g = BondGraph("rl")
    g.add(Se("U", 2.0), OneJunction("1"), I("L", 0.5), R("r", 4.0), R("r2", 4.0))
    g.bond("U", "1")
    g.bond("1", "L")
    g.bond("1", "r")
    b = g.bond("1", "r2")
    g.remove_bond(b.name)
    with pytest.raises(BondGraphError, match="R:r2 needs 1 bond"):
        derive_equations(g)
    g.remove("r2")
    eq = derive_equations(g)  # L di/dt = U - r i: i -> U/r = 0.5
    result = simulate(eq, (0.0, 10.0), t_eval=[10.0], rtol=1e-10, atol=1e-12)
    assert result.flow("L")[-1] == pytest.approx(0.5, rel=1e-8)
    # removing a bond of an implied junction removes the junction and its other bond
    h = BondGraph("rc")
    h.add(R("R", 1.0), C("C", 1.0))
    first = h.bond("R", "C")
    h.remove_bond(first.name)
    assert not h.bonds and not h.implied and set(h.elements) == {"R", "C"}


def test_detectors_read_any_bond() -> None:
    # Se:U = 6 on a 0-junction with R:a = 2 and R:b = 3 in parallel: the bond into b carries
    # U / 3 = 2, the one into a U / 2 = 3 (not a junction's common variable).
    g = BondGraph("parallel")
    g.add(Se("U", 6.0), ZeroJunction("0"), R("a", 2.0), R("b", 3.0))
    g.bond("U", "0")
    g.bond("0", "a", name="to_a")
    g.bond("0", "b", name="to_b")
    g.detect_flow("fb", bond="to_b")
    g.detect_flow("fa", "a")  # a one-port: its bond
    with pytest.raises(BondGraphError, match="name a bond with bond="):
        g.detect_flow("bad", "0")
    eq = derive_equations(g)
    model = compile_model(eq)
    p = [eq.parameters[k] for k in model.parameter_names]
    fa, fb = model.function("s", [eq.signals["fa"], eq.signals["fb"]])(0.0, [], p, [])
    assert (fa, fb) == (pytest.approx(3.0), pytest.approx(2.0))


def dc_motor() -> BondGraph:
    g = BondGraph("dc motor")
    g.add(Se("U", Input()), OneJunction("1_i"), I("L", 0.05, initial=0.02), R("R", 0.5))
    g.add(GY("k", 0.1), OneJunction("1_w"), I("J", 0.2), R("B", 0.1))
    for tail, head in (("U", "1_i"), ("1_i", "L"), ("1_i", "R"), ("1_i", "k"), ("k", "1_w"),
                       ("1_w", "J"), ("1_w", "B")):  # fmt: skip
        g.bond(tail, head)
    return g


def test_results_by_name() -> None:
    t = np.linspace(0.0, 1.0, 5)
    result = simulate(derive_equations(dc_motor()), (0.0, 1.0), inputs={"U": 10.0}, t_eval=t,
                      rtol=1e-10, atol=1e-12)  # fmt: skip
    i, w = result.state("p_L") / 0.05, result.state("J") / 0.2
    np.testing.assert_allclose(result.flow("L"), i, rtol=1e-12)
    np.testing.assert_allclose(result.flow("1_i"), i, rtol=1e-12)  # a 1-junction's common flow
    np.testing.assert_allclose(result.effort("R"), 0.5 * i, rtol=1e-12)
    np.testing.assert_allclose(result.power("R"), 0.5 * i * i, rtol=1e-12)
    np.testing.assert_allclose(result.power("U"), 10.0 * i, rtol=1e-12)
    np.testing.assert_allclose(result.effort("J"), 0.1 * i - 0.1 * w, rtol=1e-9, atol=1e-12)
    with pytest.raises(KeyError, match="GY:k has 2 bonds"):
        result.flow("k")
    with pytest.raises(KeyError, match="no element or bond named 'nope'"):
        result.effort("nope")


def test_input_functions_are_checked_when_the_simulation_is_asked_for() -> None:
    model = compile_model(derive_equations(dc_motor()))
    with pytest.raises(ValueError, match="input 'U' gave 'ten'"):
        simulate(model, (0.0, 1.0), inputs={"U": lambda t: "ten"})
    with pytest.raises(ValueError, match=r"input 'U': u\(0\) raised"):
        simulate(model, (0.0, 1.0), inputs={"U": lambda t: 1.0 / 0.0})
    with pytest.raises(ValueError, match="has no default"):
        simulate(model, (0.0, 1.0))
    # a function of one float only (no arrays) still works, results included
    t = np.linspace(0.0, 2.0, 5)
    step = simulate(model, (0.0, 2.0), inputs={"U": lambda t: 0.0 if t < 1.0 else 10.0},
                    t_eval=t, breakpoints=[1.0], rtol=1e-9, atol=1e-12)  # fmt: skip
    assert step.power("U")[0] == 0.0 and step.power("U")[-1] > 0.0


def test_co_energy_states_integrate_flows_and_convert_initial_values() -> None:
    # States f_L = i and f_J = w: L di/dt = U - R i - k w, J dw/dt = k i - B w.
    eq = derive_equations(dc_motor(), variables="co-energy")
    assert [s.name for s in eq.states] == ["f_L", "f_J"]
    model = compile_model(eq)
    p = [eq.parameters[k] for k in model.parameter_names]
    di, dw = model.rhs(0.0, [2.0, 3.0], p, [10.0])
    assert di == pytest.approx((10.0 - 0.5 * 2.0 - 0.1 * 3.0) / 0.05, rel=1e-12)
    assert dw == pytest.approx((0.1 * 2.0 - 0.1 * 3.0) / 0.2, rel=1e-12)
    # p_L(0) = 0.02 is i(0) = p/L, with the L of the simulation
    assert simulate(model, (0.0, 1e-9), inputs={"U": 0.0}).y[0, 0] == pytest.approx(0.4)
    changed = simulate(model, (0.0, 1e-9), inputs={"U": 0.0}, parameters={"L": 0.1})
    assert changed.y[0, 0] == pytest.approx(0.2)
    energy = simulate(derive_equations(dc_motor()), (0.0, 2.0), inputs={"U": 10.0},
                      t_eval=[2.0], rtol=1e-11, atol=1e-12)  # fmt: skip
    co = simulate(model, (0.0, 2.0), inputs={"U": 10.0}, t_eval=[2.0], rtol=1e-11, atol=1e-12)
    assert co.state("L")[-1] == pytest.approx(energy.state("L")[-1], rel=1e-8)
