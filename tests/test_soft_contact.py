"""MuJoCo's soft contact in closed form (``ddxval.soft_contact``) against MuJoCo itself.

Each test measures one coefficient on the real twin and compares it with the formula, at the
default contact and at a stiffer one (solref time constant 0.005 s): the diagonal inverse
inertia, the resting sink, the creep damping of friction, and the outward creep of a turn.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.errors import ParameterError
from ddxval.mjcf import build_model, prepare, simulate
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.readout import trajectory_from_rows
from ddxval.soft_contact import SoftConstraint, soft_contact

P = PAPER_PARAMETERS
SOLREFS = [(0.02, 1.0), (0.005, 1.0)]
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


@pytest.mark.parametrize("solref", SOLREFS)
def test_the_diagonal_inverse_inertia_is_mujocos_body_invweight0(solref: tuple) -> None:
    # Planar twin: M = diag(m, m, m, Iz, J, J) at qpos0 and a wheel centre at (0, +-l, 0) from
    # the yaw axis, so J_com M^-1 J_com^T = diag(1/m + l^2/Iz, 1/m, 1/m); MuJoCo's
    # body_invweight0 is its mean diagonal: 1/m + l^2 / (3 Iz) = 0.2 + 0.0225 / 4.5 = 0.205.
    model = build_model(P, MujocoOptions(solref=solref))
    wheel = model.body("wheel_left").id
    assert model.body_invweight0[wheel, 0] == pytest.approx(0.205, rel=1e-12)
    contact = soft_contact(P, SoftConstraint(solref=solref))
    assert contact.inverse_inertia_1_kg == pytest.approx(0.205, rel=1e-12)


@pytest.mark.parametrize("solref", SOLREFS)
def test_the_resting_sink_is_mujocos_settled_penetration(solref: tuple) -> None:
    options = MujocoOptions(solref=solref)
    model, state = prepare(P, options)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, FULL)
    mujoco.mj_forward(model, data)
    penetrations = [-data.contact[i].dist for i in range(data.ncon)]
    assert len(penetrations) == 2
    sink = soft_contact(P, options.soft_constraint).sink_m
    for penetration in penetrations:
        assert penetration == pytest.approx(sink, rel=1e-6)
    # and the balance it solves: N = K d^2 s / ((1 - d) A) = m g / 2 at the solved sink
    c = options.soft_constraint
    d = c.impedance(sink)
    assert c.stiffness_1_s2 * d * d * sink / ((1 - d) * 0.205) == pytest.approx(24.525, rel=1e-12)


def _steady_push(options: MujocoOptions, headwind_m_s2: float) -> object:
    """The twin driving straight at 10/10 V against a uniform force field -m a along x, after
    30 s: a steady state in which each wheel pushes m a / 2 through friction."""
    model = build_model(P, options)
    model.opt.gravity[0] = -headwind_m_s2
    data = mujoco.MjData(model)
    data.ctrl[:] = [10.0, 10.0]
    mujoco.mj_step(model, data, nstep=round(30.0 / options.timestep_s))
    mujoco.mj_forward(model, data)
    state = np.empty(mujoco.mj_stateSize(model, FULL))
    mujoco.mj_getState(model, data, state, FULL)
    rows, sensors = np.stack([state, state]), np.stack([data.sensordata, data.sensordata])
    on_floor = np.zeros((2, 2))
    return trajectory_from_rows(model, P, "push", np.array([0.0, 1.0]), rows, sensors, on_floor, {})


@pytest.mark.parametrize("solref", SOLREFS)
def test_friction_creeps_at_the_velocity_its_damping_predicts(solref: tuple) -> None:
    # A friction row has no stiffness: in a steady state (J qacc = 0) its force is
    # f = -B (J v) / R_f, so the contact point slides at F R_f / B. Here F = m a / 2 = 1.25 N.
    options = MujocoOptions(solref=solref)
    trajectory = _steady_push(options, headwind_m_s2=0.5)
    force = trajectory.F1[-1]
    assert force == pytest.approx(1.25, rel=1e-6)
    lever = P.wheel_radius_m - trajectory.extras["sink1_m"][-1] / 2  # the contact point's arm
    sliding = lever * trajectory.w1[-1] - trajectory.v[-1]
    measured = force / sliding
    contact = soft_contact(P, options.soft_constraint)
    assert measured == pytest.approx(contact.creep_damping_N_s_per_m, rel=1e-5)
    assert contact.creep_damping_N_s_per_m == pytest.approx(
        contact.damping_1_s / contact.friction_regulariser_1_kg, rel=1e-15
    )


@pytest.mark.parametrize("solref", SOLREFS)
def test_a_steady_turn_creeps_outwards_as_the_omitted_jdot_term_predicts(solref: tuple) -> None:
    # Lateral row, steady turn: J qacc = v omega (MuJoCo drops J-dot v), so the balance
    # m v omega / 2 = f = -(B u + v omega) / R_f gives u = -v omega (1 + m R_f / 2) / B.
    options = MujocoOptions(solref=solref, timestep_s=0.00025)
    trajectory = simulate(paper_scenario("turn", 10.0, 15.0, duration_s=25.0)
                          .with_options("mujoco", options))  # fmt: skip
    contact = soft_contact(P, options.soft_constraint)
    v, omega = trajectory.v[-1], trajectory.theta_dot[-1]
    expected = -v * omega * (1 + P.mass_kg * contact.friction_regulariser_1_kg / 2)
    expected /= contact.damping_1_s
    measured = trajectory.extras["lateral_velocity_m_s"][-1]
    assert measured < 0  # outwards of an anticlockwise turn
    assert measured == pytest.approx(expected, rel=1e-4)


def test_impedance_follows_mujocos_piecewise_power_law() -> None:
    # solimp (0.9, 0.95, 0.001, 0.5, 2): x = s / width; y = 2 x^2 up to the midpoint,
    # 1 - 2 (1 - x)^2 beyond; d = 0.9 + 0.05 y, and 0.95 from x >= 1 on.
    c = SoftConstraint()
    assert c.impedance(0.0) == pytest.approx(0.9)
    assert c.impedance(0.00025) == pytest.approx(0.9 + 0.05 * 2 * 0.25**2)
    assert c.impedance(0.00075) == pytest.approx(0.9 + 0.05 * (1 - 2 * 0.25**2))
    assert c.impedance(0.002) == pytest.approx(0.95)
    # refsafe: the time constant is raised to twice the timestep
    assert SoftConstraint(solref=(0.001, 1.0), timestep_s=0.002).timeconst_s == 0.004


@pytest.mark.parametrize(
    ("changes", "field"),
    [({"solref": (0.02,)}, "solref"), ({"solimp": (0.95, 0.9, 0.001, 0.5, 2)}, "solimp"),
     ({"impratio": 0.0}, "impratio"), ({"timestep_s": -1.0}, "timestep_s")],
)  # fmt: skip
def test_bad_settings_are_refused_naming_the_field(changes: dict, field: str) -> None:
    with pytest.raises(ParameterError, match=field):
        SoftConstraint(**changes)
