"""The reference on the cone law (``reference.cone``) through ``simulate_reference``: hand-derived
identities of its contact, flight and sliding modes."""

import dataclasses

import numpy as np

from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.simulator import simulate_reference
from ddxval.voltage import Constant, Step


def _skid(effects: tuple, duration_s: float = 1.0, mu: float = 0.1):
    base = builtin_scenario("low_friction_step")
    scenario = dataclasses.replace(
        base, name="skid", duration_s=duration_s,
        parameters=base.parameters.replace(friction_coefficient=mu),
        left_voltage=Constant(-10.0), right_voltage=Constant(15.0),
    )  # fmt: skip
    options = ReferenceOptions(contact_law="soft", soft_effects=effects, method="RK45")
    return scenario, simulate_reference(scenario.with_options("reference", options))


def test_inside_the_cone_the_cone_law_is_the_graphs_soft_law() -> None:
    # At mu = 1 the wheels never leave the cone's inside, where every row is the linear damper
    # of the graph's soft law and the chassis stays at its rest sink: the same trajectory.
    _, cone = _skid(SOFT_EFFECTS, duration_s=2.0, mu=1.0)
    _, graph = _skid(SOFT_EFFECTS[:3], duration_s=2.0, mu=1.0)
    assert np.all(cone.extras["contact_share"] == 1.0)
    assert np.max(np.hypot(cone.x - graph.x, cone.y - graph.y)) < 1e-7


def test_sliding_mode_carries_the_weight_and_friction_stays_on_the_cone() -> None:
    # In the sliding mode the mean normal loads carry the robot exactly, N1 + N2 = m g (the
    # vertical acceleration is zero by the choice of lam); everywhere the mean friction is
    # within the cone, |(F, lateral)| <= mu N (lam scales force and load alike).
    scenario, run = _skid(SOFT_EFFECTS)
    p = scenario.parameters
    share = run.extras["contact_share"]
    sliding = (share > 0) & (share < 1)
    assert sliding.sum() > 10
    assert np.allclose((run.N1 + run.N2)[sliding], p.mass_kg * p.gravity_m_s2, rtol=1e-9)
    assert np.all(run.extras["z_m"][sliding] == 0.0)
    for side, force in (("1", run.F1), ("2", run.F2)):
        load = getattr(run, f"N{side}")
        total = np.hypot(force, run.extras[f"lateral{side}_N"])
        assert np.all(total <= p.friction_coefficient * load * (1 + 1e-9) + 1e-12)


def test_with_the_height_held_the_cone_caps_friction_but_nothing_lifts() -> None:
    scenario, run = _skid(SOFT_EFFECTS[:4])
    p = scenario.parameters
    assert np.all(run.extras["contact_share"] == 1.0)
    # the cone's projection raises f_n above m g / 2 where a wheel slides (the normal row gains
    # + mu |jar_t| / (R (1 + mu^2))): the loads then hold more than the weight
    assert np.max(run.N1 + run.N2) > p.mass_kg * p.gravity_m_s2 * (1 + 1e-3)


def test_the_sliding_mode_ends_when_the_slip_dies_down() -> None:
    # Motors off at 1.5 s: the wheels' slip decays, the lift a_on,z falls through 0 and the
    # sliding mode hands back to the contact (the step that locates that exit samples the
    # sliding field just past it, where lam > 1): the contact holds to the end.
    base = builtin_scenario("skid_low_mu")
    scenario = dataclasses.replace(base, left_voltage=Step(-10.0, 0.0, 1.5),
                                   right_voltage=Step(15.0, 0.0, 1.5))  # fmt: skip
    options = ReferenceOptions(contact_law="soft", soft_effects=SOFT_EFFECTS, method="RK45")
    run = simulate_reference(scenario.with_options("reference", options))
    share = run.extras["contact_share"]
    sliding = (share > 0) & (share < 1)
    assert np.any(sliding[run.t > 1.5])
    assert np.all(share[run.t > 3.5] == 1.0)
    assert np.all(run.extras["z_m"][run.t > 3.5] < 0.0)
