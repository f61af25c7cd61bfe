"""A law leaving its domain along a run raises DomainError naming the element, the operation,
the values and the time, instead of a silent NaN."""

from __future__ import annotations

import numpy as np
import pytest

from bgmodel import (
    TIME,
    BondGraph,
    C,
    DomainError,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
    derive_equations,
    log,
    piecewise,
    simulate,
    sqrt,
)

Q0, DRAIN = 2.0, 1.0  # initial amount (mol), drain (mol/s)


def drained_species(resistance: float = 1.0e6) -> BondGraph:
    """Sf:drain (-DRAIN) -> 0_A (C:A with e = log(q), R:leak): dq/dt = -DRAIN - log(q) / R,
    which empties A near t = Q0 / DRAIN (the leak is 1e-6 of the drain)."""
    g = BondGraph("drained")
    g.add(Sf("drain", -DRAIN), ZeroJunction("0_A"), R("leak", resistance),
          C("A", law=lambda q: log(q), initial=Q0))  # fmt: skip
    for tail, head in (("drain", "0_A"), ("0_A", "A"), ("0_A", "leak")):
        g.bond(tail, head)
    return g


def test_the_log_of_a_negative_amount_names_the_law_the_variable_and_the_time() -> None:
    with pytest.raises(DomainError) as info:
        simulate(derive_equations(drained_species()), (0.0, 5.0), max_step=0.01)
    error = info.value
    assert error.element == "C:A" and "log(q_A)" in error.operation
    assert error.values["q_A"] <= 0.0
    assert Q0 / DRAIN - 0.05 < error.time_s < Q0 / DRAIN + 0.05
    assert "the law of C:A left its domain: log(q_A)" in str(error)


def test_a_batch_member_leaving_the_domain_is_reported() -> None:
    # Only the member with the smaller initial amount empties within 1.5 s (at t = 1).
    eq = derive_equations(drained_species())
    with pytest.raises(DomainError) as info:
        simulate(eq, (0.0, 1.5), x0=np.array([[1.0, 3.0]]), max_step=0.01)
    assert info.value.element == "C:A" and 0.95 < info.value.time_s < 1.05


def test_the_square_root_of_a_negative_pressure_is_named() -> None:
    # Se:P = 1 - t on 0 with an orifice R: f = sqrt(e), one-way; the pressure is negative
    # from t = 1 on.
    g = BondGraph("orifice")
    g.add(Se("P", 1.0 - TIME), ZeroJunction("0"), R("orifice", flow_of_effort=lambda e: sqrt(e)))
    g.bond("P", "0")
    g.bond("0", "orifice")
    g.integrate("volume", g.detect_flow("q", "orifice"))
    with pytest.raises(DomainError) as info:
        simulate(derive_equations(g), (0.0, 2.0), max_step=0.01)
    assert info.value.element == "R:orifice" and "sqrt" in info.value.operation
    assert 1.0 < info.value.time_s <= 1.011 and info.value.values["t"] > 1.0


def test_a_division_by_zero_inside_a_law_is_named() -> None:
    # Sf:v -> 1 -> R:inv with e = 1 / f, a flow that drops to 0 at t = 1; "work" integrates e.
    g = BondGraph("inverse")
    g.add(Sf("v", piecewise((1.0, TIME < 1.0), otherwise=0.0)), OneJunction("1"),
          R("inv", effort_of_flow=lambda f: 1.0 / f))  # fmt: skip
    g.bond("v", "1")
    g.bond("1", "inv")
    g.integrate("work", g.detect_effort("e", "inv"))
    with pytest.raises(DomainError) as info:
        simulate(derive_equations(g), (0.0, 2.0), max_step=0.01)
    assert info.value.element == "R:inv" and "divides by" in str(info.value)
    assert 1.0 <= info.value.time_s <= 1.011
