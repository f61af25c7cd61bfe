"""The bond-graph engine against closed-form solutions derived by hand."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from bgmodel import (
    GY,
    TF,
    AlgebraicLoopError,
    BondGraph,
    C,
    CausalityConflictError,
    DerivativeCausalityError,
    I,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
    compile_model,
    derive_equations,
    simulate,
    user_function,
)


def mass_spring_damper(m: float, b: float, k: float, force: float) -> BondGraph:
    """Se:F -> 1 (common velocity) with I:m, R:b, C:1/k."""
    g = BondGraph("msd")
    g.add(Se("F", force), OneJunction("1_v"), I("m", m), R("b", b), C("c", 1.0 / k))
    for element in ("m", "b", "c"):
        g.bond("1_v", element)
    g.bond("F", "1_v")
    return g


def dc_motor(voltage: float, L: float, Rw: float, k: float, J: float, B: float) -> BondGraph:
    """Se:U -> 1_i (I:L, R:R) -> GY:k -> 1_w (I:J, R:B)."""
    g = BondGraph("dc motor")
    g.add(Se("U", voltage), OneJunction("1_i"), I("L", L), R("R", Rw), GY("k", k))
    g.add(OneJunction("1_w"), I("J", J), R("B", B))
    g.bond("U", "1_i")
    g.bond("1_i", "L")
    g.bond("1_i", "R")
    g.bond("1_i", "k")
    g.bond("k", "1_w")
    g.bond("1_w", "J")
    g.bond("1_w", "B")
    return g


def test_mass_spring_damper_matches_matrix_exponential() -> None:
    # States p (momentum of m) and q (spring deflection). 1-junction: F = dp/dt + b v + k q with
    # v = p/m, dq/dt = v. So d/dt [p, q] = A [p, q] + [F, 0], A = [[-b/m, -k], [1/m, 0]], and
    # x(t) = expm(A t) x0 + A^-1 (expm(A t) - I) [F, 0].
    m, b, k, force = 2.0, 0.7, 5.0, 3.0
    eq = derive_equations(mass_spring_damper(m, b, k, force))
    assert [s.name for s in eq.states] == ["p_m", "q_c"]
    A = np.array([[-b / m, -k], [1 / m, 0.0]])
    u = np.array([force, 0.0])
    x0 = np.array([0.4, -0.1])
    t = np.linspace(0.0, 6.0, 61)
    result = simulate(eq, (0.0, 6.0), x0=x0, t_eval=t, rtol=1e-11, atol=1e-13)
    expected = np.array(
        [
            scipy.linalg.expm(A * ti) @ x0
            + np.linalg.solve(A, (scipy.linalg.expm(A * ti) - np.eye(2)) @ u)
            for ti in t
        ]
    ).T
    np.testing.assert_allclose(result.y, expected, rtol=1e-8, atol=1e-10)


def test_dc_motor_steady_speed_is_Uk_over_RB_plus_k2() -> None:
    # Steady state: di/dt = 0 -> U = R i + k w; dw/dt = 0 -> k i = B w.
    # So w = U k / (R B + k^2). Paper motor: 10 * 0.1 / (0.5 * 0.1 + 0.01) = 16.667 rad/s.
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    result = simulate(eq, (0.0, 40.0), t_eval=[40.0], method="LSODA", rtol=1e-10, atol=1e-12)
    assert result.state("p_J")[-1] / 0.2 == pytest.approx(16.6666667, rel=1e-7)
    assert result.state("p_L")[-1] / 0.05 == pytest.approx(16.6666667, rel=1e-7)  # i = B w / k


def test_printed_equations_read_like_the_textbook() -> None:
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    text = eq.to_text()
    assert "dp_L/dt = U - R*p_L/L - k*p_J/J" in text
    assert "dp_J/dt = k*p_L/L - B*p_J/J" in text
    latex = eq.to_latex()
    assert latex.startswith("\\begin{aligned}") and "\\frac{R p_{L}}{L}" in latex


def test_rigidly_coupled_inertias_are_reduced_to_one_state() -> None:
    # Se:F -> 1_a (I:I1) -> TF:n -> 1_b (I:I2, R:b): the TF makes f_b = n f_a, so I2 is dependent.
    # 1_b: e_b = I2 n df_a/dt + b n f_a; 1_a: F = I1 df_a/dt + n e_b
    #   => (I1 + n^2 I2) df_a/dt = F - n^2 b f_a,
    #   f_a(t) = F / (n^2 b) * (1 - exp(-n^2 b t / (I1 + n^2 I2))).
    I1, I2, n, b, force = 0.3, 0.2, 2.0, 0.5, 1.5
    g = BondGraph("coupled")
    g.add(Se("F", force), OneJunction("1_a"), I("I1", I1), TF("n", n))
    g.add(OneJunction("1_b"), I("I2", I2), R("b", b))
    g.bond("F", "1_a")
    g.bond("1_a", "I1")
    g.bond("1_a", "n")
    g.bond("n", "1_b")
    g.bond("1_b", "I2")
    g.bond("1_b", "b")
    eq = derive_equations(g)
    assert eq.dependent == ["I2"]
    assert [s.name for s in eq.states] == ["p_I1"]
    t = np.linspace(0.0, 3.0, 31)
    result = simulate(eq, (0.0, 3.0), t_eval=t, rtol=1e-11, atol=1e-13, energy=True)
    tau = (I1 + n * n * I2) / (n * n * b)
    expected = force / (n * n * b) * (1.0 - np.exp(-t / tau))
    np.testing.assert_allclose(result.state("p_I1") / I1, expected, rtol=1e-8, atol=1e-12)
    # The dependent inertia's kinetic energy I2 (n f_a)^2 / 2 is part of the stored energy.
    stored = result.stored_energy()
    np.testing.assert_allclose(stored, 0.5 * (I1 + n * n * I2) * expected**2, rtol=1e-7, atol=1e-12)
    assert np.abs(result.energy_balance_error()).max() < 1e-8


def resistive_loop(r1_law: object = None) -> BondGraph:
    """Se:U -> 1_a (R:R1) -> 0_b (R:R2) -> 1_c (I:L, R:R3): R1 and R2 form an algebraic loop."""
    g = BondGraph("loop")
    r1 = R("R1", 2.0) if r1_law is None else R("R1", effort_of_flow=r1_law)
    g.add(Se("U", 12.0), OneJunction("1_a"), r1, ZeroJunction("0_b"), R("R2", 3.0))
    g.add(OneJunction("1_c"), I("L", 0.5), R("R3", 1.0))
    g.bond("U", "1_a")
    g.bond("1_a", "R1")
    g.bond("1_a", "0_b")
    g.bond("0_b", "R2")
    g.bond("0_b", "1_c")
    g.bond("1_c", "L")
    g.bond("1_c", "R3")
    return g


def test_algebraic_loop_is_detected_and_solved() -> None:
    # The node voltage e at 0_b satisfies e = U - R1 (e/R2 + i), i = p/L the inductor current:
    #   e = (U - R1 i) R2 / (R1 + R2),  L di/dt = e - R3 i.
    # Steady current: i = U R2 / (R1 + R2) / (R1 R2 / (R1 + R2) + R3) = 12*3/5 / (6/5 + 1).
    eq = derive_equations(resistive_loop())
    assert eq.loops, "the R1-R2 loop must be reported"
    model = compile_model(eq)
    for p in (-3.0, 0.0, 0.7, 4.2):
        i = p / 0.5
        expected = (12.0 - 2.0 * i) * 3.0 / 5.0 - 1.0 * i
        (dp,) = model.rhs(0.0, [p], [eq.parameters[k] for k in model.parameter_names], [])
        assert dp == pytest.approx(expected, rel=1e-12)
    result = simulate(model, (0.0, 20.0), t_eval=[20.0], rtol=1e-10, atol=1e-12)
    assert result.state("p_L")[-1] / 0.5 == pytest.approx(12 * 3 / 5 / (6 / 5 + 1), rel=1e-8)


def test_nonlinear_algebraic_loop_is_solved_by_newton() -> None:
    # R1: e = 2 f1 + f1^3 with f1 = e_b / R2 + i through R1, e_b = U - 2 f1 - f1^3: given the
    # inductor current i = p / L, f1 solves f1^3 + (2 + R2) f1 / R2 ... with R2 = 3:
    # 3 f1 = U - 2 f1 - f1^3 + 3 i, i.e. f1^3 + 5 f1 - (U + 3 i) = 0 (one real root), and
    # dp/dt = e_b - R3 i = U - 2 f1 - f1^3 - i.
    eq = derive_equations(resistive_loop(r1_law=lambda f: 2.0 * f + f * f * f))
    assert eq.loops and eq.newton
    model = compile_model(eq)
    p_values = [eq.parameters[k] for k in model.parameter_names]
    for p in (-3.0, 0.0, 0.7, 4.2):
        i = p / 0.5
        (f1,) = [r.real for r in np.roots([1.0, 0.0, 5.0, -(12.0 + 3 * i)]) if abs(r.imag) < 1e-9]
        (dp,) = model.rhs(0.0, [p], p_values, [])
        assert dp == pytest.approx(12.0 - 2 * f1 - f1**3 - i, rel=1e-12)


def test_flow_source_driving_a_nonlinear_inertia_is_refused() -> None:
    # Sf imposes the flow of I: derivative causality with a nonlinear law cannot be eliminated.
    g = BondGraph("forced")
    g.add(Sf("v", 1.0), OneJunction("1"), I("m", law=lambda p: p + p * p * p))
    g.bond("v", "1")
    g.bond("1", "m")
    with pytest.raises(DerivativeCausalityError) as info:
        derive_equations(g)
    assert info.value.elements == ("m",)


def test_batch_on_trailing_axis_equals_separate_solves() -> None:
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    model = compile_model(eq)
    voltages = np.array([-5.0, 2.0, 10.0])
    t = np.linspace(0, 5, 11)
    batch = simulate(model, (0, 5), parameters={"U": voltages}, t_eval=t, rtol=1e-10, atol=1e-12)
    assert batch.y.shape == (2, 3, 11)
    for j, u in enumerate(voltages):
        single = simulate(model, (0, 5), parameters={"U": u}, t_eval=t, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(batch.y[:, j, :], single.y, rtol=1e-7, atol=1e-9)


def test_stiff_batched_solve_uses_sparse_jacobian() -> None:
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    k = np.array([0.05, 0.1, 0.2])
    result = simulate(
        eq, (0, 40), parameters={"k": k}, t_eval=[40.0], method="BDF", rtol=1e-9, atol=1e-11
    )
    assert result.njev > 0
    np.testing.assert_allclose(result.y[1, :, -1] / 0.2, 10 * k / (0.05 + k**2), rtol=1e-6)


@pytest.mark.parametrize("method", ["LSODA", "BDF", "Radau"])
def test_an_estimated_jacobian_solves_the_stiff_motor_to_its_closed_form(method: str) -> None:
    # The same stiff motor (electrical time constant L/R = 0.1 s beside a 40 s run) on the
    # solver's own finite-difference Jacobian: the closed form w = U k / (R B + k^2) still
    # holds, and no analytic Jacobian is derived or compiled for it (the model keeps none).
    model = compile_model(derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1)))
    result = simulate(model, (0.0, 40.0), t_eval=[40.0], method=method, rtol=1e-10, atol=1e-12,
                      jacobian="estimated")  # fmt: skip
    assert result.state("p_J")[-1] / 0.2 == pytest.approx(10 * 0.1 / (0.05 + 0.01), rel=1e-7)
    assert model._jacobians == {} and model._jacobian_exprs == {}
    simulate(model, (0.0, 1.0), method=method)  # the analytic default derives one
    assert model._jacobians


def test_an_estimated_jacobian_on_a_stiff_batch_keeps_each_member_its_closed_form() -> None:
    # A batch on finite differences: the block-diagonal sparsity groups its columns, and each
    # member reaches its own w = U k / (R B + k^2).
    k = np.array([0.05, 0.1, 0.2])
    result = simulate(derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1)), (0, 40),
                      parameters={"k": k}, t_eval=[40.0], method="BDF", rtol=1e-9, atol=1e-11,
                      jacobian="estimated")  # fmt: skip
    np.testing.assert_allclose(result.y[1, :, -1] / 0.2, 10 * k / (0.05 + k**2), rtol=1e-6)


def test_an_unknown_jacobian_source_is_refused_by_name() -> None:
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    with pytest.raises(ValueError, match=r"jacobian must be one of .*'numeric'"):
        simulate(eq, (0.0, 1.0), method="LSODA", jacobian="numeric")  # type: ignore[arg-type]


def test_breakpoints_restart_the_solver_at_input_jumps() -> None:
    # RL circuit with a voltage step at t = 1: i(t) = U/R (1 - exp(-R (t - 1) / L)) after it.
    g = BondGraph("rl")
    g.add(Se("U", lambda t: np.where(np.asarray(t) < 1.0, 0.0, 2.0)))
    g.add(OneJunction("1"), I("L", 0.1), R("R", 0.5))
    g.bond("U", "1")
    g.bond("1", "L")
    g.bond("1", "R")
    t = np.linspace(0, 2, 21)
    result = simulate(derive_equations(g), (0, 2), t_eval=t, breakpoints=[1.0], rtol=1e-10,
                      atol=1e-12)  # fmt: skip
    expected = np.where(t < 1, 0.0, 4.0 * (1 - np.exp(-5.0 * (t - 1.0))))
    np.testing.assert_allclose(result.state("p_L") / 0.1, expected, atol=1e-8)


# ------------------------------------------------------------------- properties on random graphs

LEAVES = ("I", "C", "R", "Se", "Sf")


@st.composite
def random_graphs(draw: st.DrawFn) -> BondGraph:
    """A chain of alternating junctions joined directly or through TF/GY, with random leaves."""
    g = BondGraph("random")
    n_junctions = draw(st.integers(1, 5))
    first = draw(st.sampled_from(["0", "1"]))
    names = []
    for j in range(n_junctions):
        kind = first if j % 2 == 0 else ("1" if first == "0" else "0")
        name = f"J{j}"
        g.add(ZeroJunction(name) if kind == "0" else OneJunction(name))
        names.append(name)
        for leaf in range(draw(st.integers(1, 3))):
            kind_leaf = draw(st.sampled_from(LEAVES))
            value = draw(st.floats(0.2, 5.0))
            leaf_name = f"{kind_leaf}{j}_{leaf}"
            build = {"I": I, "C": C, "R": R, "Se": Se, "Sf": Sf}[kind_leaf]
            g.add(build(leaf_name, value))
            if kind_leaf in ("Se", "Sf"):
                g.bond(leaf_name, name)
            else:
                g.bond(name, leaf_name)
        if j:
            link = draw(st.sampled_from(["bond", "TF", "GY"]))
            if link == "bond":
                g.bond(names[j - 1], name)
            else:
                modulus = draw(st.floats(0.3, 3.0))
                two_port = TF(f"T{j}", modulus) if link == "TF" else GY(f"G{j}", modulus)
                g.add(two_port)
                g.bond(names[j - 1], two_port.name)
                g.bond(two_port.name, name)
    return g


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(graph=random_graphs(), seed=st.integers(0, 2**31 - 1))
def test_junction_and_two_port_power_balances_on_random_graphs(graph: BondGraph, seed: int) -> None:
    try:
        eq = derive_equations(graph)
    except (CausalityConflictError, DerivativeCausalityError, AlgebraicLoopError):
        assume(False)
        return
    model = compile_model(eq)
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(len(eq.states), 4))
    p = [eq.parameters[k] for k in model.parameter_names]
    bonds = list(eq.efforts)
    values = model.function("bonds", [*eq.efforts.values(), *eq.flows.values()])(0.0, x, p, [])
    e = dict(zip(bonds, values[: len(bonds)], strict=True))
    f = dict(zip(bonds, values[len(bonds) :], strict=True))
    for name, element in graph.elements.items():
        attached = graph.bonds_of(name)
        signs = [1.0 if b.head == name else -1.0 for b in attached]
        power_in = sum(s * e[b.name] * f[b.name] for s, b in zip(signs, attached, strict=True))
        if element.kind in ("0", "1", "TF", "GY"):
            # Junctions and two-ports neither store nor dissipate: net power in is zero.
            scale = sum(abs(e[b.name] * f[b.name]) for b in attached) + 1.0
            assert np.all(np.abs(power_in) <= 1e-9 * scale)
    # Instantaneous energy balance: dH/dt = sum(source power) - sum(resistor power), where
    # dH/dt = sum_i e_i f_i over storage bonds (power into storage). Holds with dependent storage
    # too, since its power e f is the rate of change of its energy.
    storage_power = sum(
        e[graph.bonds_of(s.name)[0].name] * f[graph.bonds_of(s.name)[0].name]
        for s in graph.storage()
    )
    sources = sum(e[graph.bonds_of(n)[0].name] * f[graph.bonds_of(n)[0].name]
                  for n, el in graph.elements.items() if el.kind in ("Se", "Sf"))  # fmt: skip
    resistors = sum(e[graph.bonds_of(n)[0].name] * f[graph.bonds_of(n)[0].name]
                    for n, el in graph.elements.items() if el.kind == "R")  # fmt: skip
    total = np.abs(storage_power) + np.abs(sources) + np.abs(resistors) + 1.0
    assert np.all(np.abs(sources - resistors - storage_power) <= 1e-9 * total)


def test_batch_given_through_a_callable_input_and_its_limits() -> None:
    # An input function returning shape (k,) defines the batch as a constant array would.
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    model = compile_model(eq)
    g = BondGraph("rl")
    g.add(Se("U", lambda t: np.array([1.0, 2.0])), OneJunction("1"), I("L", 0.1), R("R", 0.5))
    g.bond("U", "1")
    g.bond("1", "L")
    g.bond("1", "R")
    # RL: i(t) = U/R (1 - exp(-R t / L)); at t = 2 s, exp(-10) ~ 4.5e-5.
    result = simulate(derive_equations(g), (0, 2), t_eval=[2.0], rtol=1e-10, atol=1e-12)
    expected = np.array([2.0, 4.0]) * (1 - np.exp(-10.0))
    np.testing.assert_allclose(result.y[0, :, -1] / 0.1, expected, rtol=1e-8)
    with pytest.raises(ValueError, match="LSODA"):
        simulate(model, (0, 1), parameters={"U": np.array([1.0, 2.0])}, method="LSODA")
    with pytest.raises(ValueError, match="t_eval"):
        simulate(model, (0, 1), t_eval=[0.5, 2.0])


def test_energy_balance_with_an_implicit_solver_uses_the_full_jacobian() -> None:
    # Radau with the energy quadratures: the balance closes to the solver's tolerance.
    eq = derive_equations(dc_motor(10.0, 0.05, 0.5, 0.1, 0.2, 0.1))
    result = simulate(eq, (0, 10), t_eval=np.linspace(0, 10, 11), method="Radau", rtol=1e-9,
                      atol=1e-9, energy=True)  # fmt: skip
    energy_in = result.energy_in["U"][-1]
    assert np.max(np.abs(result.energy_balance_error())) < 1e-7 * energy_in


def test_user_function_in_a_resistor_law_prints_compiles_and_runs_stiff() -> None:
    # A measured friction curve given only numerically (no derivative): printed by name, used by
    # the compiled code, and implicit solvers fall back to finite-difference Jacobians.
    # Se:F -> 1 (I:m, R:curve) with curve(v) = 2 tanh(5 v): steady speed where 2 tanh(5 v) = F,
    # v = atanh(F/2) / 5 = atanh(0.5) / 5 = 0.10986 m/s for F = 1 N.
    curve = user_function("friction_curve", lambda v: 2.0 * np.tanh(5.0 * v))
    g = BondGraph("curve")
    g.add(Se("F", 1.0), OneJunction("1"), I("m", 0.5), R("b", effort_of_flow=curve))
    g.bond("F", "1")
    g.bond("1", "m")
    g.bond("1", "b")
    eq = derive_equations(g)
    assert "friction_curve(p_m/m)" in eq.to_text()
    for method in ("Radau", "BDF"):
        result = simulate(eq, (0, 10), t_eval=[10.0], method=method, rtol=1e-9, atol=1e-12)
        assert result.state("p_m")[-1] / 0.5 == pytest.approx(np.arctanh(0.5) / 5, rel=1e-6)
    batch = simulate(eq, (0, 10), t_eval=[10.0], parameters={"F": np.array([0.5, 1.0])},
                     method="BDF", rtol=1e-9, atol=1e-12)  # fmt: skip
    np.testing.assert_allclose(batch.y[0, :, -1] / 0.5, np.arctanh([0.25, 0.5]) / 5, rtol=1e-6)


def test_labels_read_as_drawn_also_inside_parts() -> None:
    # kind:name, the kind's own prefix dropped from the (last part of the) name
    from bgmodel import BondGraph, OneJunction
    from bgmodel.elements import TF

    assert TF("TF_r1", 0.05).label == "TF:r1"
    part = BondGraph("wheel")
    part.add(OneJunction("1_w"), TF("TF_r", 0.05))
    part.bond("1_w", "TF_r")
    part.port("rim", "TF_r")
    robot = BondGraph("robot")
    robot.include(part, "left")
    assert robot.elements["left.TF_r"].label == "TF:left.r"
    assert robot.elements["left.1_w"].label == "left.1_w"


def test_the_models_evaluation_cache_is_bounded_and_keeps_what_is_used() -> None:
    from bgmodel.expr import const
    from bgmodel.simulate import CACHE_SIZE

    model = compile_model(derive_equations(resistive_loop()))
    (p_l,) = [s.symbol for s in model.equations.states]
    first = model.cached("evaluate", [p_l * 1.0])
    early = model.cached("evaluate", [p_l * 2.0])
    for k in range(3 * CACHE_SIZE):
        model.cached("evaluate", [p_l * const(k + 2.0)])
        assert model.cached("evaluate", [p_l * 1.0]) is first  # used each time: kept
        assert len(model._cache) <= CACHE_SIZE
    assert model.cached("evaluate", [p_l * 2.0]) is not early  # dropped long ago: compiled again
    assert len(model._cache) == CACHE_SIZE
