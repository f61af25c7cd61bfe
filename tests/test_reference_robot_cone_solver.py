"""The robot's specialised cone solver against the generic one and the cone's own conditions.

``reference.robot_cone_solver`` solves the same primal problem as ``reference.cone_solver``
(tested against hand-solved closed forms) on the robot's sparse rows in plain floats; both are
minimisers of one strictly convex cost, so they must agree to round-off in every zone. Beyond
the agreement, the minimiser's own optimality: the force is on or inside the cone (|f_t| <=
mu_f f_n, equality while sliding), and M (a - a0) = J^T f (the gradient vanishes).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.cone_solver import BOTTOM, MIDDLE, TOP, ConeSolveError, solve_cone_problem
from ddxval.reference.robot_cone_solver import SIDE_SIGNS, RobotConeProblem, solve_robot_cone
from ddxval.soft_contact import frame_tangents

P = PAPER_PARAMETERS
MASS = [P.mass_kg, P.mass_kg, P.mass_kg, P.yaw_inertia_kg_m2, P.rotor_inertia_kg_m2,
        P.rotor_inertia_kg_m2]  # fmt: skip


def generic_rows(problem: RobotConeProblem) -> tuple[np.ndarray, np.ndarray]:
    """The rows J (2, 3, 6) and aref (2, 3) of ``reference.cone``'s docstring, written out."""
    jac = np.zeros((2, 3, 6))
    aref = np.empty((2, 3))
    for j, s in enumerate(SIDE_SIGNS):
        jac[j, 0, 2] = 1.0 if problem.normal_rows else 0.0
        jac[j, 1, [0, 3, 4 + j]] = 1.0, -s * problem.arm_m, -problem.rho_m
        jac[j, 2, 1] = 1.0
        aref[j] = problem.aref_normal, problem.aref_forward[j], problem.aref_lateral
    return jac, aref


def robot_problem(wheels, forward, lateral, normal, r_normal, impratio, mu_f,
                  normal_rows) -> RobotConeProblem:  # fmt: skip
    return RobotConeProblem(
        a0=[0.0, 0.0, -P.gravity_m_s2 if normal_rows else 0.0, 0.0, *wheels], mass=MASS,
        arm_m=P.half_axle_m, rho_m=P.wheel_radius_m - 1e-4, normal_rows=normal_rows,
        aref_normal=normal, aref_forward=forward, aref_lateral=lateral, d_normal=1.0 / r_normal,
        d_tangent=impratio / r_normal, mu_f=mu_f, mu=mu_f / math.sqrt(impratio),
    )  # fmt: skip


def check_against_generic(problem: RobotConeProblem) -> tuple[int, int]:
    """Assert agreement and optimality (module docstring); the zones found."""
    a0, mass = np.array(problem.a0), np.diag(MASS)
    jac, aref = generic_rows(problem)
    impratio = problem.d_tangent / problem.d_normal
    r_normal = 1.0 / problem.d_normal
    try:  # Newton from a0, as the cone law calls it once its inside-cone closed form failed
        generic = solve_cone_problem(a0, mass, jac, aref, np.array([r_normal, r_normal]),
                                     impratio, problem.mu_f, try_inside=False)  # fmt: skip
    except ConeSolveError:
        assume(False)  # the generic Newton's own limit: nothing to compare
    fast = solve_robot_cone(problem, problem.a0)
    assert tuple(fast.zone) == tuple(generic.zone)
    # Force scale of the problem (floored: a problem of zero forces has nothing to resolve).
    scale = max(np.abs(mass @ a0).max() + np.abs(generic.force).max(), 1e-9)
    a, f = np.array(fast.acceleration), np.array(fast.force)
    assert np.allclose(mass @ a, mass @ generic.acceleration, rtol=0, atol=1e-11 * scale)
    assert np.allclose(f, generic.force, rtol=0, atol=1e-11 * scale)
    balance = mass @ (a - a0) - np.einsum("kri,kr->i", jac, f)  # the gradient vanishes
    assert np.abs(balance).max() <= 1e-11 * scale
    for zone, (fn, ft, fl) in zip(fast.zone, fast.force, strict=True):
        assert math.hypot(ft, fl) <= problem.mu_f * fn + 1e-11 * scale
        if zone == MIDDLE:  # sliding: on the cone's surface
            assert math.hypot(ft, fl) == pytest.approx(problem.mu_f * fn, abs=1e-10 * scale)
        if zone == TOP:  # separated: no force
            assert (fn, ft, fl) == (0.0, 0.0, 0.0)
    return fast.zone


@settings(max_examples=150, deadline=None)
@given(
    wheels=st.tuples(st.floats(-400.0, 400.0), st.floats(-400.0, 400.0)),
    forward=st.tuples(st.floats(-60.0, 60.0), st.floats(-60.0, 60.0)),
    lateral=st.floats(-5.0, 5.0),
    normal=st.floats(-20.0, 40.0),
    r_normal=st.floats(1e-3, 0.2),
    impratio=st.sampled_from([1.0, 2.0, 10.0]),
    mu_f=st.floats(0.05, 1.0),
    normal_rows=st.booleans(),
)
# Its gradient's round-off floor sits just above 1e-14 of the forces: the step that cannot
# shrink it any more must end the iteration (it once ran to MAX_ITERATIONS, accepting steps
# of no decrease).
@example(wheels=(3.0, 0.0), forward=(2.5, 0.0), lateral=0.0, normal=1.0, r_normal=0.001,
         impratio=1.0, mu_f=1.0, normal_rows=False)  # fmt: skip
def test_specialised_and_generic_solvers_agree(wheels, forward, lateral, normal, r_normal,
                                               impratio, mu_f, normal_rows) -> None:  # fmt: skip
    check_against_generic(robot_problem(wheels, forward, lateral, normal, r_normal, impratio,
                                        mu_f, normal_rows))  # fmt: skip


@pytest.mark.parametrize(
    ("wheels", "normal", "zones"),
    [
        # Small wheel torques, the floor pushing up (aref_n = 20 > a0_z = -g): inside the cone.
        ((1.0, -1.0), 20.0, (BOTTOM, BOTTOM)),
        # Wheel accelerations of 400 rad/s^2 at mu 0.1 ask rho a0_w ~ 20 m/s^2 of the contact
        # point, far more than mu_f f_n / m can give: both slide on the cone.
        ((400.0, -400.0), 20.0, (MIDDLE, MIDDLE)),
        # aref_n = -50 m/s^2 below free fall (a0_z = -g): the floor pulls away, no force.
        ((1.0, -1.0), -50.0, (TOP, TOP)),
    ],
)
def test_each_zone_agrees(wheels, normal, zones) -> None:
    problem = robot_problem(wheels, (0.0, 0.0), 0.1, normal, 0.02, 1.0, 0.1, True)
    assert tuple(check_against_generic(problem)) == zones


def check_pyramid_against_generic(problem: RobotConeProblem, r_normal: float,
                                  impratio: float) -> tuple[int, int]:  # fmt: skip
    """The pyramid's specialised solve against the generic one, whose rows are the contact
    frame's: J_tk = t_kf J_f + t_kl J_l (the frame's tangents in the chassis' axes), aref
    likewise; its forces (f_n, f_t1, f_t2) back in the chassis' axes, f_f = t1f f_t1 + t2f f_t2,
    f_l = t1l f_t1 + t2l f_t2; and the pyramid's own conditions: every edge's push >= 0 so
    |f_t1| + |f_t2| <= mu f_n, with equality where only opposing edges push."""
    a0, mass = np.array(problem.a0), np.diag(MASS)
    jac, aref = generic_rows(problem)
    rotation = np.array([[1.0, 0.0, 0.0], [0.0, *problem.frame[0]], [0.0, *problem.frame[1]]])
    frame_jac = np.einsum("rs,ksi->kri", rotation, jac)
    frame_aref = aref @ rotation.T
    try:
        generic = solve_cone_problem(a0, mass, frame_jac, frame_aref, np.array([r_normal] * 2),
                                     impratio, problem.mu_f, try_inside=False, cone="pyramidal")
    except ConeSolveError:
        assume(False)
    fast = solve_robot_cone(problem, problem.a0)
    scale = max(np.abs(mass @ a0).max() + np.abs(generic.force).max(), 1e-9)
    for ours, theirs, force in zip(fast.zone, generic.zone, generic.force, strict=True):
        # a contact without force is in every zone at once (its edges neither push nor
        # separate: a forward acceleration of 1e-219 on an unloaded wheel), else one
        assert ours == theirs or np.abs(force).max() <= 1e-11 * scale
    a, f = np.array(fast.acceleration), np.array(fast.force)
    assert np.allclose(mass @ a, mass @ generic.acceleration, rtol=0, atol=1e-11 * scale)
    assert np.allclose(f, generic.force @ rotation, rtol=0, atol=1e-11 * scale)
    for fn, f1, f2 in generic.force:
        assert abs(f1) + abs(f2) <= problem.mu_f * fn + 1e-11 * scale
    return fast.zone


@settings(max_examples=150, deadline=None)
@given(
    wheels=st.tuples(st.floats(-400.0, 400.0), st.floats(-400.0, 400.0)),
    forward=st.tuples(st.floats(-60.0, 60.0), st.floats(-60.0, 60.0)),
    lateral=st.floats(-5.0, 5.0),
    normal=st.floats(-20.0, 40.0),
    r_normal=st.floats(1e-3, 0.2),
    impratio=st.sampled_from([1.0, 2.0]),
    mu_f=st.floats(0.05, 1.0),
    heading=st.floats(-math.pi, math.pi),
    normal_rows=st.booleans(),
)
@example(wheels=(0.0, 0.0), forward=(0.0, 1.0236255557180708e-219), lateral=0.0, normal=0.0,
         r_normal=0.125, impratio=1.0, mu_f=1.0, heading=0.0,
         normal_rows=False)  # an unloaded wheel: its zone is any  # fmt: skip
def test_specialised_and_generic_pyramids_agree(wheels, forward, lateral, normal, r_normal,
                                                impratio, mu_f, heading,
                                                normal_rows) -> None:  # fmt: skip
    edge = 2 * mu_f**2 / impratio * (1 + mu_f**2) * r_normal
    problem = robot_problem(wheels, forward, lateral, normal, r_normal, impratio, mu_f,
                            normal_rows)._replace(
        frame=frame_tangents(math.cos(heading), math.sin(heading)), d_edge=1 / edge)
    check_pyramid_against_generic(problem, r_normal, impratio)
