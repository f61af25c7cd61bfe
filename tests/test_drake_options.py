"""The Drake twin's options and voltage input, without running a simulation."""

from __future__ import annotations

import sys

import numpy as np
import pytest

if sys.version_info < (3, 12):
    pytest.skip("Drake needs Python >= 3.12 (no 3.11 wheel)", allow_module_level=True)
pytest.importorskip("pydrake", reason="pydrake is not installed: pip install -e '.[drake]'")

from ddxval.errors import ParameterError
from ddxval.scenario import Scenario
from ddxval.voltage import Constant, Ramp, Step
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import voltage_trajectory
from ddxval_drake.simulator import RICHARDSON_WEIGHTS


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("time_step_s", 0.0),
        ("time_step_s", 0.02),
        ("contact_approximation", "tamsi"),
        ("point_contact_stiffness_N_m", -1.0),
        ("hunt_crossley_dissipation_s_m", -0.5),
        ("stiction_tolerance_m_s", float("nan")),
    ],
)
def test_bad_options_are_refused_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ParameterError, match=f"drake options: {field} = "):
        DrakeOptions(**{field: value})


def test_voltages_are_held_from_half_a_step_before_each_update() -> None:
    # Update j at t = j dt must see U(j dt); segments switch at (j - 1/2) dt, so clock
    # rounding of either sign keeps the right value.
    dt = 0.001
    scenario = Scenario(
        "ramp", 0.1, Ramp(0.0, 10.0, 0.02, 0.07), Step(1.0, -3.0, 0.05), sample_period_s=0.01
    )
    held = voltage_trajectory(scenario, dt, 100)
    for j in range(101):
        expected = [scenario.left_voltage(j * dt), scenario.right_voltage(j * dt)]
        for jitter in (-0.4 * dt, 0.0, 0.4 * dt):
            np.testing.assert_allclose(held.value(j * dt + jitter).ravel(), expected, atol=1e-12)


def test_a_constant_voltage_is_one_segment() -> None:
    scenario = Scenario("flat", 20.0, Constant(10.0), Constant(-2.0))
    assert voltage_trajectory(scenario, 0.001, 20000).get_number_of_segments() == 1


def test_richardson_weights_cancel_dt_and_dt_squared() -> None:
    # y(h) = y0 + C h + D h^2 at h = dt, dt/2, dt/4: the weights sum to 1, cancel h and h^2.
    w = np.array(RICHARDSON_WEIGHTS)
    h = np.array([1.0, 0.5, 0.25])
    assert w.sum() == pytest.approx(1.0)
    assert w @ h == pytest.approx(0.0, abs=1e-15)
    assert w @ h**2 == pytest.approx(0.0, abs=1e-15)


def test_the_extrapolation_recovers_an_exact_c_h_plus_d_h_squared_error() -> None:
    # Synthetic runs y(h) = y0 + C h + D h^2: the estimate is y0, and its uncertainty the
    # order-2 term left by the order-1 extrapolation of the two finer runs,
    # |y0 - (2 y(1/4) - y(1/2))| = |D| (1/4 - 2/16) = |D| / 8.
    from ddxval.trajectory import Trajectory
    from ddxval_drake.simulator import extrapolate

    t = np.linspace(0.0, 1.0, 11)
    y0, c, d = np.array([1.0, -2.0]), np.array([0.3, 0.1]), np.array([0.08, -0.04])

    def run(h: float) -> Trajectory:
        x, y = y0 + c * h + d * h * h
        zero = np.zeros_like(t)
        series = {n: zero for n in ("theta", "v", "theta_dot", "w1", "w2", "i1", "i2")}
        series |= {n: zero for n in ("F1", "F2", "slip1", "slip2", "N1", "N2")}
        return Trajectory("drake", "synthetic", t, x + zero, y + zero, **series)

    converged, uncertainty = extrapolate(run(1.0), run(0.5), run(0.25))
    np.testing.assert_allclose(converged.final_position_m, y0, atol=1e-12)
    assert uncertainty == pytest.approx(np.hypot(0.08, 0.04) / 8.0, rel=1e-12)
