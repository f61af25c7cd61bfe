"""Time-varying sources that impose the motion of dependent storage: their derivatives are
taken from expressions of t or from inputs that give their own (profiles); only black boxes
are refused."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bgmodel import (
    TIME,
    BondGraph,
    C,
    DerivativeCausalityError,
    I,
    Input,
    OneJunction,
    R,
    Se,
    Sf,
    ZeroJunction,
    derive_equations,
    simulate,
    sin,
)
from ddxval.reference.actuators import command_input
from ddxval.robot_file import Actuator
from ddxval.voltage import Constant, PiecewiseLinear, Ramp, Sine, Step

M, A, W = 2.0, 0.3, 5.0  # kg, m/s, rad/s
CAP, RES = 0.5, 4.0  # F, ohm


def driven_mass(flow: object) -> BondGraph:
    """Sf:v -> 1 -> I:m, and x the integral of v: m is in derivative causality."""
    g = BondGraph("driven mass")
    g.add(Sf("v", flow), OneJunction("1"), I("m", M))
    g.bond("v", "1")
    g.bond("1", "m")
    g.integrate("x", g.detect_flow("w", "1"))
    return g


def test_a_flow_source_of_t_into_a_mass_needs_the_force_m_a_w_cos_wt() -> None:
    # v = a sin(w t): the mass needs e = m dv/dt = m a w cos(w t); x = a (1 - cos(w t)) / w.
    eq = derive_equations(driven_mass(A * sin(W * TIME)))
    assert eq.dependent == ["m"] and not eq.input_rates
    t = np.linspace(0.0, 2.0, 21)
    result = simulate(eq, (0.0, 2.0), t_eval=t, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(result.effort("v"), M * A * W * np.cos(W * t), atol=1e-12)
    np.testing.assert_allclose(result.state("x"), A * (1 - np.cos(W * t)) / W, atol=1e-10)
    np.testing.assert_allclose(result.state("m"), M * A * np.sin(W * t), atol=1e-12)


def test_a_profile_input_gives_its_own_derivative() -> None:
    # The same motion as a voltage-like Sine profile, v(t) = a sin(2 pi f t), f = w / (2 pi).
    profile = Sine(0.0, A, W / (2 * np.pi))
    eq = derive_equations(driven_mass(profile))
    assert eq.input_rates == {"dv/dt": "v"}
    t = np.linspace(0.0, 2.0, 21)
    result = simulate(eq, (0.0, 2.0), t_eval=t, rtol=1e-11, atol=1e-13)
    np.testing.assert_allclose(result.effort("v"), M * A * W * np.cos(W * t), atol=1e-12)
    # given at simulation time instead of as the default: a constant has derivative 0
    eq = derive_equations(driven_mass(Input()))
    result = simulate(eq, (0.0, 1.0), inputs={"v": 1.5}, t_eval=[0.5, 1.0])
    np.testing.assert_allclose(result.effort("v"), 0.0, atol=1e-15)
    np.testing.assert_allclose(result.state("x"), [0.75, 1.5], rtol=1e-9)


def test_an_effort_source_on_a_capacitor_sets_its_charge_c_se_t() -> None:
    # Se:U(t) -> 0 (C, R): C is dependent, q = C U(t); the source's flow is
    # C dU/dt + U / R. U a ramp 0 -> 5 V over [1, 3] s: q = C U, flow = C 2.5 + U / R inside.
    g = BondGraph("rc")
    g.add(Se("U", Ramp(0.0, 5.0, 1.0, 3.0)), ZeroJunction("0"), C("C", CAP), R("R", RES))
    for tail, head in (("U", "0"), ("0", "C"), ("0", "R")):
        g.bond(tail, head)
    g.integrate("delivered", g.detect_flow("i", bond=g.bonds_of("U")[0].name))
    eq = derive_equations(g)
    assert eq.dependent == ["C"]
    t = np.linspace(0.0, 4.0, 41)
    result = simulate(eq, (0.0, 4.0), t_eval=t, breakpoints=(1.0, 3.0), rtol=1e-11,
                      atol=1e-13)  # fmt: skip
    u = np.interp(t, [1.0, 3.0], [0.0, 5.0])
    slope = np.where((t >= 1.0) & (t < 3.0), 2.5, 0.0)
    np.testing.assert_allclose(result.state("C"), CAP * u, atol=1e-12)
    np.testing.assert_allclose(result.flow("U"), CAP * slope + u / RES, atol=1e-12)
    # delivered charge = C U + integral of U/R: U/R integrates to 2.5 (t-1)^2 / 2 / R on the ramp
    ramp = np.clip(t - 1.0, 0.0, 2.0)
    integral = (1.25 * ramp**2 + 5.0 * np.clip(t - 3.0, 0.0, None)) / RES
    np.testing.assert_allclose(result.state("delivered"), CAP * u + integral, atol=1e-9)


def test_a_black_box_input_is_refused_and_the_message_says_so() -> None:
    with pytest.raises(DerivativeCausalityError, match="black-box function of time"):
        derive_equations(driven_mass(lambda t: np.sin(t)))
    eq = derive_equations(driven_mass(Input()))
    with pytest.raises(ValueError, match="black-box function of time"):
        simulate(eq, (0.0, 1.0), inputs={"v": lambda t: np.sin(t)})
    with pytest.raises(ValueError, match=r"impulse at t = 0\.5"):
        simulate(eq, (0.0, 1.0), inputs={"v": Step(0.0, 1.0, 0.5)})


def test_voltage_profiles_give_their_derivatives() -> None:
    t = np.array([0.0, 0.5, 1.0, 1.5, 2.9, 3.0, 4.0])
    np.testing.assert_allclose(Constant(3.0).derivative()(t), 0.0)
    np.testing.assert_allclose(Ramp(1.0, 5.0, 1.0, 3.0).derivative()(t),
                               [0, 0, 2, 2, 2, 0, 0])  # fmt: skip
    sine = Sine(1.0, 2.0, 0.5, 0.3)  # dU/dt = 2 * pi cos(pi t + 0.3)
    np.testing.assert_allclose(sine.derivative()(t), 2 * np.pi * np.cos(np.pi * t + 0.3),
                               atol=1e-12)  # fmt: skip
    assert Step(2.0, 2.0, 1.0).derivative()(1.0) == 0.0


PROFILES = (Constant(2.5), Step(-1.0, 3.0, 1.25), Ramp(0.5, 4.0, 0.75, 2.0),
            PiecewiseLinear((0.0, 1.0, 2.5), (0.0, 3.0, -1.0)),
            Sine(1.0, 2.0, 0.7, 0.3))  # fmt: skip


@given(st.floats(-1.0, 4.0))
def test_a_profile_at_one_time_gives_what_it_gives_on_an_array_of_that_time(t: float) -> None:
    # A solver asks one time at a time, answered on floats; the array form answers a grid.
    # Both must be one function: the same value (the table's own interpolation formula, so
    # equal to the bit; the sine through math.sin beside np.sin, to a few ulps).
    for profile in PROFILES:
        one, grid = profile(t), profile(np.array([t, t]))
        assert isinstance(one, float)
        assert one == pytest.approx(float(grid[0]), rel=1e-15, abs=1e-15)
        if not isinstance(profile, Sine):
            assert one == float(grid[1])


@given(st.floats(-1.0, 4.0))
def test_a_commands_clamps_are_the_same_at_one_time_and_on_an_array(t: float) -> None:
    # A torque motor's command: the profile clamped to ctrlrange (+-0.5), then gain x u to
    # forcerange (+-0.8 N m at gain 2: u within +-0.4), in the wheel's sense (-1 here).
    motor = Actuator(kind="motor", gear=20.0, gain=2.0, control_range=(-0.5, 0.5),
                     force_range=(-0.8, 0.8))  # fmt: skip
    profile = PiecewiseLinear((0.0, 1.0, 3.0), (0.0, 0.3, -0.9))
    command = command_input(profile, motor, -1)
    expected = -float(np.clip(np.clip(profile(np.array(t)), -0.5, 0.5), -0.4, 0.4))
    assert command(t) == pytest.approx(expected, rel=1e-15, abs=1e-15)
    assert float(command(np.array([t]))[0]) == pytest.approx(expected, rel=1e-15, abs=1e-15)
