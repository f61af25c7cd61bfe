"""The twin's wheel shapes against hand derivations: where MuJoCo's collision functions put each
shape's contact points, how they share a wheel's load, the scrub torque of a turning cylinder,
and the reference and its budget steps built on those points (``ddxval.mjcf.contact_points``,
``ReferenceOptions.contact_offsets_m``, the budget's ``contact points`` and ``wheel scrub``)."""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.compare.analysis.budget import (
    ON_THE_CONE,
    BudgetStep,
    budget_stages,
    power_law_in_dt,
    unexplained_settings,
)
from ddxval.compare.analysis.predict import contact_model, predicted_path
from ddxval.compare.inputs.scenario_file import load_scenario_file
from ddxval.compare.outputs.findings import shape_findings
from ddxval.mjcf.build import WHEEL_WIDTH_M
from ddxval.mjcf.contact_points import wheel_contact_points
from ddxval.mjcf.options import WHEEL_GEOMETRIES, MujocoOptions
from ddxval.mjcf.simulate import prepare, simulate
from ddxval.reference.cone_solver import MIDDLE, ConeSolveError, solve_cone_problem
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot_cone_points import PointConeProblem, solve_point_cone
from ddxval.reference.simulator import reference_options, simulate_reference
from ddxval.simulator import Convergence
from ddxval.soft_contact import SoftConstraint, soft_contact
from tests.conftest import circle_trajectory, synthetic_item

P = PAPER_PARAMETERS
HALF_WIDTH = WHEEL_WIDTH_M / 2.0  # 0.01 m
# The planar twin's contact weight A = 1/m + l^2 / (3 Iz) = 0.2 + 0.0225 / 4.5 = 0.205 1/kg.
A = 1.0 / P.mass_kg + P.half_axle_m**2 / (3.0 * P.yaw_inertia_kg_m2)
# MuJoCo's defaults: solref (0.02, 1), solimp (0.9, 0.95, 0.001, 0.5, 2): B = 2 / (dmax tc) and
# K = 1 / (dmax^2 tc^2 dampratio^2) (refsafe keeps tc = 0.02 s > 2 dt).
B = 2.0 / (0.95 * 0.02)
K = 1.0 / (0.95**2 * 0.02**2)
GRAPH_EFFECTS = SOFT_EFFECTS[:3]


def _impedance(sink_m: float) -> float:
    """solimp's power law below its midpoint (the sinks here are 0.1-0.2 mm, width 1 mm):
    d = dmin + (dmax - dmin) (s / width)^2 / mid."""
    x = sink_m / 0.001
    assert x <= 0.5
    return 0.9 + 0.05 * x * x / 0.5


def _settled(shape: str, yaw_rad: float = 0.0, spin_rad: float = 0.0):
    """The settled planar twin on ``shape`` wheels, turned to ``yaw_rad`` and its wheels to
    ``spin_rad``, after mj_forward."""
    model, state = prepare(P, MujocoOptions(wheel_geometry=shape))
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data.qpos[3] = yaw_rad
    data.qpos[4:6] = spin_rad
    mujoco.mj_forward(model, data)
    return model, data


def _contacts(model, data, side: str) -> list[int]:
    geom = model.geom(f"wheel_{side}").id
    return [i for i in range(data.ncon) if geom in (data.contact.geom1[i], data.contact.geom2[i])]


@pytest.mark.parametrize("shape", WHEEL_GEOMETRIES)
def test_each_shape_touches_the_floor_where_mujocos_collision_puts_it(shape: str) -> None:
    # Hand geometry (mjcf.contact_points): a sphere or an ellipsoid of semi-axes (r, w/2, r)
    # touches at one point right below the wheel's centre, a cylinder (mjc_PlaneCylinder's
    # two rim ends) or a capsule (its end spheres' lowest points) at two, +-w/2 = +-0.01 m along
    # the axle; all r below the centre with the axle level. MuJoCo puts each contact half-way
    # into its penetration, so the shape's deepest place is dist / 2 below it, r below the
    # wheel's centre; every point of the level twin is sunk alike. The capsule's frame takes
    # the axle as its first tangent (turning with the chassis); the others build theirs from
    # the normal (+z) alone, whatever the heading. The robot is turned to 0.7 rad and its
    # wheels to 1.3 rad: the ellipsoid's lowest point stays below the centre as it spins.
    expected = {"sphere": [0.0], "ellipsoid": [0.0], "cylinder": [-HALF_WIDTH, HALF_WIDTH],
                "capsule": [-HALF_WIDTH, HALF_WIDTH]}[shape]  # fmt: skip
    points = wheel_contact_points(P, MujocoOptions(wheel_geometry=shape))
    assert [p.lateral_offset_m for p in points] == expected
    assert all(p.depth_m == P.wheel_radius_m for p in points)
    yaw = 0.7
    model, data = _settled(shape, yaw_rad=yaw, spin_rad=1.3)
    axle = np.array([-math.sin(yaw), math.cos(yaw), 0.0])  # the chassis' left axis
    sinks = []
    for side, sign in (("left", 1.0), ("right", -1.0)):
        centre = data.xpos[model.body(f"wheel_{side}").id]
        found = _contacts(model, data, side)
        assert len(found) == len(expected)
        offsets = sorted(sign * float((data.contact.pos[i] - centre) @ axle) for i in found)
        np.testing.assert_allclose(offsets, expected, rtol=0, atol=1e-12)
        for i in found:
            dist = data.contact.dist[i]
            deepest = data.contact.pos[i][2] + 0.5 * dist
            assert centre[2] - deepest == pytest.approx(P.wheel_radius_m, abs=1e-12)
            sinks.append(-dist)
            tangent = data.contact.frame[i][3:6]
            if shape == "capsule":
                assert abs(tangent @ axle) == pytest.approx(1.0, abs=1e-12)
            else:
                np.testing.assert_allclose(tangent, [0.0, 1.0, 0.0], atol=1e-12)
    assert np.ptp(sinks) < 1e-15 and min(sinks) > 0.0


@pytest.mark.parametrize("shape", ["sphere", "cylinder"])
def test_a_wheels_points_share_its_load_at_rest(shape: str) -> None:
    # Settled, qacc = 0 and J v = 0, so each normal row holds f = aref / R = K d(s)^2 s /
    # ((1 - d) A) at its sink s, A the wheel body's body_invweight0 for every row of every point
    # (A = 0.205 1/kg): n points at one sink carry m g / (2 n) each (12.2625 N on the cylinder's
    # two, 24.525 N on the sphere's one) and sink by that share (0.110 mm, 0.212 mm). The
    # regularisers R = (1 - d)/d A at d(s), R_f = R_n / impratio (impratio 1), as the reference's
    # point contact (soft_contact with ``points``) takes them; it rolls at r - s/2. (The twin
    # settles for 0.5 s: its loads are m g / (2 n) to 1e-8.)
    n = len(wheel_contact_points(P, MujocoOptions(wheel_geometry=shape)))
    load = P.mass_kg * P.gravity_m_s2 / (2 * n)
    model, data = _settled(shape)
    reference = soft_contact(P, SoftConstraint(), points=n)
    for side in ("left", "right"):
        centre = data.xpos[model.body(f"wheel_{side}").id]
        for i in _contacts(model, data, side):
            row = data.contact.efc_address[i]
            sink = -data.contact.dist[i]
            d = _impedance(sink)
            assert data.efc_force[row] == pytest.approx(load, rel=1e-7)
            assert K * d * d * sink / ((1.0 - d) * A) == pytest.approx(load, rel=1e-7)
            np.testing.assert_allclose(data.efc_diagA[row : row + 3], A, rtol=1e-12)
            np.testing.assert_allclose(data.efc_R[row : row + 3], (1.0 - d) / d * A, rtol=1e-9)
            assert reference.sink_m == pytest.approx(sink, rel=1e-7)
            rolling = centre[2] - data.contact.pos[i][2]
            assert reference.rolling_radius_m == pytest.approx(rolling, rel=1e-9)
    assert reference.creep_damping_N_s_per_m == pytest.approx(
        B * reference.impedance / ((1.0 - reference.impedance) * A), rel=1e-12)  # fmt: skip


def test_a_turning_cylinders_scrub_torque_is_its_two_points_creep() -> None:
    # The twin spins on the spot at omega = 0.1 rad/s (v = u = 0), each wheel turning so that
    # its centre line does not slide: w_j = -+ l omega / rho, rho = r - s/2. A point at y_p =
    # +-(l + delta) then slides along the heading at -y_p omega + s_j l omega = -s_j delta
    # omega (delta = +-w/2: the rim's ends slide forward and back), and inside the cone (its
    # creep force c w/2 omega = 4.7 N < mu m g / 4 = 7.4 N) its row's force is
    # f = (aref - J qacc) / R with aref = -B J v: the creep -c J v, c = B / R_f, and the
    # contact inertia -J qacc / R, taken back here with MuJoCo's own qacc. The creep's yaw
    # torque -sum y_p f_p = -sum c delta^2 omega over a wheel's two points: -2 c (w/2)^2 omega
    # per wheel, -4 c (w/2)^2 omega = -0.187 N m for the robot. A uniform line contact of the
    # same total creep 2c spread over the width w would give (2c / w) w^3 omega / 12 =
    # c w^2 omega / 6 per wheel: MuJoCo's two end points, the line's farthest, scrub 3x as hard.
    omega = 0.1
    model, data = _settled("cylinder")
    sink = -data.contact.dist[0]
    rho = P.wheel_radius_m - 0.5 * sink
    data.qvel[:] = 0.0
    data.qvel[3] = omega
    data.qvel[4], data.qvel[5] = -P.half_axle_m * omega / rho, P.half_axle_m * omega / rho
    mujoco.mj_forward(model, data)
    jacobian = data.efc_J.reshape(data.nefc, model.nv)
    torque = 0.0
    for i in range(data.ncon):
        row = data.contact.efc_address[i]
        assert data.efc_state[row] == mujoco.mjtConstraintState.mjCNSTRSTATE_QUADRATIC
        rows = slice(row, row + 3)
        creep = data.efc_force[rows] + jacobian[rows] @ data.qacc / data.efc_R[rows]
        force = data.contact.frame[i].reshape(3, 3).T @ creep  # world axes
        x, y = data.contact.pos[i][:2] - data.qpos[:2]
        torque += x * force[1] - y * force[0]
    d = _impedance(sink)
    c = B / ((1.0 - d) / d * A)
    assert torque == pytest.approx(-4.0 * c * HALF_WIDTH**2 * omega, rel=1e-9)


def _constant_impedance() -> SoftConstraint:
    """dmin = dmax = 0.9: d no longer depends on the sink, so every coefficient is a closed
    form of the settings (``_spin``)."""
    return SoftConstraint(solimp=(0.9, 0.9, 0.001, 0.5, 2.0))


@pytest.mark.parametrize("offsets", [(0.0,), (-HALF_WIDTH, HALF_WIDTH), (-0.02, 0.0, 0.02)])
def test_the_reference_spins_on_its_points_as_the_steady_balance_says(offsets: tuple) -> None:
    # A spin at -+10 V on the linear soft law: v = u = 0, w2 = -w1 = w. Each point j, p (lever
    # l + delta_p) creeps with slip rho w - (l + delta_p) omega, force c slip; the wheel's
    # yaw torque sum (l + delta_p) c slip_p vanishes in the steady spin, so
    #     omega = n l rho w / (n l^2 + S),  S = sum delta_p^2 (sum delta_p = 0),
    # and its rim force n c (rho w - l omega) = n c rho w S / (n l^2 + S) balances the motor:
    #     k U / R = w (k^2 / R + B_m + n c rho^2 S / (n l^2 + S)).
    # One point (S = 0): omega = rho w / l, the wheels roll without slip, w = k U / (k^2 + R B_m).
    # With d = 0.9 fixed: c = B / R_f, R_f = (1 - d)/d A, B = 2 / (0.9 tc); the sink of each point
    # s = N (1 - d) A / (K d^2), N = m g / (2 n), K = 1 / (0.9^2 tc^2), rho = r - s/2.
    n, spread = len(offsets), sum(delta * delta for delta in offsets)
    tc, d = 0.02, 0.9
    damping, stiffness = 2.0 / (d * tc), 1.0 / (d * d * tc * tc)
    c = damping / ((1.0 - d) / d * A)
    sink = P.mass_kg * P.gravity_m_s2 / (2 * n) * (1.0 - d) * A / (stiffness * d * d)
    rho, arm = P.wheel_radius_m - 0.5 * sink, P.half_axle_m
    k, resistance = P.motor_constant_Nm_per_A, P.resistance_ohm
    drag = P.viscous_friction_Nm_s_per_rad
    scrub = n * c * rho * rho * spread / (n * arm * arm + spread)
    w = k * 10.0 / resistance / (k * k / resistance + drag + scrub)
    omega = n * arm * rho * w / (n * arm * arm + spread)
    scenario = paper_scenario("spin", -10.0, 10.0, duration_s=40.0)  # 20 of the spin's 2 s
    options = ReferenceOptions(contact_law="soft", soft=_constant_impedance(),
                               soft_effects=GRAPH_EFFECTS, contact_offsets_m=offsets,
                               rtol=1e-10, atol=1e-12)  # fmt: skip
    spun = scenario.with_options("reference", options)
    run = simulate_reference(spun)
    assert run.theta_dot[-1] == pytest.approx(omega, rel=1e-7)
    assert run.w2[-1] == pytest.approx(w, rel=1e-7) and run.w1[-1] == pytest.approx(-w, rel=1e-7)
    path = predicted_path(spun, contact_model(P, options))
    assert path.omega[-1] == pytest.approx(omega, rel=1e-7)


def test_inside_the_cone_the_cone_law_on_points_is_the_graphs_linear_law() -> None:
    # A gentle turn (10/10.5 V): every cylinder point's friction stays inside the cone, where
    # each row of the cone law is the graph's linear damper and the height stays at the rest
    # sink: the two laws on the same points give one trajectory (the budget's CONE_MARGIN rule).
    scenario = paper_scenario("gentle", 10.0, 10.5, duration_s=2.0)
    runs = []
    for effects in (SOFT_EFFECTS, GRAPH_EFFECTS):
        options = ReferenceOptions(contact_law="soft", soft_effects=effects,
                                   contact_offsets_m=(-HALF_WIDTH, HALF_WIDTH))  # fmt: skip
        runs.append(simulate_reference(scenario.with_options("reference", options)))
    cone, graph = runs
    assert np.all(cone.extras["contact_share"] == 1.0)
    assert np.max(np.hypot(cone.x - graph.x, cone.y - graph.y)) < 1e-7
    for key in ("point1a_forward_N", "point1b_forward_N", "point2a_lateral_N"):
        np.testing.assert_allclose(cone.extras[key], graph.extras[key], rtol=0, atol=1e-4)
    # The scrub: a point's force is c slip_p - m_c (d(J_p nu)/dt - u omega), its sliding J_p nu
    # = v - (l + delta_p) omega - rho w1 on the left wheel, so its inner point (delta = -w/2)
    # and its outer one pull apart by F1a - F1b = -w (c omega + m_c omega').
    contact = soft_contact(P, SoftConstraint(), points=2)
    c, m_c = contact.creep_damping_N_s_per_m, contact.contact_mass_kg
    apart = graph.extras["point1a_forward_N"] - graph.extras["point1b_forward_N"]
    yaw_rate = np.gradient(graph.theta_dot, graph.t)
    expected = -WHEEL_WIDTH_M * (c * graph.theta_dot + m_c * yaw_rate)
    later = graph.t > 0.3  # omega' by differences: past the start's fast transient
    np.testing.assert_allclose(apart[later][:-1], expected[later][:-1], rtol=1e-4)


def _point_problem(offsets, wheels, forward, lateral, normal, mu_f, normal_rows):
    positions = tuple(s * (P.half_axle_m + o) for s in (1.0, -1.0) for o in offsets)
    owners = tuple(j for j in (0, 1) for _ in offsets)
    r_normal = 0.0216
    return PointConeProblem(
        a0=[0.0, 0.0, -P.gravity_m_s2 if normal_rows else 0.0, 0.0, *wheels],
        mass=[P.mass_kg, P.mass_kg, P.mass_kg, P.yaw_inertia_kg_m2, P.rotor_inertia_kg_m2,
              P.rotor_inertia_kg_m2],
        positions_m=positions, wheels=owners, rho_m=P.wheel_radius_m - 1e-4,
        normal_rows=normal_rows, aref_normal=normal,
        aref_forward=tuple(forward[: len(positions)]), aref_lateral=lateral,
        d_normal=1.0 / r_normal, d_tangent=1.0 / r_normal, mu_f=mu_f, mu=mu_f,
    )  # fmt: skip


@settings(max_examples=60, deadline=None)
@given(
    wheels=st.tuples(st.floats(-400.0, 400.0), st.floats(-400.0, 400.0)),
    forward=st.lists(st.floats(-60.0, 60.0), min_size=4, max_size=4),
    lateral=st.floats(-20.0, 20.0),
    normal=st.floats(0.0, 2000.0),
    mu_f=st.floats(0.05, 1.0),
    normal_rows=st.booleans(),
)
def test_the_points_cone_solver_is_the_generic_minimiser(wheels, forward, lateral, normal, mu_f,
                                                         normal_rows) -> None:  # fmt: skip
    # Both minimise one strictly convex cost (reference.cone_solver): the generic one on the
    # rows written out here, J (k, 3, 6) with each point's forward row a_f - y_p omega' -
    # rho w_j'. They agree in every zone, and every force lies on or inside its cone.
    problem = _point_problem((-HALF_WIDTH, HALF_WIDTH), wheels, forward, lateral, normal, mu_f,
                             normal_rows)  # fmt: skip
    k = len(problem.positions_m)
    jac = np.zeros((k, 3, 6))
    aref = np.empty((k, 3))
    for c, (y, j) in enumerate(zip(problem.positions_m, problem.wheels, strict=True)):
        jac[c, 0, 2] = 1.0 if normal_rows else 0.0
        jac[c, 1, [0, 3, 4 + j]] = 1.0, -y, -problem.rho_m
        jac[c, 2, 1] = 1.0
        aref[c] = normal, problem.aref_forward[c], lateral
    mass = np.diag(problem.mass)
    try:
        generic = solve_cone_problem(np.array(problem.a0), mass, jac, aref,
                                     np.full(k, 1.0 / problem.d_normal), 1.0, mu_f,
                                     try_inside=False)  # fmt: skip
    except ConeSolveError:
        assume(False)
    fast = solve_point_cone(problem, problem.a0)
    scale = max(np.abs(mass @ np.array(problem.a0)).max() + np.abs(generic.force).max(), 1e-9)
    assert tuple(fast.zone) == tuple(generic.zone)
    np.testing.assert_allclose(mass @ fast.acceleration, mass @ generic.acceleration, rtol=0,
                               atol=1e-11 * scale)  # fmt: skip
    np.testing.assert_allclose(fast.force, generic.force, rtol=0, atol=1e-11 * scale)
    for zone, (fn, ft, fl) in zip(fast.zone, fast.force, strict=True):
        assert math.hypot(ft, fl) <= mu_f * fn + 1e-11 * scale
        if zone == MIDDLE:
            assert math.hypot(ft, fl) == pytest.approx(mu_f * fn, abs=1e-10 * scale)


def _cylinder_turn(shape: str = "cylinder", **mujoco: object):
    return paper_scenario("turn", 10.0, 15.0, duration_s=10.0).with_options(
        "mujoco", MujocoOptions(wheel_geometry=shape, **mujoco))  # type: ignore[arg-type]


def test_the_budget_aligns_a_cylinders_points_after_the_cone_steps() -> None:
    # Cylinder or capsule: two points at the centre plane (load split), then at +-w/2 (scrub);
    # an ellipsoid's one point below the centre is the sphere's: no shape step at all.
    sphere = [name for name, _ in budget_stages(_cylinder_turn("sphere"))]
    for shape in ("cylinder", "capsule"):
        stages = budget_stages(_cylinder_turn(shape))
        assert [name for name, _ in stages] == [*sphere, "contact points", "wheel scrub"]
        points = reference_options(stages[-2][1]).contact_offsets_m
        scrub = reference_options(stages[-1][1]).contact_offsets_m
        assert points == (0.0, 0.0) and scrub == (-HALF_WIDTH, HALF_WIDTH)
        assert reference_options(stages[-1][1]).soft_effects == SOFT_EFFECTS
        assert unexplained_settings(_cylinder_turn(shape)) == ()
    assert [name for name, _ in budget_stages(_cylinder_turn("ellipsoid"))] == sphere
    # a reference already on the twin's points takes neither step
    aligned = _cylinder_turn().with_options("reference", ReferenceOptions(
        contact_law="soft", contact_offsets_m=(-HALF_WIDTH, HALF_WIDTH)))  # fmt: skip
    assert [name for name, _ in budget_stages(aligned)] == ["reference solver"]


def test_a_free_chassis_shape_stays_unexplained_saying_why() -> None:
    # Rolling, the cylinder's two points sink by different depths and the ellipsoid's lowest
    # point leaves the wheel's centre plane: the level pose's points do not hold.
    for shape in ("cylinder", "capsule", "ellipsoid"):
        scenario = _cylinder_turn(shape, variant="free")
        (named,) = unexplained_settings(scenario)
        assert named.startswith(f"mujoco.wheel_geometry = '{shape}' on the free chassis")
        assert "contact points" not in [name for name, _ in budget_stages(scenario)]
    assert unexplained_settings(_cylinder_turn("sphere", variant="free")) == ()


def test_a_shape_step_on_the_cone_says_why_it_has_no_closed_form() -> None:
    step = BudgetStep("wheel scrub", None, (0.8, 0.0), (1e-5, 0.0), 1e-5, 0.0, 0.0)
    assert step.unpredicted_because == ON_THE_CONE and "cone" in ON_THE_CONE


@pytest.mark.parametrize(("changes", "fragment"), [
    ({"contact_offsets_m": ()}, "one or more finite numbers"),
    ({"contact_offsets_m": (0.01,)}, "a single point at 0"),
    ({"contact_offsets_m": (-0.01, 0.01), "contact_law": "coulomb"}, "contact_law = soft"),
])  # fmt: skip
def test_bad_contact_points_are_refused_naming_the_field(changes: dict, fragment: str) -> None:
    with pytest.raises(ValueError) as caught:
        ReferenceOptions(**changes)
    assert "contact_offsets_m" in str(caught.value) and fragment in str(caught.value)


@pytest.mark.parametrize("effects", [GRAPH_EFFECTS, SOFT_EFFECTS])
def test_points_beyond_the_half_axle_are_refused(effects: tuple) -> None:
    # A point at l + offset < 0 would sit on the other wheel's side (l = 0.15 m): refused by the
    # graph's law and the cone law alike.
    options = ReferenceOptions(contact_law="soft", soft_effects=effects,
                               contact_offsets_m=(-0.2, 0.2))  # fmt: skip
    scenario = paper_scenario("wide", 10.0, 10.0, duration_s=0.1)
    with pytest.raises(ValueError, match="half axle"):
        simulate_reference(scenario.with_options("reference", options))


def test_the_findings_say_what_the_scrub_does_to_the_turn_with_its_size() -> None:
    # By hand, each cylinder point carries m g / 4 = 12.26 N and sinks 0.110 mm (the twin's,
    # above), where d = 0.9 + 0.05 (0.1104)^2 / 0.5 = 0.90122 and its creep c = B / R_f =
    # 105.26 / ((1 - d)/d A) = 4685 N s/m: the scrub per wheel 2 c (w/2)^2 = 0.937 N m s x omega,
    # a point's creep force c (w/2) omega reaching mu m g / 4 = 7.36 N at omega = 0.157 rad/s,
    # and on the cone about mu (m g / 2) (w/2) = 0.147 N m per wheel. The budget's steps here
    # are chosen by hand: the scrub, unpredicted (on the cone), moves the end 858 mm and the
    # reference's heading from 1.03 rad behind MuJoCo's to 0.001 rad: on an anticlockwise
    # circle the robot turns 1.03 rad less.
    item = synthetic_item("cylinder", 10.0, 15.0, 0.6, budget=True)
    scenario = item.scenario.with_options("mujoco", MujocoOptions(wheel_geometry="cylinder"))
    steps = (
        BudgetStep("contact inertia", (0.016, 0.0), (0.016, 0.0), (0.85, 0.0), 0.85, 0.0, -1.01),
        BudgetStep("contact points", (0.0116, 0.0), (0.0116, 0.0), (0.86, 0.0), 0.86, 0.0, -1.03),
        BudgetStep("wheel scrub", None, (0.858, 0.0), (2e-4, 0.0), 2e-4, 0.0, -0.001),
    )  # fmt: skip
    budget = dataclasses.replace(item.budget, steps=steps)  # type: ignore[type-var]
    (sentence,) = shape_findings(dataclasses.replace(item, scenario=scenario, budget=budget))
    for fragment in ("2 points each, -10, +10 mm", "12.26 N each, sunk 0.11 mm", "0.937 N m s",
                     "to 0.157 rad/s", "0.147 N m per wheel", "sliding on the cone",
                     "moves the end 858 mm", "turns 1.03 rad less", "moves the end 11.6 mm"):
        assert fragment in sentence, fragment


@pytest.mark.parametrize(("orders", "power_law"), [
    ("0.998", True), ("0.930, 0.837, 1.049", True), ("-1.120", True),
    ("1.726, -0.751, 1.098", False), ("2.336, 1.873, 2.245, 0.754", False),
])  # fmt: skip
def test_the_dt_step_is_predicted_only_where_its_error_is_a_power_law(orders: str,
                                                                      power_law: bool) -> None:
    # The one-term estimate (y(dt) - y(dt/2)) / (1 - 2^-p) assumes y(h) - y0 ~ h^p on every
    # level, p the coarsest triple's order (order 1 where that is outside 0.5-2: a spin in
    # place's round-off, -1.1); a finer triple's order outside 0.5-2 (the cylinder's
    # chattering turn at 10/15 V: 1.73 then -0.75, the differences growing as dt shrinks) says
    # the error is no power law down to the finest level.
    estimate = Convergence("levels", circle_trajectory(), 1e-5, {"observed_orders": orders})
    assert power_law_in_dt(estimate) is power_law


def test_capsule_wheels_run_the_cylinders_path() -> None:
    # The capsule's two points are the cylinder's (same place, same sink); only their contact
    # frames differ, turned about the normal (the capsule's first tangent is its axis), which
    # the elliptic cone's isotropic friction (mu on both tangents, one R_f) does not see: the
    # same forces, the same path, but for round-off. An ellipsoid's one point is the sphere's.
    turn = paper_scenario("turn", 10.0, 15.0, duration_s=1.0)
    runs = {shape: simulate(turn.with_options("mujoco", MujocoOptions(wheel_geometry=shape)))
            for shape in WHEEL_GEOMETRIES}  # fmt: skip
    for one, other in (("capsule", "cylinder"), ("ellipsoid", "sphere")):
        a, b = runs[one], runs[other]
        assert np.max(np.hypot(a.x - b.x, a.y - b.y)) < 1e-9, one
    cylinder, sphere = runs["cylinder"], runs["sphere"]
    assert np.max(np.hypot(cylinder.x - sphere.x, cylinder.y - sphere.y)) > 1e-3


def test_a_scenario_file_gives_the_reference_its_contact_points(tmp_path) -> None:
    text = """
[[scenario]]
name = "points"
duration_s = 1.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
reference = { contact_law = "soft", contact_offsets_m = [-0.01, 0.01] }
mujoco = { wheel_geometry = "cylinder" }
"""
    path = tmp_path / "points.toml"
    path.write_text(text)
    (scenario,) = load_scenario_file(path)
    assert reference_options(scenario).contact_offsets_m == (-0.01, 0.01)
    assert [name for name, _ in budget_stages(scenario)] == ["reference solver"]
