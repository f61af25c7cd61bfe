"""The error budget's parts against hand derivations: its steps, the closed-form predictor,
and MuJoCo's Richardson extrapolation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.compare.analysis.budget import BUDGET_RTOL, budget_stages
from ddxval.compare.analysis.predict import ContactModel, contact_model, predicted_path
from ddxval.mjcf.simulator import RICHARDSON_WEIGHTS, richardson
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.simulator import reference_options
from ddxval.simulator import observed_order
from ddxval.soft_contact import SoftConstraint, soft_contact
from tests.conftest import circle_trajectory

P = PAPER_PARAMETERS
# Steady free-running wheels: w = U k / (R B + k^2) = 16.667 (10 V), 25 rad/s (15 V); the robot's
# yaw rate r (w2 - w1) / (2 l) = 1.3889 rad/s and speed r (w1 + w2) / 2 = 1.0417 m/s.
W10, W15 = 10 * 0.1 / 0.06, 15 * 0.1 / 0.06
YAW_RATE = 0.05 * (W15 - W10) / 0.3
SPEED = 0.05 * (W10 + W15) / 2


def _with(law: str, effects: tuple = ()) -> object:
    return paper_scenario("s", 10.0, 15.0, duration_s=20.0).with_options(
        "reference", ReferenceOptions(contact_law=law, soft_effects=effects)
    )


@pytest.mark.parametrize(
    ("law", "effects", "steps"),
    [
        ("coulomb", (), ["reference solver", "linear creep", "rolling radius", "side-slip",
                         "contact inertia", "friction cone", "normal dynamics"]),
        ("soft", ("rolling_radius",), ["reference solver", "side-slip", "contact inertia",
                                       "friction cone", "normal dynamics"]),
        ("soft", ("rolling_radius", "side_slip", "contact_inertia"),
         ["reference solver", "friction cone", "normal dynamics"]),
        ("soft", SOFT_EFFECTS, ["reference solver"]),
    ],
)  # fmt: skip
def test_the_budget_adds_what_the_reference_lacks_in_order(law, effects, steps) -> None:
    stages = budget_stages(_with(law, effects))
    assert [name for name, _ in stages] == steps
    for _, stage in stages:
        assert reference_options(stage).rtol == BUDGET_RTOL
    last = reference_options(stages[-1][1])
    if len(stages) > 1:
        assert last.contact_law == "soft" and last.soft == SoftConstraint()
        assert last.soft_effects == SOFT_EFFECTS


@pytest.mark.parametrize("law", ["paper", "coulomb", "rigid"])
def test_the_predictor_reaches_the_steady_turn_of_the_motor_equations(law: str) -> None:
    # No drag acts on the chassis in the steady state, so every law settles to the free-running
    # wheels: yaw rate 1.3889 rad/s, speed 1.0417 m/s (the paper law's soft yaw mode settles
    # slowest: 60 s).
    scenario = paper_scenario("s", 10.0, 15.0, duration_s=60.0)
    path = predicted_path(scenario, contact_model(P, ReferenceOptions(contact_law=law)))
    assert path.omega[-1] == pytest.approx(YAW_RATE, rel=1e-4)
    assert path.v[-1] == pytest.approx(SPEED, rel=1e-4)
    assert np.max(np.abs(path.u)) == 0.0  # no side-slip in these laws


def test_the_predicted_soft_turn_creeps_outwards_at_the_closed_form_rate() -> None:
    # Full soft law: u = -v omega (1 + m R_f / 2) / B in the steady turn (see the soft tests).
    contact = soft_contact(P, SoftConstraint())
    scenario = paper_scenario("s", 10.0, 15.0, duration_s=30.0)
    path = predicted_path(scenario, contact_model(P, ReferenceOptions(contact_law="soft")))
    expected = -path.v[-1] * path.omega[-1] * (1 + 5.0 * contact.friction_regulariser_1_kg / 2)
    expected /= contact.damping_1_s
    assert path.u[-1] == pytest.approx(expected, rel=1e-6)
    # without the contact inertia, only the physical part: u = -v omega m R_f / (2 B)
    options = ReferenceOptions(contact_law="soft", soft_effects=("rolling_radius", "side_slip"))
    physical = contact_model(P, options)
    path = predicted_path(scenario, physical)
    expected = -path.v[-1] * path.omega[-1] * 5.0 * contact.friction_regulariser_1_kg / 2
    assert path.u[-1] == pytest.approx(expected / contact.damping_1_s, rel=1e-6)


def test_a_shorter_lever_slows_a_straight_run_by_its_ratio() -> None:
    # Straight at 10/10 V: the wheels free-run at 16.667 rad/s whatever the lever (no drag), so
    # the steady speed is rho w: the rolling radius r - s/2 gives exactly (r - s/2) / r of r w.
    scenario = paper_scenario("s", 10.0, 10.0, duration_s=40.0)
    nominal = predicted_path(scenario, ContactModel(4862.7, 0.05))
    shorter = predicted_path(scenario, ContactModel(4862.7, 0.05 - 1.06e-4))
    assert nominal.v[-1] == pytest.approx(0.05 * W10, rel=1e-6)
    assert shorter.v[-1] / nominal.v[-1] == pytest.approx((0.05 - 1.06e-4) / 0.05, rel=1e-6)
    assert np.max(np.abs(shorter.y)) < 1e-9  # straight, but for rounding in the stiff exponential


def test_richardson_recovers_the_limit_of_a_first_order_method_exactly() -> None:
    # y(h) = y0 + C h + D h^2 at h = dt, dt/2, dt/4: the weights (1/3, -2, 8/3) cancel both terms
    # (they sum to 1; 1/3 - 1 + 2/3 = 0 for h; 1/3 - 1/2 + 1/6 = 0 for h^2).
    assert sum(RICHARDSON_WEIGHTS) == pytest.approx(1.0)
    exact = circle_trajectory("mujoco", "c")
    error_c, error_d = 0.4, 3.0  # m per unit h, m per unit h^2, on x only
    levels = []
    for h in (1e-3, 5e-4, 2.5e-4):
        shifted = exact.x + error_c * h + error_d * h * h
        levels.append(dataclasses.replace(exact, x=shifted, info={"timestep_s": h}))
    estimate = richardson(*levels)
    np.testing.assert_allclose(estimate.converged.x, exact.x, atol=1e-15)
    # the observed order of a method with a second-order term is a little below 1:
    # log2((C h/2 + 3 D h^2/4) / (C h/4 + 3 D h^2/16)) at h = 1e-3
    h = 1e-3
    expected = np.log2((error_c * h / 2 + 0.75 * error_d * h * h)
                       / (error_c * h / 4 + 0.1875 * error_d * h * h))  # fmt: skip
    assert observed_order(*levels) == pytest.approx(expected, rel=1e-9)
    # its uncertainty: the size of the second-order correction, |D| (h/4)^2 * 2 at the end
    assert estimate.uncertainty_m == pytest.approx(2 * error_d * (h / 4) ** 2, rel=1e-6)
    # and the one-term error of the run at dt at that order: (y(dt) - y(dt/2)) / (1 - 2^-p)
    leading = (error_c * h / 2 + 0.75 * error_d * h * h) / (1 - 2**-expected)
    assert estimate.info["leading_error_x_m"] == pytest.approx(leading, rel=1e-9)


def test_the_share_of_the_cone_is_the_largest_friction_over_mu_n_of_either_wheel() -> None:
    from ddxval.compare.analysis.budget import friction_share_of_cone

    run = circle_trajectory()
    assert np.isnan(friction_share_of_cone(run, 0.6))  # no lateral forces: nothing to judge
    ones = np.ones_like(run.t)
    # Wheel 1: 3 N forward, 4 N sideways, |f_t| = 5 N on N = 24.525 N; wheel 2: 6 N forward only.
    # mu N = 0.5 * 24.525 = 12.2625 N: shares 5 / 12.2625 = 0.4077 and 6 / 12.2625 = 0.4893.
    run = dataclasses.replace(run, F1=3.0 * ones, F2=6.0 * ones,
                              extras={"lateral1_N": 4.0 * ones, "lateral2_N": 0.0 * ones})
    assert friction_share_of_cone(run, 0.5) == pytest.approx(6.0 / 12.2625, rel=1e-12)
    # A wheel in the air (N = 0) carrying any force is outside every cone.
    lifted = dataclasses.replace(run, N2=np.where(run.t > 5.0, 0.0, 24.525))
    assert friction_share_of_cone(lifted, 0.5) == np.inf


def test_the_pyramids_share_is_its_largest_frame_friction_over_mu_n_over_2() -> None:
    from ddxval.compare.analysis.budget import friction_share_of_cone

    # Every edge pushes while |f_tk| < mu N / 2 along the world's t1 = +y, t2 = -x. Wheel 1
    # 3 N forward and 4 N sideways: headed along x (theta = 0) f_t1 = 4 N, f_t2 = -3 N; headed
    # at 45 degrees f_t1 = (3 + 4) / sqrt(2) = 4.950 N, f_t2 = (4 - 3) / sqrt(2). mu N / 2 =
    # 0.5 * 24.525 / 2 = 6.13125 N: shares 4 / 6.13125 = 0.652 and 4.950 / 6.13125 = 0.807
    # (the elliptic's |f_t| / (mu N) = 5 / 12.2625 = 0.408 at any heading).
    ones = np.ones_like(circle_trajectory().t)
    for heading, share in ((0.0, 4.0 / 6.13125), (math.pi / 4, 7.0 / math.sqrt(2) / 6.13125)):
        run = dataclasses.replace(circle_trajectory(), theta=heading * ones, F1=3.0 * ones,
                                  F2=0.0 * ones,
                                  extras={"lateral1_N": 4.0 * ones, "lateral2_N": 0.0 * ones})
        assert friction_share_of_cone(run, 0.5, "pyramidal") == pytest.approx(share, rel=1e-12)
        assert friction_share_of_cone(run, 0.5) == pytest.approx(5.0 / 12.2625, rel=1e-12)
