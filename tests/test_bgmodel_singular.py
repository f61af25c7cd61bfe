"""A singular choice of independent storage never gives a quietly wrong answer: the point-mass
pendulum with x and y inertias behind modulated transformers."""

from __future__ import annotations

import importlib

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.special import ellipk

from bgmodel import (
    MTF,
    BondGraph,
    I,
    OneJunction,
    Se,
    SingularReductionError,
    cos,
    derive_equations,
    simulate,
    sin,
)

M, L, G = 1.0, 1.0, 9.81


def pendulum(theta0: float, x_first: bool = False) -> BondGraph:
    """Rod angle theta from the downward vertical; the bob at x = l sin(theta),
    y = -l cos(theta), so v_x = l cos(theta) w and v_y = l sin(theta) w: 1_w -> MTF -> 1_x
    (I:m_x) and 1_w -> MTF -> 1_y (I:m_y, gravity -m g). m_y is inserted first (by default:
    it keeps the state), or m_x."""
    g = BondGraph("pendulum")
    g.add(OneJunction("1_w"))
    inertias = [(OneJunction("1_y"), I("m_y", M)), (OneJunction("1_x"), I("m_x", M))]
    for junction, inertia in inertias[::-1] if x_first else inertias:
        g.add(junction, inertia)
    theta = g.integrate("theta", g.detect_flow("w", "1_w"), initial=theta0)
    g.add(MTF("MTF_y", L * sin(theta)), MTF("MTF_x", L * cos(theta)), Se("gravity", -M * G))
    for tail, head in (("1_w", "MTF_y"), ("MTF_y", "1_y"), ("1_y", "m_y"), ("gravity", "1_y"),
                       ("1_w", "MTF_x"), ("MTF_x", "1_x"), ("1_x", "m_x")):  # fmt: skip
        g.bond(tail, head)
    return g


def exact_pendulum(theta0: float, t: np.ndarray) -> np.ndarray:
    """theta'' = -(g/l) sin(theta) from rest, solved to 1e-13."""
    sol = solve_ivp(lambda _, s: [s[1], -G / L * np.sin(s[0])], (0, t[-1]), [theta0, 0.0],
                    t_eval=t, method="DOP853", rtol=1e-13, atol=1e-13)  # fmt: skip
    return sol.y[0]


def test_the_default_state_divides_by_sin_theta_and_stops_where_it_vanishes() -> None:
    # m_y keeps the state: w = p_y / (m l sin(theta)), singular at theta = 0, which the bob
    # first reaches a quarter period after release from rest: sqrt(l/g) K(sin^2(theta0/2)).
    eq = derive_equations(pendulum(1.0))
    assert [s.element for s in eq.states] == ["m_y", "theta"] and eq.dependent == ["m_x"]
    with pytest.raises(SingularReductionError) as info:
        simulate(eq, (0.0, 2.0), rtol=1e-10, atol=1e-12, switch_storage=False)
    quarter = np.sqrt(L / G) * ellipk(np.sin(0.5) ** 2)
    assert info.value.time_s == pytest.approx(quarter, abs=1e-6)
    assert "MTF_y" in info.value.elements
    assert "sin(theta)" in info.value.denominator
    assert "keep_states=['m_x']" in str(info.value)


def test_choosing_the_other_inertia_gives_the_exact_pendulum() -> None:
    # m_x keeps the state: w = p_x / (m l cos(theta)), regular for |theta| < pi/2.
    eq = derive_equations(pendulum(1.0), keep_states=["m_x"])
    assert [s.element for s in eq.states] == ["m_x", "theta"]
    t = np.linspace(0.0, 2.0, 41)
    result = simulate(eq, (0.0, 2.0), t_eval=t, method="DOP853", rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(result.state("theta"), exact_pendulum(1.0, t), atol=1e-8)
    # energy m l^2 w^2 / 2 - m g l cos(theta) stays -m g l cos(theta0)
    w, theta = result.signal("w"), result.state("theta")
    energy = 0.5 * M * L**2 * w**2 - M * G * L * np.cos(theta)
    np.testing.assert_allclose(energy, -M * G * L * np.cos(1.0), atol=1e-8)
    # the dependent inertia's momentum: p_y = m l sin(theta) w
    np.testing.assert_allclose(result.state("m_y"), M * L * np.sin(theta) * w, atol=1e-10)


@pytest.mark.parametrize("recorded", [None, 4])
def test_the_default_state_is_solved_twice_only_where_it_nears_the_singular_point(
    monkeypatch: pytest.MonkeyPatch, recorded: int | None
) -> None:
    # The watch is checked on the steps' ends after the solve (or every 4 of them as they
    # come): a run that stays clear of the floor is solved once, one that passes it is solved
    # again to stop where it passes it. m_y keeps the state (w = p_y / (m l sin(theta))): from
    # 1 rad the bob first reaches theta = 0 a quarter period after release,
    # sqrt(l/g) K(sin^2(1/2)) = 0.5349 s.
    engine = importlib.import_module("bgmodel.simulate")  # the package's simulate is a function
    if recorded is not None:
        monkeypatch.setattr(engine, "RECORDED_STEPS", recorded)

    solves: list[object] = []

    def counted(*args: object, **kwargs: object) -> object:
        solves.append(solve_ivp(*args, **kwargs))
        return solves[-1]

    monkeypatch.setattr(engine, "solve_ivp", counted)
    eq = derive_equations(pendulum(1.0))
    clear = simulate(eq, (0.0, 0.5), t_eval=np.linspace(0.0, 0.5, 11), rtol=1e-10,
                     atol=1e-12, switch_storage=False)  # fmt: skip
    assert clear.success and len(solves) == 1
    np.testing.assert_allclose(clear.state("theta"), exact_pendulum(1.0, clear.t), atol=1e-7)
    solves.clear()
    with pytest.raises(SingularReductionError) as info:
        simulate(eq, (0.0, 0.6), rtol=1e-10, atol=1e-12, switch_storage=False)
    assert len(solves) == 2
    quarter = np.sqrt(L / G) * ellipk(np.sin(0.5) ** 2)
    assert info.value.time_s == pytest.approx(quarter, abs=1e-6)
    # checked as they come, the steps past the floor end the first solve within 4 steps
    assert (solves[0].t[-1] < 0.55) == (recorded is not None)  # type: ignore[attr-defined]


def test_the_watch_checked_after_the_solve_leaves_its_steps_as_the_stepwise_watch(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The same run watched at each step (the event solve_ivp evaluates as it goes, as a batch
    # is watched) and with its steps' ends recorded by the solver and checked in batches: an
    # event that does not fire moves no step, nor does recording one, so the two trajectories
    # are the same to the bit. m_x keeps the state (cos(theta) is watched).
    engine = importlib.import_module("bgmodel.simulate")  # the package's simulate is a function

    eq = derive_equations(pendulum(1.0), keep_states=["m_x"])
    t = np.linspace(0.0, 2.0, 41)
    after = simulate(eq, (0.0, 2.0), t_eval=t, rtol=1e-10, atol=1e-12)
    watch = engine._watch_denominators

    def stepwise(*args: object) -> object:
        found = watch(*args)  # type: ignore[arg-type]
        assert found is not None  # cos(theta) varies along the run
        found.scalar = None  # the event on each step, as a batch has it
        return found

    monkeypatch.setattr(engine, "_watch_denominators", stepwise)
    along = simulate(eq, (0.0, 2.0), t_eval=t, rtol=1e-10, atol=1e-12)
    np.testing.assert_array_equal(after.y, along.y)
    assert after.nfev == along.nfev


def test_a_start_on_the_singular_point_is_refused_at_once() -> None:
    with pytest.raises(SingularReductionError) as info:
        simulate(derive_equations(pendulum(0.0)), (0.0, 1.0), switch_storage=False)
    assert info.value.time_s == 0.0


@pytest.mark.parametrize("x_first", [False, True])
def test_the_pendulum_swings_through_pi_over_2_switching_storage(x_first: bool) -> None:
    # Released from rest at 2 rad (beyond pi/2), the bob passes theta = 0 (sin = 0: m_y's
    # choice is singular) and theta = +-pi/2 (cos = 0: m_x's) twice per period, period
    # 4 sqrt(l/g) K(sin^2(1)) = 2.71 s; over three periods the engine switches which inertia
    # keeps the state and follows theta'' = -(g/l) sin(theta) to 1e-8 of the amplitude.
    theta0 = 2.0
    period = 4 * np.sqrt(L / G) * ellipk(np.sin(theta0 / 2) ** 2)
    t = np.linspace(0.0, 3 * period, 301)
    eq = derive_equations(pendulum(theta0, x_first))
    assert eq.states[0].element == ("m_x" if x_first else "m_y")
    result = simulate(eq, (0.0, t[-1]), t_eval=t, method="DOP853", rtol=1e-12, atol=1e-12)
    assert result.success and len(result.switched) >= 6
    theta = result.state("theta")
    assert np.max(np.abs(theta)) > np.pi / 2 + 0.3
    np.testing.assert_allclose(theta, exact_pendulum(theta0, t), rtol=0, atol=1e-8 * theta0)
    # energy m l^2 w^2 / 2 - m g l cos(theta) stays -m g l cos(theta0), through every switch
    w = result.signal("w")
    energy = 0.5 * M * L**2 * w**2 - M * G * L * np.cos(theta)
    np.testing.assert_allclose(energy, -M * G * L * np.cos(theta0), rtol=0, atol=1e-8 * M * G * L)
    # both momenta, each read from whichever choice was solving: p = m v of the bob
    np.testing.assert_allclose(result.state("m_x"), M * L * np.cos(theta) * w, atol=1e-8)
    np.testing.assert_allclose(result.state("m_y"), M * L * np.sin(theta) * w, atol=1e-8)


def test_switching_on_the_solvers_own_steps_keeps_time_increasing() -> None:
    # Without t_eval the output is the solver's steps: each switch time appears once, and the
    # states there agree with the exact pendulum.
    eq = derive_equations(pendulum(2.0))
    result = simulate(eq, (0.0, 3.0), method="DOP853", rtol=1e-12, atol=1e-12)
    assert result.switched and np.all(np.diff(result.t) > 0)
    np.testing.assert_allclose(result.state("theta"), exact_pendulum(2.0, result.t), atol=2e-8)


def test_the_switchers_float_healths_give_nan_where_their_arithmetic_fails() -> None:
    # The healths run on Python floats (the scalar flavour), where 1 / 0 raises instead of
    # giving inf as numpy's ignored errors did: the margin then reads NaN, as it did before.
    from bgmodel.codegen import compile_function
    from bgmodel.expr import symbol
    from bgmodel.switching import float_healths

    x = symbol("x", "state")
    healths = compile_function("health", [1 / x, x], ["x"], [], [], "scalar")
    assert float_healths(healths, 0.0, [2.0], [], []) == (0.5, 2.0)
    own, other = float_healths(healths, 0.0, [0.0], [], [])
    assert np.isnan(own) and np.isnan(other)
