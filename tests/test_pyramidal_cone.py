"""MuJoCo's pyramidal friction cone in closed form (``ddxval.soft_contact``) against MuJoCo's own
constraint rows after one ``mj_forward``.

The planar twin at the paper's parameters (m = 5 kg, A = 1/m + l^2/(3 Iz) = 0.205 1/kg, N =
m g / 2 = 24.525 N per wheel), MuJoCo's default contact: solref (0.02, 1) gives B = 2 / (0.95 *
0.02) = 105.263 1/s and K = 1 / (0.95^2 0.02^2) = 2770.08 1/s^2; solimp (0.9, 0.95, 0.001, 0.5,
2) gives, below half the width, d(s) = 0.9 + 0.05 * 2 (s / 0.001)^2. A condim-3 pyramid has four
edge rows J_n +- mu J_t1, J_n +- mu J_t2 (in that order in efc_*), each with R_e = 2 mu^2 /
impratio (1 + mu^2) (1 - d)/d A, aref_e = -B J_e v + K d s (dist = -s) and force
f_e = max(0, aref_e - J_e qacc) / R_e; the contact's force is f_n = sum f_e,
f_tk = mu (f_k+ - f_k-). For a sphere on the floor MuJoCo's frame is t1 = +y, t2 = -x of the
world whatever the heading: the wheel's material point at the contact moves at (v - rho w) along
the heading, so at heading 0 J_t2 v = rho w - v and J_t1 v = the chassis' sideways speed.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from ddxval.mjcf import build_model, prepare
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.soft_contact import (
    frame_tangents,
    pyramid_active_limit_N,
    pyramid_friction_limit_N,
    soft_contact,
    straight_skid,
)

P = PAPER_PARAMETERS
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS
A = 0.205
B = 2.0 / (0.95 * 0.02)
K = 1.0 / (0.95**2 * 0.02**2)
HEAVY = P.replace(rotor_inertia_kg_m2=1e4)
"""Wheels too heavy for friction to turn them: the slip a test prescribes stays put."""


def impedance(sink_m: float) -> float:
    """MuJoCo's default solimp below half its width (module docstring)."""
    return 0.9 + 0.05 * 2.0 * (sink_m / 0.001) ** 2


def rested(parameters, options: MujocoOptions, wheel_speed: float, yaw: float = 0.0):
    """The settled twin, every speed 0 but both wheels' (rad/s), turned to ``yaw``, forwarded."""
    model, state = prepare(parameters, options)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, FULL)
    data.qvel[:] = 0.0
    for side in ("left", "right"):
        data.qvel[model.joint(f"wheel_{side}").dofadr[0]] = wheel_speed
    data.qpos[model.joint("yaw").qposadr[0]] = yaw
    mujoco.mj_forward(model, data)
    return model, data


def left_contact(model, data) -> tuple[int, int]:
    """(contact index, its first efc row) of the left wheel's contact."""
    wheel = model.geom("wheel_left").id
    (index,) = [i for i in range(data.ncon) if wheel in data.contact[i].geom]
    return index, int(data.contact[index].efc_address)


def rows(model, data, first: int, count: int) -> np.ndarray:
    """The contact's Jacobian rows, shape (count, nv) (the planar twin's are dense)."""
    assert not mujoco.mj_isSparse(model)
    return data.efc_J.reshape(-1, model.nv)[first : first + count]


def frame_friction(model, data, index: int) -> np.ndarray:
    """(f_n, f_t1, f_t2) of a contact in its frame (``mj_contactForce`` decodes the pyramid)."""
    force = np.zeros(6)
    mujoco.mj_contactForce(model, data, index, force)
    return force[:3]


def test_creep_slopes_of_both_cones_are_their_closed_forms_on_mujocos_rows() -> None:
    # The wheels spun at w0 with the chassis at rest on its rest sink: the contact point slides
    # at u = rho w0 (J_t2 v = u at heading 0). Inside the cone each cone's friction along t2 is
    # one damper-and-mass row, f_t2 = -(B J_t2 v + J_t2 qacc) / R_f:
    #   elliptic: its rows' R = (1 - d)/d A, R_f = R_n / impratio, aref_t = -B J_t v;
    #   pyramidal: f_t2 = mu (f_2+ - f_2-) = -2 mu^2 (B J_t2 v + J_t2 qacc) / R_e (the +-mu
    #   parts of aref_e and J_e qacc add, the normal's cancel), so R_f = R_e / (2 mu^2) =
    #   (1 + mu^2)(1 - d)/d A; J_t2 qacc = (J_2+ - J_2-) qacc / (2 mu).
    # The slopes B / R_f: 4863 N s/m (d at the elliptic's 211.9 um sink) and 3409 N s/m (at the
    # pyramid's 54.7 um, with 1 + mu^2 = 1.36): the pyramid's wheels creep 1.43x as fast.
    mu, w0 = P.friction_coefficient, 0.02
    slopes = {}
    for cone, count in (("elliptic", 3), ("pyramidal", 4)):
        options = MujocoOptions(cone=cone)
        model, data = rested(P, options, w0)
        index, first = left_contact(model, data)
        sink = -data.contact[index].dist
        d = impedance(sink)
        u = (P.wheel_radius_m - sink / 2) * w0
        span = slice(first, first + count)
        jacobian = rows(model, data, first, count)
        force = frame_friction(model, data, index)
        if cone == "elliptic":
            regulariser = (1 - d) / d * A
            assert np.allclose(data.efc_R[span], regulariser, rtol=1e-12)
            assert data.efc_aref[first + 2] == pytest.approx(-B * u, rel=1e-10)
            friction_r = regulariser
            t2_qacc = jacobian[2] @ data.qacc
        else:
            edge = 2 * mu**2 * (1 + mu**2) * (1 - d) / d * A
            assert np.allclose(data.efc_R[span], edge, rtol=1e-12)
            assert np.allclose(data.efc_D[span], 1 / edge, rtol=1e-12)
            aref = K * d * sink + np.array([0.0, 0.0, -B * mu * u, B * mu * u])
            assert np.allclose(data.efc_aref[span], aref, rtol=1e-9)
            assert np.all(data.efc_force[span] > 0)  # every edge active: inside the cone
            assert force[2] == pytest.approx(mu * (data.efc_force[first + 2]
                                                   - data.efc_force[first + 3]), rel=1e-12)
            friction_r = edge / (2 * mu**2)
            t2_qacc = (jacobian[2] - jacobian[3]) @ data.qacc / (2 * mu)
        assert force[2] == pytest.approx(-(B * u + t2_qacc) / friction_r, rel=1e-9)
        slopes[cone] = B / friction_r
        contact = soft_contact(P, options.soft_constraint)
        assert contact.creep_damping_N_s_per_m == pytest.approx(slopes[cone], rel=1e-6)
        assert contact.contact_mass_kg == pytest.approx(1 / friction_r, rel=1e-6)
    assert slopes["elliptic"] == pytest.approx(4862.7, rel=1e-4)
    assert slopes["pyramidal"] == pytest.approx(3409.3, rel=1e-4)


@pytest.mark.parametrize(("mu", "impratio"), [(0.6, 1.0), (0.3, 2.0)])
def test_the_pyramids_rest_sink_is_mujocos_settled_penetration(mu: float, impratio: float) -> None:
    # At rest every edge holds N / 4 with J qacc = 0 and J v = 0: N = 4 K d(s) s / R_e, i.e.
    # N = K d^2 s / ((1 - d) A_n) with A_n = A mu^2 (1 + mu^2) / (2 impratio): 0.0502 1/kg at
    # mu = 0.6 (a quarter of A: the sink is about a quarter of the elliptic's 212 um).
    # (The twin's own settling leaves the stiffer contact of mu = 0.3, impratio 2 at 1.5e-6 of
    # its 5.5 um sink, still moving at 3e-10 m/s: a second more brings it to 1e-7.)
    p = P.replace(friction_coefficient=mu)
    options = MujocoOptions(cone="pyramidal", impratio=impratio)
    model, data = rested(p, options, 0.0)
    mujoco.mj_step(model, data, nstep=1000)
    mujoco.mj_forward(model, data)
    sink = soft_contact(p, options.soft_constraint).sink_m
    for i in range(data.ncon):
        assert -data.contact[i].dist == pytest.approx(sink, rel=1e-6)
    d = impedance(sink)
    a_n = A * mu**2 * (1 + mu**2) / (2 * impratio)
    assert K * d * d * sink / ((1 - d) * a_n) == pytest.approx(24.525, rel=1e-12)
    assert soft_contact(p, options.soft_constraint).rolling_radius_m == pytest.approx(
        P.wheel_radius_m - sink / 2, rel=1e-15)  # fmt: skip


def _boundary_slip_m_s(options: MujocoOptions) -> float:
    """The slide u at which the all-edges law's friction of each heavy wheel reaches mu N / 2
    (test below): f = D_t (B u - rho b w0 / J) / (1 + D_t kappa), kappa = 2/m + rho^2/J."""
    contact = soft_contact(HEAVY, options.soft_constraint)
    rho, d_t = contact.rolling_radius_m, contact.contact_mass_kg
    jw, b = HEAVY.rotor_inertia_kg_m2, HEAVY.viscous_friction_Nm_s_per_rad
    kappa = 2 / HEAVY.mass_kg + rho**2 / jw
    limit = HEAVY.friction_coefficient * HEAVY.wheel_normal_load_N / 2
    # f(u) = limit with w0 = u / rho: u (D_t B - D_t b / J) = limit (1 + D_t kappa)
    return limit * (1 + d_t * kappa) / (d_t * (B - b / jw))


@pytest.mark.parametrize(("yaw", "factor", "active"), [
    (0.0, 0.98, 4), (0.0, 1.02, 3),
    (math.pi / 4, 1.02, 4), (math.pi / 4, 0.98 * math.sqrt(2), 4),
    (math.pi / 4, 1.02 * math.sqrt(2), 2),
])  # fmt: skip
def test_every_edge_pushes_until_the_friction_along_a_tangent_reaches_mu_n_over_2(
    yaw: float, factor: float, active: int
) -> None:
    # Every edge active means jar_n -+ mu jar_tk < 0 for both signs; with the all-active forces
    # f_n = -4 jar_n / R_e and f_tk = -2 mu^2 jar_tk / R_e that is |f_tk| < mu f_n / 2. Both
    # heavy wheels slide forward alike (chassis at rest, its friction f per wheel along the
    # heading, f_n = m g / 2): heading along t2 (yaw 0) the edge 2+ goes slack once
    # f > mu N / 2; at 45 degrees f splits as f / sqrt(2) on both tangents, so the boundary is
    # sqrt(2) further out and both pairs lose an edge at once. The frame is the world's.
    options = MujocoOptions(cone="pyramidal")
    u = factor * _boundary_slip_m_s(options)
    contact = soft_contact(HEAVY, options.soft_constraint)
    model, data = rested(HEAVY, options, u / contact.rolling_radius_m, yaw)
    index, first = left_contact(model, data)
    assert np.allclose(data.contact[index].frame, [0, 0, 1, 0, 1, 0, -1, 0, 0], atol=1e-15)
    assert int(np.sum(data.efc_force[first : first + 4] > 0)) == active
    if active == 4:  # the linear law: f from the closed form, the limit not yet reached
        normal, *tangential = frame_friction(model, data, index)
        friction = math.hypot(*tangential)
        expected = factor * pyramid_active_limit_N(HEAVY.wheel_normal_load_N, 0.6)
        assert friction == pytest.approx(expected, rel=1e-6)
        assert normal == pytest.approx(HEAVY.wheel_normal_load_N, rel=1e-6)


@pytest.mark.parametrize("yaw", [0.0, math.pi / 8, math.pi / 4])
def test_a_sliding_wheels_friction_is_on_the_pyramids_face(yaw: float) -> None:
    # At the floor's surface (penetration 1e-12 m, chassis at rest, heavy wheels sliding at
    # 10 u*), the chassis lifts (a_z > 0), so only the edges opposing the slide push, each
    # f_e (1, -mu t_k): |f_t1| + |f_t2| = mu f_n, the pyramid's face. Sliding along a tangent
    # (yaw 0) that is the elliptic's limit mu f_n; at 45 degrees to both, mu f_n / sqrt(2).
    # Along t2 one edge per wheel pushes, f_n = (mu |jar_t| - a_z) / R_e(0): the straight
    # skid's closed form with 1/c = R_e(0), q = B u (``ddxval.soft_contact.straight_skid``).
    mu = 0.1
    p = HEAVY.replace(friction_coefficient=mu)
    kappa = 2 / p.mass_kg + p.wheel_radius_m**2 / p.rotor_inertia_kg_m2
    options = MujocoOptions(cone="pyramidal", timestep_s=1e-4, tolerance=0.0)
    d0 = 0.9
    r_e0 = 2 * mu**2 * (1 + mu**2) * (1 - d0) / d0 * A
    # u* from mu B u* = N (R_e(0) + mu^2 kappa), the straight skid's lift on a tangent
    u = 10 * p.wheel_normal_load_N * (r_e0 + mu**2 * kappa) / (mu * B)
    model = build_model(p, options)
    data = mujoco.MjData(model)
    data.qpos[model.joint("z").qposadr[0]] = -1e-12
    data.qpos[model.joint("yaw").qposadr[0]] = yaw
    for side in ("left", "right"):
        data.qvel[model.joint(f"wheel_{side}").dofadr[0]] = u / p.wheel_radius_m
    mujoco.mj_forward(model, data)
    assert data.qacc[model.joint("z").dofadr[0]] > 0  # lifting
    index, _ = left_contact(model, data)
    normal, f1, f2 = frame_friction(model, data, index)
    assert abs(f1) + abs(f2) == pytest.approx(mu * normal, rel=1e-9)
    angle = math.atan2(f2, f1)
    assert math.hypot(f1, f2) == pytest.approx(pyramid_friction_limit_N(normal, mu, angle),
                                               rel=1e-9)  # fmt: skip
    if yaw == 0.0:
        skid = straight_skid(p, options.soft_constraint, B * u, kappa)
        assert normal == pytest.approx(skid.normal_force_N, rel=1e-6)
        assert math.hypot(f1, f2) == pytest.approx(mu * normal, rel=1e-9)
    if yaw == math.pi / 4:
        assert math.hypot(f1, f2) == pytest.approx(mu * normal / math.sqrt(2), rel=1e-9)


def test_the_frame_tangents_in_the_chassis_axes() -> None:
    # t1 = +y and t2 = -x of the world, seen from a chassis headed at theta (forward
    # (cos, sin), left (-sin, cos)): t1 = (sin, cos), t2 = (-cos, sin) as (forward, lateral).
    theta = 0.7
    forward, left = np.array([math.cos(theta), math.sin(theta)]), np.array([-math.sin(theta),
                                                                             math.cos(theta)])
    for tangent, (along, across) in zip(([0.0, 1.0], [-1.0, 0.0]),
                                        frame_tangents(math.cos(theta), math.sin(theta)),
                                        strict=True):  # fmt: skip
        assert along == pytest.approx(np.dot(tangent, forward), abs=1e-15)
        assert across == pytest.approx(np.dot(tangent, left), abs=1e-15)
