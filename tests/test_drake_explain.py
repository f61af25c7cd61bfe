"""The Drake twin's own error budget in the suite (``ddxval_drake.explain``), against hand
derivations and Drake's own runs.

Skipped where pydrake is not importable. Paper parameters: L = 0.05 H, R = 0.5 ohm,
k = 0.1 N m/A, J = 0.2 kg m^2, B = 0.1 N m s/rad, r = 0.05 m, m = 5 kg, l = 0.15 m,
Iz = 1.5 kg m^2, mu = 0.6, N = m g / 2 = 24.525 N per wheel; Drake's defaults k_c = 5e5 N/m,
v_s = 1e-4 m/s, dt = 1 ms; the reference's coulomb law at v_ref = 0.01 m/s.
"""

from __future__ import annotations

import math
import sys

import pytest

if sys.version_info < (3, 12):
    pytest.skip("Drake needs Python >= 3.12 (no 3.11 wheel)", allow_module_level=True)
pytest.importorskip("pydrake", reason="pydrake is not installed: pip install -e '.[drake]'")

from ddxval.explanation import MAX_UNCERTAINTY_M, Explanation
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.scenario import Scenario, paper_scenario
from ddxval.simulator import Convergence
from ddxval.voltage import Step
from ddxval_drake.explain import explains
from ddxval_drake.simulator import SIMULATOR as DRAKE

COULOMB = ReferenceOptions(contact_law="coulomb")
R, K, L, B, J, M, r = 0.5, 0.1, 0.05, 0.1, 0.2, 5.0, 0.05
MU_N = 0.6 * 24.525  # each wheel's friction limit, N
C_REF, C_DRAKE = MU_N / 0.01, MU_N / 1.0e-4  # the creep slopes at zero slip, N s/m
EPS = 24.525 / 5.0e5 / (2.0 * r)  # the rolling radius' relative shortfall sink / (2 r)


def explained(scenario: Scenario) -> Explanation:
    """Drake's explanation of ``scenario`` from its own runs and the reference's, as the suite
    makes it (``Simulator.explain`` after both ``convergence``)."""
    run = DRAKE.simulate(scenario)
    (estimate,) = DRAKE.convergence([scenario], [run])
    reference = REFERENCE.simulate(scenario)
    (reference_estimate,) = REFERENCE.convergence([scenario], [reference])
    assert isinstance(estimate, Convergence) and isinstance(reference_estimate, Convergence)
    explanation = DRAKE.explain(scenario, run, estimate, reference, reference_estimate)
    assert explanation is not None
    return explanation


def test_a_straight_run_is_explained_to_a_micrometre() -> None:
    # 10 V on both wheels for 12 s (past SAP's freeze near 11 s at 1 ms).
    explanation = explained(
        paper_scenario("straight", 10.0, 10.0, duration_s=12.0).with_options("reference", COULOMB)
    )
    steps = {step.name: step.shift_m for step in explanation.steps}
    w_ss = K * 10.0 / (R * B + K * K)  # 16.667 rad/s: no traction at the steady speed
    # Creep: m dv/dt = 2 c slip, so the chassis trails the rims by the integral of the slip,
    # m v(T) / (2 c); v(T) = r w_ss (1 - 1e-3: the slowest time constant is 1.7 s).
    v_T = r * w_ss * (1.0 - 1e-3)
    assert steps["creep"][0] == pytest.approx(M * v_T / 2.0 * (1 / C_REF - 1 / C_DRAKE), rel=5e-3)
    # Rolling radius r (1 - eps): the rims cover eps less of r w_ss (T - lag), lag the sum of
    # the drive's time constants (R J_e + L B) / (R B + k^2) with J_e = J + m r^2 / 2; and the
    # robot's inertia on the wheel, m r^2 / 2, falls by eps m r^2, which shortens the lag by
    # eps m r^2 R / (R B + k^2).
    lag = (R * (J + M * r * r / 2.0) + L * B) / (R * B + K * K)
    shorter_lag = EPS * M * r * r * R / (R * B + K * K)
    expected = -EPS * r * w_ss * (12.0 - lag) + r * w_ss * shorter_lag
    assert steps["rolling radius"][0] == pytest.approx(expected, rel=2e-3)
    assert steps["side-slip"] == pytest.approx((0.0, 0.0), abs=1e-12)  # no turn, no side-slip
    # SAP freezes the velocities short of the steady speed, so the robot ends behind.
    assert steps["SAP's stopping"][0] < -1e-4
    assert explanation.closed and explanation.uncertainty_m <= MAX_UNCERTAINTY_M
    assert explanation.residual_m < 1e-7  # 16.7 mm of divergence, explained to 0.1 um


def test_a_20_s_turn_closes_with_saps_leftover() -> None:
    # 10/15 V for 20 s (coulomb_10_15): from about 11.3 s on SAP returns the first Newton
    # iterate within its tolerance, and what it keeps moves the end by 25 mm, more than the
    # 18.7 mm divergence; the replica of Drake's step gives that step, and the rest closes to
    # Drake's first-order time step (0.9 mm, halving with dt) and below a micrometre.
    explanation = explained(
        paper_scenario("turn", 10.0, 15.0, duration_s=20.0).with_options("reference", COULOMB)
    )
    steps = {step.name: step.shift_m for step in explanation.steps}
    assert math.hypot(*steps["SAP's stopping"]) > math.hypot(*explanation.divergence_m)
    assert 0.5e-3 < math.hypot(*steps["Drake time step"]) < 1.5e-3
    assert explanation.closed and explanation.residual_m < 1e-6
    assert explanation.uncertainty_m < 1e-6


def test_a_reversal_closes_across_its_voltage_step() -> None:
    # 10/15 V reversed to -10/-15 V at 3 s, 6 s in all: the chain restarts at the step, and
    # Drake holds each step's voltage from its start, the step falling on the grid, so what
    # remains after creep, rolling radius, side-slip and SAP's stopping is again Drake's
    # first-order time step, extrapolated away.
    reversal = paper_scenario("reversal", 10.0, 15.0, duration_s=6.0).replace(
        left_voltage=Step(10.0, -10.0, 3.0), right_voltage=Step(15.0, -15.0, 3.0))
    explanation = explained(reversal.with_options("reference", COULOMB))
    assert explanation.closed and explanation.residual_m < 1e-6


def test_what_the_chain_does_not_model_has_no_explanation() -> None:
    # The paper's law (a damper mu m g / 2 per unit slip) is outside the chain's equations:
    # no explanation, rather than a wrong one. The chain reads the reference's law from what
    # its run says of itself (its info).
    turn = paper_scenario("turn", 10.0, 15.0, duration_s=2.0)
    assert explains({"contact_law": "coulomb", "slip_scale_m_s": 0.01})
    assert not explains({"contact_law": "paper"})
    info = REFERENCE.simulate(turn.with_options("reference", COULOMB)).info
    assert info["contact_law"] == "coulomb" and info["slip_scale_m_s"] == 0.01
    paper = turn.with_options("reference", ReferenceOptions(contact_law="paper"))
    run = DRAKE.simulate(paper)
    (estimate,) = DRAKE.convergence([paper], [run])
    reference = REFERENCE.simulate(paper)
    (reference_estimate,) = REFERENCE.convergence([paper], [reference])
    assert DRAKE.explain(paper, run, estimate, reference, reference_estimate) is None  # type: ignore[arg-type]
