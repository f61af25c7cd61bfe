"""The reference's noslip law (``ReferenceOptions.noslip``, ``reference.noslip_rows``): the soft
law's friction rows hard, J qacc = -B J v, against its closed forms and limits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.errors import ParameterError
from ddxval.noslip import noslip_steady_creep
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import simulate_reference
from ddxval.soft_contact import SoftConstraint, WheelSupport, soft_contact

P = PAPER_PARAMETERS
EFFECTS = ("rolling_radius", "side_slip", "contact_inertia")
NOSLIP = ReferenceOptions(contact_law="soft", soft_effects=EFFECTS, noslip=True, rtol=1e-10,
                          atol=1e-12)  # fmt: skip
CONTACT = soft_contact(P, SoftConstraint())


def test_a_turn_on_the_noslip_law_creeps_at_the_closed_form_rates() -> None:
    """The hard rows' lags (``ddxval.noslip``) at rest: du/dt = -B u - v omega = 0 gives
    u = -v omega / B (outwards: -13.4 mm/s at 10/15 V), and d slip/dt = -B slip - u omega = 0
    gives slip = v omega^2 / B^2 (0.17 mm/s), slip = rho w - (v -+ l omega) on the rolling
    radius. At 10 s the motors still accelerate the turn slowly (a time constant of seconds,
    against 1/B = 9.5 ms), which the lags follow to about 1e-4 of themselves."""
    run = simulate_reference(paper_scenario("turn", 10.0, 15.0, duration_s=10.0).with_options(
        "reference", NOSLIP))  # fmt: skip
    v, omega = run.v[-1], run.theta_dot[-1]
    lateral, slip = noslip_steady_creep(v, omega, CONTACT.damping_1_s)
    assert run.extras["lateral_velocity_m_s"][-1] == pytest.approx(lateral, rel=1e-3)
    rho, half_axle = CONTACT.rolling_radius_m, P.half_axle_m
    assert rho * run.w1[-1] - (v - half_axle * omega) == pytest.approx(slip, rel=3e-3)
    assert rho * run.w2[-1] - (v + half_axle * omega) == pytest.approx(slip, rel=3e-3)
    # both wheels carry the turn's lateral force m (du/dt + v omega) = -m B u, half each
    force = -P.mass_kg * CONTACT.damping_1_s * run.extras["lateral_velocity_m_s"][-1]
    assert run.extras["lateral1_N"][-1] == pytest.approx(force / 2, rel=1e-9)


def test_a_straight_run_on_the_noslip_law_is_the_rigid_law_on_the_rolling_radius() -> None:
    """Straight (equal voltages), omega = 0 by symmetry: d slip/dt = -B slip and du/dt = -B u
    from rest keep slip = u = 0, the rigid law's no slip, the wheels rolling on rho = r - s/2:
    the rigid law of a robot whose wheel radius is rho."""
    scenario = paper_scenario("straight", 10.0, 10.0, duration_s=3.0)
    noslip = simulate_reference(scenario.with_options("reference", NOSLIP))
    rolling = dataclasses.replace(scenario, parameters=P.replace(
        wheel_radius_m=CONTACT.rolling_radius_m))  # fmt: skip
    rigid = simulate_reference(rolling.with_options("reference", ReferenceOptions(
        contact_law="rigid", rtol=1e-10, atol=1e-12)))  # fmt: skip
    np.testing.assert_allclose(noslip.x, rigid.x, rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(noslip.v, rigid.v, rtol=1e-8, atol=1e-12)
    assert np.max(np.abs(noslip.extras["lateral_velocity_m_s"])) < 1e-9  # the solve's atol


def test_the_noslip_law_is_the_soft_laws_limit_of_a_vanishing_regulariser() -> None:
    """The soft rows' force is -(c J v + m_c J qacc) with c = B / R_f, m_c = 1 / R_f: as
    R_f = R_n / impratio -> 0, R_f f = -(B J v + J qacc) -> 0, the noslip law, and the soft
    law's distance from it falls as R_f: tenfold per decade of impratio."""
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=2.0)
    hard = simulate_reference(scenario.with_options("reference", NOSLIP)).final_position_m
    gaps = []
    for impratio in (10.0, 100.0):
        soft = dataclasses.replace(NOSLIP, noslip=False, soft=SoftConstraint(impratio=impratio))
        run = simulate_reference(scenario.with_options("reference", soft))
        gaps.append(np.linalg.norm(run.final_position_m - hard))
    assert gaps[0] > 1e-5
    assert gaps[0] / gaps[1] == pytest.approx(10.0, rel=0.01)


@pytest.mark.parametrize("options", [
    {"contact_law": "coulomb"},
    {"contact_law": "soft", "soft_effects": ("rolling_radius", "side_slip")},
    {"contact_law": "soft"},  # the cone law's effects among the defaults
    {"contact_law": "soft", "soft_effects": EFFECTS, "wheel_load_N": 20.0,
     "wheel_inverse_inertia_1_kg": 0.3},
    {"contact_law": "soft", "soft_effects": EFFECTS, "cm_ahead_of_axle_m": 0.1},
])  # fmt: skip
def test_the_noslip_law_is_refused_where_it_does_not_apply(options: dict[str, object]) -> None:
    with pytest.raises(ParameterError, match="noslip"):
        ReferenceOptions(noslip=True, **options)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="noslip"):
        ReferenceOptions(contact_law="soft", soft_effects=EFFECTS, noslip=1)  # type: ignore[arg-type]
    assert WheelSupport(20.0, 0.3)  # the refused support itself is valid
