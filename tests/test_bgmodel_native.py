"""Machine code for the scalar right-hand side (``bgmodel.native``): the scalar flavour's values
bit for bit (numpy's where the scalar flavour raises and its caller falls back to it), Python
kept for what only Python can evaluate, and solves that give the same answer either way."""

from __future__ import annotations

import importlib
import math
import struct
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bgmodel import (
    BondGraph,
    DomainError,
    I,
    OneJunction,
    R,
    Se,
    compile_model,
    derive_equations,
    simulate,
)
from bgmodel.codegen import compile_function
from bgmodel.expr import (
    TIME,
    Expr,
    absolute,
    cos,
    exp,
    log,
    maximum,
    minimum,
    piecewise,
    sign,
    sin,
    sqrt,
    symbol,
    tanh,
    user_function,
)
from bgmodel.native import native_function
from bgmodel.simulate import Model

X, Y = symbol("x", "state"), symbol("y", "state")
P = symbol("p", "param")
U = symbol("u", "input")
simulate_module = importlib.import_module("bgmodel.simulate")  # the package's name is the function


def _expressions() -> list[Expr]:
    """Every construct the generated code has: arithmetic, negation, integer powers of either
    parity and sign, real powers, each built-in function, min/max, piecewise on each relation,
    time, a parameter-only part (prepared once) and an input."""
    return [
        X + Y, X - Y, X * Y * P, X / Y, -X + U, (X - Y) / (P * X + 1.0),
        X**2, X**3, Y**-1, Y**-3, X**-2, X**0.5, absolute(Y) ** 1.5, Y**-0.5,
        sin(X), cos(Y), tanh(X * Y), exp(X), log(Y), sqrt(X), sign(Y), absolute(X),
        maximum(X, Y), minimum(X, Y), maximum(X, 0.0),
        piecewise((X, Y < 0.0), otherwise=Y), piecewise((X * Y, X >= Y), otherwise=U),
        piecewise((1.0, X > 1.0), (2.0, X <= -1.0), otherwise=X),
        TIME * X + P**2 * Y, exp(P) * sin(TIME * U),
    ]  # fmt: skip


def _bits(value: float) -> int | str:
    """A float's identity: its IEEE bits (so 0.0 and -0.0 differ), any NaN as one."""
    return "nan" if math.isnan(value) else struct.unpack("<Q", struct.pack("<d", value))[0]


def _expected(outputs: list[Expr], x: list[float], p: float, u: float,
              t: float) -> tuple[list[float], bool]:  # fmt: skip
    """What an unbatched solve computes in Python: the scalar flavour's values, or where its
    arithmetic raises (x/0, an overflowing power), the numpy flavour's (``simulate``'s fallback);
    and whether the fallback was taken."""
    names = (["x", "y"], ["p"], ["u"])
    scalar = compile_function("f", outputs, *names, flavour="scalar")
    try:
        return [float(v) for v in scalar(t, x, [p], [u])], False
    except (ArithmeticError, ValueError):
        vector = compile_function("f", outputs, *names, flavour="numpy")
        with np.errstate(all="ignore"):
            return [float(v) for v in vector(t, np.array(x), [p], [u])], True


SPECIAL = st.sampled_from([0.0, -0.0, 1.0, -1.0, 2.0, -2.5, 1e-300, -1e-300, 1e300, -1e300])
FLOATS = st.one_of(SPECIAL, st.floats(-50.0, 50.0, allow_nan=False))


@settings(max_examples=300, deadline=None)
@given(x=FLOATS, y=FLOATS, p=FLOATS, u=FLOATS, t=st.floats(0.0, 10.0))
def test_machine_code_gives_the_scalar_flavours_values_bit_for_bit(
    x: float, y: float, p: float, u: float, t: float
) -> None:
    outputs = _expressions()
    scalar = compile_function("f", outputs, ["x", "y"], ["p"], ["u"], flavour="scalar")
    native = native_function(scalar)
    assert native is not None
    assert (native.n_outputs, native.n_states, native.n_inputs) == (len(outputs), 2, 1)
    try:
        prepared = scalar.prepare([p])
    except ArithmeticError:  # a parameter-only part that divides by zero: no solve gets here
        return
    values, total = native.bind(prepared)(t, np.array([x, y]), [u])
    expected, fell_back = _expected(outputs, [x, y], p, u, t)
    if fell_back:  # IEEE arithmetic, as numpy's (its own max of 0 and -0, its own roundings)
        np.testing.assert_allclose(values, expected, rtol=1e-14, atol=0.0)
    else:
        assert [_bits(float(v)) for v in values] == [_bits(v) for v in expected]
    # the total is the outputs' sum, finite exactly where every output is
    assert math.isfinite(total) == bool(np.all(np.isfinite(values)))


def test_bind_reads_only_the_states_and_copies_its_outputs() -> None:
    # An energy-augmented solve hands the right-hand side its quadratures after the states:
    # they are not read. Each call returns a new array (a solver keeps earlier ones).
    scalar = compile_function("f", [X * Y, X + U], ["x", "y"], [], ["u"], flavour="scalar")
    native = native_function(scalar)
    assert native is not None
    evaluate = native.bind(scalar.prepare([]))
    first, _ = evaluate(0.0, np.array([2.0, 3.0, 99.0, 99.0]), [1.0])
    second, total = evaluate(0.0, np.array([4.0, 5.0]), [0.5])
    assert first.tolist() == [6.0, 3.0]  # 2 * 3 and 2 + 1, untouched by the second call
    assert second.tolist() == [20.0, 4.5] and total == 24.5


def test_a_users_function_stays_in_python() -> None:
    # The machine code knows only the built-in functions; a user's own one (here a clipped
    # line) is Python, so the right-hand side is not translated and Python evaluates it.
    clipped = user_function("clipped_line_for_native", lambda v: np.clip(v, -1.0, 1.0),
                            scalar=lambda v: min(max(v, -1.0), 1.0))  # fmt: skip
    scalar = compile_function("f", [clipped(X) + Y], ["x", "y"], [], [], flavour="scalar")
    assert native_function(scalar) is None


def _long_model() -> Model:
    """Twenty coupled nonlinear states, their right-hand side longer than NATIVE_MIN_LINES:
    dx_i/dt = -x_i + 0.3 tanh(x_{i+1} - x_{i-1}) + 0.1 sin(t) x_{i+2} ** 2 / (1 + x_i ** 2)."""
    g = BondGraph("ring")
    n = 20
    states = [symbol(f"x{i}", "state") for i in range(n)]
    for i, x in enumerate(states):
        ahead, behind, far = states[(i + 1) % n], states[i - 1], states[(i + 2) % n]
        rate = -x + 0.3 * tanh(ahead - behind) + 0.1 * sin(TIME) * far**2 / (1.0 + x**2)
        rate = rate + 0.05 * cos(ahead * behind) * exp(-(far**2))
        g.integrate(f"x{i}", rate, initial=0.1 * (i + 1))
    return compile_model(derive_equations(g))


def test_a_long_right_hand_side_solves_the_same_in_machine_code_and_python(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    model = _long_model()
    assert model.right_hand_side(False, "scalar").evaluate_lines >= simulate_module.NATIVE_MIN_LINES
    assert model.native_right_hand_side(False) is not None
    native = simulate(model, (0.0, 5.0), method="LSODA", rtol=1e-10, atol=1e-12)
    monkeypatch.setenv("BGMODEL_NATIVE", "0")
    assert model.native_right_hand_side(False) is None
    python = simulate(model, (0.0, 5.0), method="LSODA", rtol=1e-10, atol=1e-12)
    # the same derivatives bit for bit: the solver takes the same steps to the same states
    assert native.nfev == python.nfev
    np.testing.assert_array_equal(native.t, python.t)
    np.testing.assert_array_equal(native.y, python.y)


def test_a_short_right_hand_side_stays_in_python() -> None:
    # dx/dt = -x: one generated line, cheaper in Python than a call into machine code
    g = BondGraph("decay")
    g.integrate("x", -symbol("x", "state"), initial=1.0)
    model = compile_model(derive_equations(g))
    assert model.native_right_hand_side(False) is None


def test_a_law_leaving_its_domain_is_named_from_machine_code_too(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # dx/dt = -1 from x = 1, and a second state reading sqrt(x): x reaches 0 at t = 1 and the
    # square root's argument turns negative after it, so the run must stop there with the
    # DomainError naming sqrt, as it does in Python.
    monkeypatch.setattr(simulate_module, "NATIVE_MIN_LINES", 0)
    g = BondGraph("sqrt")
    x = symbol("x", "state")
    g.integrate("x", -1.0 + 0.0 * x, initial=1.0)
    g.integrate("z", sqrt(x), initial=0.0)
    model = compile_model(derive_equations(g))
    assert model.native_right_hand_side(False) is not None
    with pytest.raises(DomainError, match="sqrt") as info:
        simulate(model, (0.0, 2.0), rtol=1e-8, atol=1e-10)
    assert info.value.time_s == pytest.approx(1.0, abs=1e-2)


def test_an_unbatched_solve_never_compiles_the_numpy_right_hand_side(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The numpy flavour is the floats' fallback only; with the energy quadratures (the
    # source's and the resistor's energies, after the current in the solver's vector) the
    # floats must still take every call.
    g = BondGraph("rl")
    g.add(Se("U", 1.0), OneJunction("1"), I("L", 0.1), R("R", 2.0))
    for a, b in (("U", "1"), ("1", "L"), ("1", "R")):
        g.bond(a, b)
    model = compile_model(derive_equations(g))
    asked: list[str] = []
    original = model.right_hand_side

    def spy(energy: bool, flavour: str) -> object:
        asked.append(flavour)
        return original(energy, flavour)  # type: ignore[arg-type]

    monkeypatch.setattr(model, "right_hand_side", spy)
    for energy in (False, True):
        result = simulate(model, (0.0, 1.0), energy=energy)
        assert result.success
    assert asked and set(asked) == {"scalar"}


def test_without_llvmlite_everything_stays_in_python(monkeypatch: pytest.MonkeyPatch) -> None:
    # A machine where llvmlite cannot be imported: no machine code, the same solve in Python.
    native_module = importlib.import_module("bgmodel.native")
    monkeypatch.setitem(sys.modules, "llvmlite.binding", None)  # its import raises ImportError
    native_module._llvm.cache_clear()
    try:
        model = _long_model()
        assert model.native_right_hand_side(False) is None
        assert simulate(model, (0.0, 1.0)).success
    finally:
        native_module._llvm.cache_clear()  # found again by the next caller


def test_threads_compile_and_free_machine_code_side_by_side() -> None:
    # A run's simulators solve on threads of one process (llvmlite serialises its own calls
    # into LLVM; each binding has its own buffers): four threads each compile, call and drop
    # twenty functions (x + k y, k their own), every value exact, none another's.
    def work(k: int) -> list[float]:
        got = []
        for i in range(20):
            scalar = compile_function("f", [X + (k * 100 + i) * Y], ["x", "y"], [], [],
                                      flavour="scalar")  # fmt: skip
            native = native_function(scalar)
            assert native is not None
            got.append(float(native.bind(())(0.0, np.array([1.0, 1.0]), [])[0][0]))
            del native
        return got

    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(work, range(4)))
    assert results == [[1.0 + k * 100 + i for i in range(20)] for k in range(4)]
