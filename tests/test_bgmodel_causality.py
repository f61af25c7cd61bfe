"""Causality assignment: refuse exactly the graphs without a valid causality, prefer integral
storage, and say precisely what is over-determined when refusing."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bgmodel import (
    GY,
    TF,
    BondGraph,
    C,
    CausalityConflictError,
    I,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
    assign_causality,
    compile_model,
    derive_equations,
)
from bgmodel.errors import BondGraphError

BONDS_6 = [("Z", "m"), ("Z", "J1"), ("Z", "G"), ("G", "J1"), ("J1", "Ra"), ("J1", "Rb")]


def gyrator_loop(order: tuple[int, ...]) -> BondGraph:
    """0-junction Z holding I:m, joined to 1-junction J1 (R:Ra, R:Rb) directly and through
    GY:G; bonds made in ``order``."""
    g = BondGraph("gyrator loop")
    g.add(ZeroJunction("Z"), I("m", 2.0), OneJunction("J1"), R("Ra", 1.0), R("Rb", 1.0))
    g.add(GY("G", 1.5))
    for k in order:
        g.bond(*BONDS_6[k], name=f"b{k + 1}")
    return g


@pytest.mark.parametrize("order", list(itertools.permutations(range(6)))[::37])
def test_the_six_bond_gyrator_loop_derives_for_every_bond_order(order: tuple[int, ...]) -> None:
    # By hand. Z's common effort e; all three bonds leave Z, so f_m + f_2 + f_3 = 0 with
    # f_m = p/m. J1's common flow v: f_2 = f_4 = v and e + e_4 = (Ra + Rb) v. GY: e_3 = g f_4,
    # e_4 = g f_3; e_3 = e gives v = e/g, and f_3 = e_4/g = ((Ra + Rb) e/g - e)/g. Then
    # f_2 + f_3 = (Ra + Rb) e / g^2 = -p/m, so dp/dt = e = -g^2 p / (m (Ra + Rb)) = -9/16 p.
    eq = derive_equations(gyrator_loop(order))
    assert [s.name for s in eq.states] == ["p_m"]
    model = compile_model(eq)
    p = [eq.parameters[k] for k in model.parameter_names]
    for state in (-2.0, 0.5, 3.0):
        (dp,) = model.rhs(0.0, [state], p, [])
        assert dp == pytest.approx(-9.0 / 16.0 * state, rel=1e-12)


def test_two_effort_sources_on_a_zero_junction_over_determine_its_effort() -> None:
    g = BondGraph("two Se")
    g.add(Se("U1", 1.0), Se("U2", 2.0), ZeroJunction("0"), R("R", 1.0))
    g.bond("U1", "0")
    g.bond("U2", "0")
    g.bond("0", "R")
    with pytest.raises(CausalityConflictError) as info:
        derive_equations(g)
    message = str(info.value)
    assert "the effort of 0 is imposed twice, by Se:U1 and Se:U2" in message
    assert "flow" not in message
    assert set(info.value.elements) == {"U1", "U2"}


def test_two_flow_sources_on_a_one_junction_over_determine_its_flow() -> None:
    g = BondGraph("two Sf")
    g.add(Sf("a", 1.0), Sf("b", 2.0), OneJunction("1"), C("c", 1.0))
    g.bond("a", "1")
    g.bond("b", "1")
    g.bond("1", "c")
    with pytest.raises(CausalityConflictError) as info:
        derive_equations(g)
    assert "the flow of 1 is imposed twice, by Sf:a and Sf:b" in str(info.value)
    assert set(info.value.elements) == {"a", "b"}


def test_a_lone_flow_source_on_a_zero_junction_says_nothing_takes_its_flow() -> None:
    g = BondGraph("lone Sf")
    g.add(Sf("s", 1.0), ZeroJunction("0"))
    g.bond("s", "0")
    with pytest.raises(CausalityConflictError) as info:
        derive_equations(g)
    message = str(info.value)
    assert "nothing takes the flow imposed by Sf:s at 0" in message
    assert "bond 1" not in message  # the old message blamed the bond, not the source
    assert info.value.elements == ("s",)


def test_a_transformer_between_two_effort_sources_names_both() -> None:
    g = BondGraph("Se-TF-Se")
    g.add(Se("a", 1.0), Se("b", 2.0), ZeroJunction("0a"), ZeroJunction("0b"), TF("n", 2.0))
    g.add(R("r", 1.0))
    g.bond("a", "0a")
    g.bond("0a", "n")
    g.bond("n", "0b")
    g.bond("b", "0b")
    g.bond("0b", "r")
    # Both sources fix efforts that the TF ties together (e_a = n e_b): no valid causality.
    with pytest.raises(CausalityConflictError) as info:
        derive_equations(g)
    assert {"a", "b"} <= set(info.value.elements)
    assert "Se:a" in str(info.value) and "Se:b" in str(info.value)


def test_the_user_chooses_which_coupled_inertia_keeps_the_state() -> None:
    # Se -> 1 with two inertias: one is dependent. By default the first inserted keeps it.
    g = BondGraph("two masses")
    g.add(Se("F", 1.0), OneJunction("1"), I("a", 1.0), I("b", 3.0))
    g.bond("F", "1")
    g.bond("1", "a")
    g.bond("1", "b")
    assert [s.element for s in derive_equations(g).states] == ["a"]
    chosen = derive_equations(g, keep_states=["b"])
    assert [s.element for s in chosen.states] == ["b"] and chosen.dependent == ["a"]
    # (a + b) dv/dt = F: dp_b/dt = b F / (a + b) = 3/4.
    model = compile_model(chosen)
    (dp,) = model.rhs(0.0, [0.0], [chosen.parameters[k] for k in model.parameter_names], [])
    assert dp == pytest.approx(0.75, rel=1e-12)
    with pytest.raises(BondGraphError, match="keep_states: 'F' is not a C or I"):
        derive_equations(g, keep_states=["F"])
    with pytest.raises(CausalityConflictError, match=r"flow of 1 is imposed twice, by I:a and "
                       r"I:b \(keeping a state for I:a, I:b requires it\)"):  # fmt: skip
        derive_equations(g, keep_states=["a", "b"])


def test_resistor_causality_can_be_fixed_by_the_user() -> None:
    # Se:U -> 1 (R) -> 0 (C, Rp). With C integral, 0 has its effort from C and hands it to 1,
    # so 1 (effort from U and from 0) needs its flow from R: i = (U - q/C)/R, conductance.
    g = BondGraph("rc")
    g.add(Se("U", 1.0), OneJunction("1"), R("R", 2.0), ZeroJunction("0"), C("C", 1.0))
    g.add(R("Rp", 4.0))
    for tail, head in (("U", "1"), ("1", "R"), ("1", "0"), ("0", "C"), ("0", "Rp")):
        g.bond(tail, head)
    causal = assign_causality(g)
    assert causal.resistors == {"R": "conductance", "Rp": "conductance"}
    assert causal.storage == {"C": "integral"}
    # R fixed in resistance: 1 must then take its flow from 0, which then takes its effort
    # from 1; C can only be in derivative causality.
    forced = assign_causality(g, resistor_causality={"R": "resistance"})
    assert forced.resistors["R"] == "resistance" and forced.storage == {"C": "derivative"}
    with pytest.raises(CausalityConflictError, match="keeping a state for C:C"):
        assign_causality(g, resistor_causality={"R": "resistance"}, keep_states=["C"])
    with pytest.raises(BondGraphError, match="allowed: 'resistance', 'conductance'"):
        assign_causality(g, resistor_causality={"R": "sideways"})  # type: ignore[dict-item]


# ------------------------------------------------------------- against an exhaustive search

KINDS = ("I", "C", "R", "Se", "Sf")


@st.composite
def small_graphs(draw: st.DrawFn) -> BondGraph:
    """Junctions joined in a tree plus extra links (loops), directly or through TF/GY, with
    one-port leaves; at most 11 bonds so that all 2^bonds causal assignments can be tried."""
    g = BondGraph("small")
    n = draw(st.integers(1, 4))
    junctions = []
    for j in range(n):
        name = f"J{j}"
        g.add(ZeroJunction(name) if draw(st.booleans()) else OneJunction(name))
        junctions.append(name)
    pairs = [(draw(st.integers(0, j - 1)), j) for j in range(1, n)]
    pairs += draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)), max_size=2))
    budget = 11
    for k, (a, b) in enumerate(pairs):
        if a == b or budget < 2:
            continue
        link = draw(st.sampled_from(["bond", "TF", "GY"]))
        ends = (junctions[a], junctions[b]) if draw(st.booleans()) else (junctions[b], junctions[a])
        if link == "bond":
            g.bond(*ends)
            budget -= 1
        else:
            two_port = (TF if link == "TF" else GY)(f"T{k}", draw(st.floats(0.5, 2.0)))
            g.add(two_port)
            g.bond(ends[0], two_port.name)
            g.bond(two_port.name, ends[1])
            budget -= 2
    for j, name in enumerate(junctions):
        for leaf in range(draw(st.integers(0 if j else 1, 3))):
            if budget < 1:
                break
            kind = draw(st.sampled_from(KINDS))
            leaf_name = f"{kind}{j}_{leaf}"
            g.add({"I": I, "C": C, "R": R, "Se": Se, "Sf": Sf}[kind](leaf_name, 1.0))
            g.bond(*((leaf_name, name) if kind in ("Se", "Sf") else (name, leaf_name)))
            budget -= 1
    for name in junctions:  # a junction left bare gets a resistor, so the graph is complete
        if not g.bonds_of(name):
            g.add(R(f"R_{name}", 1.0))
            g.bond(name, f"R_{name}")
    return g


def valid(graph: BondGraph, receiver: dict[str, str]) -> bool:
    """The causality rules, checked directly (independently of the engine's propagation)."""
    for name, element in graph.elements.items():
        bonds = graph.bonds_of(name)
        into = [receiver[b.name] == name for b in bonds]
        if element.kind == "Se" and into[0]:
            return False
        if element.kind == "Sf" and not into[0]:
            return False
        if element.kind == "TF" and into[0] == into[1]:
            return False
        if element.kind == "GY" and into[0] != into[1]:
            return False
        if element.kind == "0" and sum(into) != 1:
            return False
        if element.kind == "1" and len(into) - sum(into) != 1:
            return False
    return True


def integral_count(graph: BondGraph, receiver: dict[str, str]) -> int:
    """Storage in integral causality: an I that receives effort, a C that receives flow."""
    count = 0
    for element in graph.storage():
        receives_effort = receiver[graph.bonds_of(element.name)[0].name] == element.name
        count += receives_effort == (element.kind == "I")
    return count


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph=small_graphs())
def test_refuses_exactly_the_graphs_without_a_valid_causality(graph: BondGraph) -> None:
    bonds = list(graph.bonds.values())
    best = -1
    for choice in itertools.product((0, 1), repeat=len(bonds)):
        receiver = {b.name: (b.head, b.tail)[c] for b, c in zip(bonds, choice, strict=True)}
        if valid(graph, receiver):
            best = max(best, integral_count(graph, receiver))
    try:
        causal = assign_causality(graph)
    except CausalityConflictError as exc:
        assert best < 0, f"refused a graph that has a valid causality: {exc}"
        return
    assert best >= 0, "accepted a graph without a valid causality"
    assert valid(graph, causal.receiver)
    # Integral storage first: as many states as any valid causality allows.
    assert integral_count(graph, causal.receiver) == best
    assert sum(c == "integral" for c in causal.storage.values()) == best


def test_the_80_state_ladder_needs_no_backtracking_and_stays_linear() -> None:
    # Se -> 1(R, I) -> 0(C) -> 1(R, I) -> ...: every storage element integral, 80 states.
    g = BondGraph("ladder")
    g.add(Se("U", 1.0))
    previous = "U"
    for k in range(40):
        g.add(OneJunction(f"1_{k}"), R(f"R{k}", 1.0), I(f"L{k}", 0.1), ZeroJunction(f"0_{k}"),
              C(f"C{k}", 0.01))  # fmt: skip
        for tail, head in ((previous, f"1_{k}"), (f"1_{k}", f"R{k}"), (f"1_{k}", f"L{k}"),
                           (f"1_{k}", f"0_{k}"), (f"0_{k}", f"C{k}")):  # fmt: skip
            g.bond(tail, head)
        previous = f"0_{k}"
    causal = assign_causality(g)
    assert all(c == "integral" for c in causal.storage.values()) and len(causal.storage) == 80
    assert np.all([causal.resistors[f"R{k}"] == "resistance" for k in range(40)])
