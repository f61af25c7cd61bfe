"""Wheel-ground contact of the twin: soft normal sink, rolling radius, Coulomb limit, loads."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from ddxval import paper_scenario
from ddxval.mjcf import simulate
from ddxval.mjcf.options import MujocoOptions


def _impedance(sink_m: float, solimp: tuple[float, float, float, float, float]) -> float:
    """MuJoCo's d(r) (Modeling chapter, solimp): a two-piece power sigmoid from d0 to dw."""
    d0, dw, width, mid, power = solimp
    x = min(sink_m / width, 1.0)
    if x <= mid:
        y = x**power / mid ** (power - 1)
    else:
        y = 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1)
    return d0 + y * (dw - d0)


def _resting_sink_m(
    solref: tuple[float, float], solimp: tuple[float, ...], load_N: float = 24.525
) -> float:
    """Sink s of a resting wheel contact point carrying load_N, by MuJoCo's soft-contact law.

    At rest the constraint acceleration is 0, so the force relation R f = a_ref - a gives
    f = a_ref / R with a_ref = k s, k = d(s) / (dw^2 tc^2 zeta^2), R = (1 - d) / d * A, where A
    is MuJoCo's approximate inverse inertia at the contact: the wheel body's translational
    inverse weight, the mean over x, y, z of 1/m (+ l^2/Iz along x, the yaw lever arm):
    A = 1/5 + 0.15^2 / (3 * 1.5) = 0.205 kg^-1. With f = N (m g / 2 = 24.525 N for a sphere):
    s d(s)^2 / (dw^2 tc^2 zeta^2) = N A (1 - d(s)).
    """
    tc, zeta = solref
    dw = solimp[1]
    n_times_a = load_N * (1.0 / 5.0 + 0.15**2 / (3.0 * 1.5))

    def balance(s: float) -> float:
        d = _impedance(s, solimp)  # type: ignore[arg-type]
        return s * d * d / (dw * dw * tc * tc * zeta * zeta) - n_times_a * (1.0 - d)

    return brentq(balance, 1e-9, solimp[2], xtol=1e-15)


@pytest.mark.parametrize("solref", [(0.02, 1.0), (0.01, 1.0)])
def test_soft_contact_sink_matches_mujocos_law_and_shortens_the_rolling_radius(
    solref: tuple[float, float],
) -> None:
    options = MujocoOptions(solref=solref)
    expected = _resting_sink_m(solref, options.solimp)
    assert 1e-5 < expected < 1e-3  # a fraction of a millimetre: 0.21 mm at the default solref
    rest = simulate(
        paper_scenario("rest", 0.0, 0.0, duration_s=0.1).with_options("mujoco", options)
    )
    np.testing.assert_allclose(rest.extras["sink1_m"], expected, rtol=1e-6)
    np.testing.assert_allclose(rest.extras["sink2_m"], expected, rtol=1e-6)
    np.testing.assert_allclose(rest.extras["z_m"], -expected, rtol=1e-6)

    # Driving straight at steady state the wheel rolls without slip about the contact point,
    # which MuJoCo puts half-way through the penetration: v = w (r - s/2), not w r. Nominal
    # slip r w - v is then w s / 2 > 0 although nothing slides.
    drive = simulate(
        paper_scenario("drive", 10.0, 10.0, duration_s=12.0).with_options("mujoco", options)
    )
    rolling = 0.05 - expected / 2.0
    assert drive.v[-1] / drive.w1[-1] == pytest.approx(rolling, rel=2e-5)
    assert drive.extras["rolling_radius1_m"][-1] == pytest.approx(rolling, rel=2e-5)
    assert drive.slip1[-1] == pytest.approx(drive.w1[-1] * expected / 2.0, rel=0.02)


def test_icy_spin_in_place_is_friction_limited() -> None:
    # -10 V / +10 V at mu = 0.05: the wheels want a yaw rate r w / l = 5.6 rad/s but the ground
    # can give each wheel at most mu N = 0.05 * 24.525 = 1.226 N. While both skid, the yaw
    # torque is 2 mu (m g / 2) l, so theta_ddot = mu m g l / Iz = 0.05*5*9.81*0.15/1.5 = 0.245
    # rad/s^2, and the centre of mass stays put by symmetry.
    trajectory = simulate(paper_scenario("spin", -10.0, 10.0, mu=0.05, duration_s=3.0))
    theta_ddot = 0.05 * 5.0 * 9.81 * 0.15 / 1.5
    assert trajectory.theta_dot[-1] == pytest.approx(theta_ddot * 3.0, rel=0.02)
    assert np.max(np.hypot(trajectory.x, trajectory.y)) < 1e-9
    skidding = (trajectory.t > 0.2) & (trajectory.N2 > 1.0)
    np.testing.assert_allclose(trajectory.F2[skidding], 0.05 * trajectory.N2[skidding], rtol=1e-6)
    np.testing.assert_allclose(trajectory.F1, -trajectory.F2, atol=1e-9)
    assert np.all(trajectory.slip2[trajectory.t > 0.2] > 0.0)  # r w2 ahead of the ground


def test_one_caster_free_variant_carries_its_share_by_moments() -> None:
    # Free variant, one caster at x = 0.2 m, centre of mass at x = 0.1 m (ddxval.mjcf.build):
    # moments about the axle give the caster m g * 0.1 / 0.2 = m g / 2, each wheel
    # m g / 4 = 12.2625 N.
    options = MujocoOptions(variant="free", casters=1)
    rest = simulate(
        paper_scenario("rest", 0.0, 0.0, duration_s=0.1).with_options("mujoco", options)
    )
    np.testing.assert_allclose(rest.N1, 5.0 * 9.81 / 4.0, rtol=1e-3)
    np.testing.assert_allclose(rest.N2, 5.0 * 9.81 / 4.0, rtol=1e-3)


def test_cylinder_wheel_is_a_line_contact_with_scrub() -> None:
    # A cylinder on its side touches the floor at its two rims: each point carries half the
    # wheel's load, m g / 4 = 12.2625 N, so it sinks by the same law at half the load.
    options = MujocoOptions(wheel_geometry="cylinder")
    rest = simulate(
        paper_scenario("rest", 0.0, 0.0, duration_s=0.1).with_options("mujoco", options)
    )
    expected = _resting_sink_m(options.solref, options.solimp, load_N=5.0 * 9.81 / 4.0)
    np.testing.assert_allclose(rest.extras["sink1_m"], expected, rtol=1e-6)
    np.testing.assert_allclose(rest.N1, 24.525, rtol=1e-6)  # the wheel's total is still m g / 2
    # Turning, the rims 0.02 m apart slide forward and back against each other by 0.02 m x
    # omega: their friction resists the yaw (scrub torque), so the cylinder robot turns more
    # slowly than the point-contact one.
    turn = paper_scenario("turn", 10.0, 15.0, duration_s=5.0)
    sphere = simulate(turn)
    cylinder = simulate(turn.with_options("mujoco", options))
    assert cylinder.theta_dot[-1] < 0.97 * sphere.theta_dot[-1]
