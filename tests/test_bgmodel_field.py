"""The IR-field (``bgmodel.elements.IR``): a multiport whose efforts are a law of its ports'
flow derivatives, flows and displacements, in derivative causality, its rates solved with the
graph's accelerations (by Newton where the law is piecewise). Every expected number below is
derived by hand in the comments."""

import math

import numpy as np
import pytest

from bgmodel import (
    IR,
    BondGraph,
    BondGraphError,
    CausalityConflictError,
    I,
    OneJunction,
    R,
    Se,
    Sf,
    absolute,
    derive_equations,
    piecewise,
    sign,
    simulate,
)
from bgmodel.drawing import render
from bgmodel.expr import Expr
from tests.test_bgmodel_drawing import overlaps_in_figure

M, M_C, C = 2.0, 0.5, 3.0  # kg, kg, N s/m
FORCE = 6.0  # N


def _block(contact: str) -> BondGraph:
    """Se:F -> 1 (I:m) and a contact on the same junction: an IR-field m_c df/dt + c f, or
    the pair I:m_c + R:c it stands for."""
    g = BondGraph("block")
    g.add(Se("F", FORCE), OneJunction("1"), I("m", M))
    g.bond("F", "1")
    g.bond("1", "m")
    if contact == "field":
        g.add(IR("contact", 1, lambda a, f, q: [M_C * a[0] + C * f[0]]))
        g.bond("1", "contact")
    else:
        g.add(I("m_c", M_C), R("c", C))
        g.bond("1", "m_c")
        g.bond("1", "c")
    return g


@pytest.mark.parametrize("contact", ["field", "pair"])
def test_a_linear_field_is_an_inertia_and_a_resistor_on_its_port(contact: str) -> None:
    # On one 1-junction: m dv/dt = F - (m_c dv/dt + c v), so (m + m_c) dv/dt = F - c v and from
    # rest v(t) = F/c (1 - exp(-c t / (m + m_c))): F/c = 2 m/s, time constant 2.5/3 s.
    t = np.linspace(0.0, 3.0, 7)
    result = simulate(derive_equations(_block(contact)), (0.0, 3.0), t_eval=t, rtol=1e-10,
                      atol=1e-12)  # fmt: skip
    expected = FORCE / C * (1.0 - np.exp(-C * t / (M + M_C)))
    assert np.max(np.abs(result.flow("m") - expected)) < 1e-8


def test_a_linear_field_has_its_law_on_its_bond_and_takes_its_power() -> None:
    # The field's effort is m_c dv/dt + c v with dv/dt = (F - c v)/(m + m_c); at v = 1 m/s:
    # dv/dt = 3/2.5 = 1.2 m/s^2, effort 0.5 * 1.2 + 3 = 3.6 N, power 3.6 W into the field.
    eq = derive_equations(_block("field"))
    result = simulate(eq, (0.0, 1e-9), x0={"p_m": M * 1.0}, t_eval=[0.0])
    assert result.effort("contact")[0] == pytest.approx(3.6, rel=1e-12)
    assert result.power("contact")[0] == pytest.approx(3.6, rel=1e-12)
    assert eq.dependent == []  # the field keeps no state


def test_a_field_reads_its_displacement_a_state_of_its_own() -> None:
    # e = c f + k q on the block's junction: m x'' + c x' + k x = F, critically damped at
    # m = 1 kg, k = 4 N/m, c = 4 N s/m (omega = 2 rad/s): from rest
    # x = F/k (1 - (1 + omega t) exp(-omega t)).
    g = BondGraph("spring")
    g.add(Se("F", 1.0), OneJunction("1"), I("m", 1.0),
          IR("spring", 1, lambda a, f, q: [4.0 * f[0] + 4.0 * q[0]], displacements=True))
    g.bond("F", "1")
    g.bond("1", "m")
    g.bond("1", "spring")
    eq = derive_equations(g)
    assert [s.name for s in eq.states] == ["p_m", "q_spring.0"]
    t = np.linspace(0.0, 4.0, 9)
    result = simulate(eq, (0.0, 4.0), t_eval=t, rtol=1e-10, atol=1e-12)
    expected = 0.25 * (1.0 - (1.0 + 2.0 * t) * np.exp(-2.0 * t))
    assert np.max(np.abs(result.state("q_spring.0") - expected)) < 1e-9


# A MuJoCo-like elliptic cone on (normal, tangential) ports (MuJoCo's "Computation" chapter,
# soft constraints): jar = (a_n + B v_n - A0, a_t + B v_t), A0 = m g R_n the held sink's
# spring (so that at rest f_n = D_n A0 = m g); D_n = 1/R_n, D_t = impratio D_n,
# mu = mu_f / sqrt(impratio), t = |jar_t|: top zone jar_n >= mu_f t: f = 0; bottom zone
# mu^2 jar_n + mu_f t <= 0: f = -D jar; else f_n = C (mu_f t - jar_n), C = D_n / (1 + mu^2),
# f_t = -mu_f f_n sign(jar_t). The port efforts resist: e = -f.
GRAVITY, MASS, MU_F, IMPRATIO, R_N, DAMPING = 9.81, 1.0, 0.5, 1.0, 0.1, 100.0
D_N, D_T = 1.0 / R_N, IMPRATIO / R_N
MU = MU_F / math.sqrt(IMPRATIO)
A0 = MASS * GRAVITY * R_N
C_MID = D_N / (1.0 + MU * MU)


def _cone(a: tuple[Expr, ...], f: tuple[Expr, ...], q: tuple[Expr, ...]) -> list[Expr]:
    jn = a[0] + DAMPING * f[0] - A0
    jt = a[1] + DAMPING * f[1]
    t = absolute(jt)
    middle = C_MID * (MU_F * t - jn)
    top, bottom = jn - MU_F * t >= 0.0, MU * MU * jn + MU_F * t <= 0.0
    f_n = piecewise((0.0, top), (-D_N * jn, bottom), otherwise=middle)
    f_t = piecewise((0.0, top), (-D_T * jt, bottom), otherwise=-MU_F * middle * sign(jt))
    return [-f_n, -f_t]


def _pushed_block(force: float) -> BondGraph:
    """A block on a floor, its height held (Sf:0 on the normal junction), pushed along it."""
    g = BondGraph("pushed block")
    g.add(Sf("held", 0.0), OneJunction("1_n"), Se("F", force), OneJunction("1_t"),
          I("m", MASS), IR("floor", 2, _cone))  # fmt: skip
    g.bond("held", "1_n")
    g.bond("1_n", "floor", name="normal")
    g.bond("F", "1_t")
    g.bond("1_t", "m")
    g.bond("1_t", "floor", name="tangent")
    return g


def _push(force: float, t: np.ndarray):
    eq = derive_equations(_pushed_block(force))
    return eq, simulate(eq, (0.0, float(t[-1])), t_eval=t, rtol=1e-10, atol=1e-13)


def test_below_the_cone_the_block_creeps_as_the_linear_law() -> None:
    # F = mu_f m g / 2 = 2.4525 N. Bottom zone: m dv/dt = F - D_t (dv/dt + B v), so
    # (m + D_t) dv/dt = F - D_t B v: v = F / (D_t B) (1 - exp(-t D_t B / (m + D_t))),
    # v_inf = 2.4525 mm/s, tau = 11/1000 s. |f_t| = F D_t / (m + D_t) at the start and rises
    # to F, below mu_f f_n = mu_f m g: the bottom zone throughout.
    force = 0.5 * MU_F * MASS * GRAVITY
    t = np.linspace(0.0, 0.1, 11)
    _, result = _push(force, t)
    rate = D_T * DAMPING / (MASS + D_T)
    expected = force / (D_T * DAMPING) * (1.0 - np.exp(-rate * t))
    assert np.max(np.abs(result.flow("m") - expected)) < 1e-12
    assert np.allclose(result.effort("normal"), -MASS * GRAVITY, rtol=1e-12)


def test_above_the_cone_the_block_slides_on_it() -> None:
    # F = 2 mu_f m g = 9.81 N. At rest the bottom zone would give |f_t| = F D_t/(m + D_t)
    # = 8.92 N > mu_f m g = 4.905 N: the middle zone from the start, where with s = jar_t =
    # dv/dt + B v > 0 the force is f_n = C (mu_f s + A0) and f_t = -mu_f f_n, so
    # m dv/dt = F - mu_f C A0 - mu_f^2 C (dv/dt + B v), i.e.
    # (m + mu_f^2 C) dv/dt = F - mu_f C A0 - mu_f^2 C B v: from rest
    # v = v_inf (1 - exp(-t/tau)), v_inf = (F - mu_f C A0) / (mu_f^2 C B) = 29.43 mm/s,
    # tau = (m + mu_f^2 C) / (mu_f^2 C B) = 15 ms (C = 8 kg, mu_f^2 C = 2 kg). s grows
    # (ds/dt = dv/dt (B - 1/tau) > 0): it stays in the middle zone. The held height's normal
    # force rises with the slip, f_n = C (mu_f s + A0) > m g, as MuJoCo's projection does.
    force = 2.0 * MU_F * MASS * GRAVITY
    t = np.linspace(0.0, 0.1, 11)
    _, result = _push(force, t)
    k = MU_F * MU_F * C_MID
    v_inf = (force - MU_F * C_MID * A0) / (k * DAMPING)
    tau = (MASS + k) / (k * DAMPING)
    expected = v_inf * (1.0 - np.exp(-t / tau))
    assert v_inf == pytest.approx(0.029430, rel=1e-4)
    assert np.max(np.abs(result.flow("m") - expected)) < 1e-12
    normal, tangent = -result.effort("normal"), -result.effort("tangent")
    assert np.allclose(tangent, -MU_F * normal, rtol=1e-12)
    jar_t = v_inf / tau * np.exp(-t / tau) + DAMPING * expected  # dv/dt + B v
    assert np.allclose(normal, C_MID * (MU_F * jar_t + A0), rtol=1e-9)


def test_on_a_free_normal_row_the_sliding_block_decelerates_by_mu_m_g() -> None:
    # The block's height now moves: 1_n holds I:m and its weight Se:-m g, and the normal row's
    # reference acceleration has a spring, jar_n = a_n + B v_n + K z (z the normal port's
    # displacement, from the rest sink z0 = -m g R_n / K where -D_n jar_n = m g). Pushed by
    # F = 2 mu_f m g it slides on the cone: m a_t = F - mu_f f_n and m a_n = f_n - m g give
    # a_t = (F - mu_f m g)/m - mu_f a_n. The middle zone is linear, so the transient decays
    # (time constant about 30 ms) to the regime a_n = 0: f_n = m g, a_t = (F - mu_f m g)/m
    # = 4.905 m/s^2 exactly, and f_n = C (mu_f (a_t + B v_t) - B v_n - K z) constant needs
    # mu_f B a_t = K v_n: the block rises at v_n = mu_f B a_t / K = 98.1 mm/s (MuJoCo's lift).
    stiffness = 2500.0  # 1/s^2

    def cone(a: tuple[Expr, ...], f: tuple[Expr, ...], q: tuple[Expr, ...]) -> list[Expr]:
        # _cone's law with the spring K z in place of its held row's -A0
        return _cone((a[0] + stiffness * q[0] + A0, a[1]), f, q)

    force = 2.0 * MU_F * MASS * GRAVITY
    g = BondGraph("sliding block")
    g.add(Se("W", -MASS * GRAVITY), OneJunction("1_n"), I("m_n", MASS), Se("F", force),
          OneJunction("1_t"), I("m", MASS), IR("floor", 2, cone, displacements=True))  # fmt: skip
    for tail, head, name in (("W", "1_n", None), ("1_n", "m_n", None), ("1_n", "floor", "normal"),
                             ("F", "1_t", None), ("1_t", "m", None),
                             ("1_t", "floor", "tangent")):  # fmt: skip
        g.bond(tail, head, name)
    t = np.linspace(0.0, 1.0, 11)
    rest = -MASS * GRAVITY * R_N / stiffness
    run = simulate(derive_equations(g), (0.0, 1.0), x0={"q_floor.0": rest}, t_eval=t,
                   rtol=1e-11, atol=1e-14)  # fmt: skip
    sliding = (force - MU_F * MASS * GRAVITY) / MASS
    assert (run.flow("m")[-1] - run.flow("m")[-2]) / 0.1 == pytest.approx(sliding, rel=1e-8)
    assert run.flow("m_n")[-1] == pytest.approx(MU_F * DAMPING * sliding / stiffness, rel=1e-8)
    assert -run.effort("normal")[-1] == pytest.approx(MASS * GRAVITY, rel=1e-8)


def test_a_field_whose_port_flows_nothing_imposes_is_refused() -> None:
    # Se:F -> 1 -> IR: both bonds give the junction an effort, none its flow.
    g = BondGraph("unheld")
    g.add(Se("F", 1.0), OneJunction("1"), IR("floor", 1, lambda a, f, q: [a[0]]))
    g.bond("F", "1")
    g.bond("1", "floor")
    with pytest.raises(CausalityConflictError, match="IR:floor needs derivative causality"):
        derive_equations(g)


def test_a_law_must_give_one_effort_per_port() -> None:
    g = BondGraph("short law")
    g.add(Sf("v", 1.0), OneJunction("1"), IR("floor", 1, lambda a, f, q: [a[0], f[0]]))
    g.bond("v", "1")
    g.bond("1", "floor")
    with pytest.raises(BondGraphError, match="gives 2 efforts for its 1 ports"):
        derive_equations(g)
    with pytest.raises(TypeError, match="positive integer"):
        IR("none", 0, lambda a, f, q: [])


def test_a_field_is_drawn_like_the_other_elements() -> None:
    # Its label IR:floor, its two bonds with their causal strokes at the junctions' ends (the
    # field gives effort), and nothing overlapping.
    graph = _pushed_block(1.0)
    drawing = render(graph)
    shown = {text for text, _ in drawing.boxes}
    assert {"IR:floor", "normal", "tangent"} <= shown
    assert overlaps_in_figure(drawing.figure) == ([], [])
