"""Where sliding lifts MuJoCo's wheels: the closed forms of ``ddxval.soft_contact`` against the
cone law (``reference.cone``) and against the MuJoCo twin.

The prescribed slip: wheels of a huge rotor inertia J spun at w0 with the chassis at rest, so
that the wheel speed stays put while friction acts; the contact point slides at u = rho w0 and
its free tangential jar is q = B u (the motors' torques divided by a huge J vanish), with
kappa = 2/m + rho^2/J the contact point's acceleration per unit friction of each wheel.
``straight_skid`` says the wheels lift iff mu |q| > N (R(0) (1 + mu^2) + mu^2 kappa); on the
pyramidal cone, sliding along a tangent of its contact frame (heading 0: t2 = -x), one edge per
wheel pushes and R(0) (1 + mu^2) becomes that edge's R_e(0) = 2 mu^2 (1 + mu^2) R(0).
"""


import mujoco
import numpy as np
import pytest

from ddxval.mjcf.build import build_model
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.cone import SLIDING, STATES, ConeLaw, ConeModel, run_cone_law
from ddxval.soft_contact import (
    SoftConstraint,
    contact_regulariser_at_surface_1_kg,
    soft_contact,
    steady_lift_slip_speed_m_s,
    straight_skid,
)

MU = 0.05
HEAVY = PAPER_PARAMETERS.replace(friction_coefficient=MU, rotor_inertia_kg_m2=1e4)
CONSTRAINT = SoftConstraint()


def lift_slip_speed(p=HEAVY, constraint=CONSTRAINT) -> float:
    """u* with the contact point's own acceleration: mu B u* = N (R(0)(1 + mu^2) + mu^2 kappa)
    (the pyramid: R_e(0) + mu^2 kappa, impratio 1)."""
    kappa = 2 / p.mass_kg + p.wheel_radius_m**2 / p.rotor_inertia_kg_m2
    r0 = contact_regulariser_at_surface_1_kg(p, constraint)
    weight = r0 * (1 + MU**2) if constraint.cone == "elliptic" else 2 * MU**2 * (1 + MU**2) * r0
    load = p.mass_kg * p.gravity_m_s2 / 2
    return load * (weight + MU**2 * kappa) / (MU * constraint.damping_1_s)


CONES = [CONSTRAINT, SoftConstraint(cone="pyramidal")]


def state(w0: float, z: float) -> np.ndarray:
    y = np.zeros(len(STATES))
    y[STATES.index("w1")] = y[STATES.index("w2")] = w0
    y[STATES.index("z")] = z
    return y


def test_steady_lift_speed_is_the_rough_form_with_impratio() -> None:
    # mu B u* = N R(0) (1 + mu^2 / impratio), R(0) = (1 - dmin)/dmin (1/m + l^2/(3 Iz)).
    p = PAPER_PARAMETERS.replace(friction_coefficient=0.1)
    c = SoftConstraint(impratio=2.0)
    a = 1 / p.mass_kg + p.half_axle_m**2 / (3 * p.yaw_inertia_kg_m2)
    expected = (p.mass_kg * p.gravity_m_s2 / 2) * (0.1 / 0.9) * a * (1 + 0.01 / 2) / (
        0.1 * 2 / (0.95 * 0.02)
    )
    assert steady_lift_slip_speed_m_s(p, c) == pytest.approx(expected, rel=1e-14)
    # The pyramid along a frame tangent: R(0) (1 + mu^2 / impratio) becomes the pushing edge's
    # R_e(0) = 2 mu^2 / impratio (1 + mu^2) R(0): 0.0101 R(0) here, a 99th of the elliptic's.
    pyramid = SoftConstraint(impratio=2.0, cone="pyramidal")
    ratio = (2 * 0.01 / 2 * 1.01) / (1 + 0.01 / 2)
    assert steady_lift_slip_speed_m_s(p, pyramid) == pytest.approx(ratio * expected, rel=1e-14)


@pytest.mark.parametrize("constraint", CONES)
@pytest.mark.parametrize("factor", [0.98, 1.02])
def test_cone_law_lifts_above_the_threshold_only(factor: float, constraint) -> None:
    # At the floor's surface the on-contact vertical acceleration changes sign at u*.
    p = HEAVY
    w0 = factor * lift_slip_speed(p, constraint) / p.wheel_radius_m
    model = ConeModel(ConeLaw(p, constraint, True, 1e-4), lambda t: 0.0, lambda t: 0.0)
    assert (model.lift(0.0, state(w0, 0.0)) > 0) == (factor > 1)


def test_sliding_mode_share_and_transmitted_friction() -> None:
    # 30% above u*: lam = m g / (2 f_n) from the closed form, each wheel's mean friction
    # lam mu f_n = mu m g / 2.
    p = HEAVY
    u = 1.3 * lift_slip_speed()
    kappa = 2 / p.mass_kg + p.wheel_radius_m**2 / p.rotor_inertia_kg_m2
    skid = straight_skid(p, CONSTRAINT, CONSTRAINT.damping_1_s * u, kappa)
    model = ConeModel(ConeLaw(p, CONSTRAINT, True, 1e-4), lambda t: 0.0, lambda t: 0.0)
    # the viscous torque -B w over the huge J is a 1e-8 relative change of q: far below rel
    _, force, share = model.forces_and_acceleration(0.0, state(u / p.wheel_radius_m, 0.0), SLIDING)
    assert skid.lifts
    assert share == pytest.approx(skid.contact_share, rel=1e-6)
    assert force[0, 0] == pytest.approx(p.mass_kg * p.gravity_m_s2 / 2, rel=1e-6)
    assert force[0, 1] == pytest.approx(skid.transmitted_friction_N, rel=1e-6)  # forward
    assert skid.transmitted_friction_N == pytest.approx(MU * p.mass_kg * p.gravity_m_s2 / 2)


def _cone_loses_contact(w0: float) -> bool:
    p = HEAVY
    law = ConeLaw(p, CONSTRAINT, True, 1e-4)
    times = np.linspace(0.0, 0.1, 11)
    run = run_cone_law(law, lambda t: 0.0, lambda t: 0.0, times, [], "RK45", 1e-8, 1e-10,
                       initial_state=state(w0, -soft_contact(p, CONSTRAINT).sink_m))  # fmt: skip
    return run.mode_changes > 0


def _mujoco_loses_contact(w0: float) -> bool:
    dt = 2.5e-4
    model = build_model(HEAVY, MujocoOptions(timestep_s=dt))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=round(0.5 / dt))  # settle at the rest sink
    for side in ("left", "right"):
        data.qvel[model.joint(f"wheel_{side}").dofadr[0]] = w0
    for _ in range(round(0.1 / dt)):
        mujoco.mj_step(model, data)
        if data.ncon == 0:
            return True
    return False


@pytest.mark.parametrize("factor, lost", [(0.7, False), (1.5, True)])
def test_prescribed_slip_holds_or_loses_contact(factor: float, lost: bool) -> None:
    # From rest at the sink, slipping at factor x u*: held below, lost above, in both the cone
    # law and MuJoCo (the chassis' own speed grows by about mu g t = 0.05 m/s in 0.1 s: the
    # factors keep clear of it).
    w0 = factor * lift_slip_speed() / HEAVY.wheel_radius_m
    assert _cone_loses_contact(w0) == lost
    assert _mujoco_loses_contact(w0) == lost


def test_mujoco_time_off_contact_in_a_steady_skid_is_one_minus_the_contact_share() -> None:
    # Heavy wheels slipping at 10 u*: the contact is lost at once and MuJoCo chatters. In the
    # sliding mode each wheel transmits mu m g / 2 (straight_skid), so the chassis accelerates
    # at mu g and the slip falls as u(t) = u0 - mu g t; MuJoCo's share of steps without a
    # contact over a window should be the mean of 1 - lam(u(t)) there (lam from the closed
    # form with q = B u(t); MuJoCo converges to its dt -> 0 limit slowly, 0.1 ms: a few %).
    p = HEAVY
    u0 = 10.0 * lift_slip_speed()
    w0 = u0 / p.wheel_radius_m
    kappa = 2 / p.mass_kg + p.wheel_radius_m**2 / p.rotor_inertia_kg_m2
    dt, start, stop = 1e-4, 0.05, 0.25
    model = build_model(HEAVY, MujocoOptions(timestep_s=dt))
    model.opt.tolerance = 0.0
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=round(0.5 / dt))
    for side in ("left", "right"):
        data.qvel[model.joint(f"wheel_{side}").dofadr[0]] = w0
    off = []
    for k in range(round(stop / dt)):
        mujoco.mj_step(model, data)
        if k * dt >= start:
            off.append(data.ncon == 0)
    times = np.arange(round(start / dt), round(stop / dt)) * dt
    slip = u0 - MU * p.gravity_m_s2 * times
    expected = np.mean(
        [1 - straight_skid(p, CONSTRAINT, CONSTRAINT.damping_1_s * u, kappa).contact_share
         for u in slip]
    )  # fmt: skip
    assert expected > 0.1  # a real chatter, not a contact held
    assert np.mean(off) == pytest.approx(expected, rel=0.05)


@pytest.mark.parametrize("constraint", CONES)
@pytest.mark.parametrize("factor", [0.99, 1.01])
def test_mujocos_own_equations_lift_at_the_closed_form_threshold(factor: float,
                                                                 constraint) -> None:  # fmt: skip
    # MuJoCo's forward dynamics at the floor's surface (penetration 1e-12 m, chassis at rest,
    # the heavy wheels spun at factor x u* / r, exact solve): its vertical acceleration changes
    # sign at the closed form's u*, as the cone law's does.
    model = build_model(HEAVY, MujocoOptions(timestep_s=1e-4, cone=constraint.cone))
    model.opt.tolerance = 0.0
    data = mujoco.MjData(model)
    z = model.joint("z")
    data.qpos[z.qposadr[0]] = -1e-12
    for side in ("left", "right"):
        data.qvel[model.joint(f"wheel_{side}").dofadr[0]] = (
            factor * lift_slip_speed(HEAVY, constraint) / HEAVY.wheel_radius_m
        )
    mujoco.mj_forward(model, data)
    assert data.ncon == 2
    assert (data.qacc[z.dofadr[0]] > 0) == (factor > 1)
