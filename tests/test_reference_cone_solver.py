"""MuJoCo's elliptic-cone primal problem on a point mass, against hand-solved closed forms.

One contact, rows = the identity (normal z, tangents x, y), M = m I: the problem separates and
each zone has a closed-form solution (derivations in each test).
"""

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ddxval.reference.cone_solver import BOTTOM, MIDDLE, TOP, solve_cone_problem

MASS = 2.0
ROWS = np.eye(3)[None, :, :]  # (normal, tangent 1, tangent 2) = (z, x, y)


def solve(a0, aref, r_normal, impratio, mu):
    return solve_cone_problem(
        np.asarray(a0, float), MASS * np.eye(3), ROWS, np.asarray(aref, float)[None, :],
        np.array([r_normal]), impratio, mu,
    )  # fmt: skip


def test_bottom_zone_is_a_damper_per_row() -> None:
    # Inside the cone m (a - a0) = f = -D (a - aref) row by row: a = (m a0 + D aref) / (m + D).
    a0, aref, r = np.array([0.1, 0.0, -9.81]), np.array([0.0, 0.05, 20.0]), 0.05
    d = np.array([1 / r, 1 / r, 1 / r])
    expected = (MASS * a0 + d * aref) / (MASS + d)
    solution = solve(a0[[2, 0, 1]], aref[[2, 0, 1]], r, 1.0, 0.6)
    assert solution.zone[0] == BOTTOM
    assert np.allclose(solution.acceleration, expected[[2, 0, 1]], rtol=1e-13)


def test_top_zone_leaves_the_motion_free() -> None:
    # aref_n far below a0_n: the contact separates (jar_n > mu |jar_t|), no force, a = a0.
    solution = solve([-9.81, 1.0, 0.0], [-100.0, 0.0, 0.0], 0.05, 1.0, 0.3)
    assert solution.zone[0] == TOP
    assert np.array_equal(solution.force, np.zeros((1, 3)))
    assert np.allclose(solution.acceleration, [-9.81, 1.0, 0.0])


@settings(max_examples=40, deadline=None)
@given(
    mu=st.floats(0.05, 1.0),
    impratio=st.sampled_from([1.0, 2.0, 10.0]),
    slide=st.floats(5.0, 50.0),
    angle=st.floats(0.0, 2 * math.pi),
)
def test_middle_zone_closed_form(mu: float, impratio: float, slide: float, angle: float) -> None:
    # Sliding: with b = a0 - aref, jar = b + f/m and f_t antiparallel to b_t, so
    # jar_n = b_n + f_n/m, |jar_t| = |b_t| - mu f_n / m. The middle-zone force
    # f_n = C (mu |jar_t| - jar_n), C = D / (1 + mu^2/impratio), gives
    # f_n = C (mu |b_t| - b_n) / (1 + C (1 + mu^2) / m), |f_t| = mu f_n.
    r = 0.05
    a0 = np.array([-9.81, 0.0, 0.0])
    aref = np.array([0.0, -slide * math.cos(angle), -slide * math.sin(angle)])
    b = a0 - aref
    c = (1 / r) / (1 + mu * mu / impratio)
    fn = c * (mu * math.hypot(b[1], b[2]) - b[0]) / (1 + c * (1 + mu * mu) / MASS)
    jar_n, jar_t = b[0] + fn / MASS, math.hypot(b[1], b[2]) - mu * fn / MASS
    assume(jar_t > 0 and jar_n < mu * jar_t and mu * mu / impratio * jar_n + mu * jar_t > 0)
    solution = solve(a0, aref, r, impratio, mu)
    assert solution.zone[0] == MIDDLE
    f = solution.force[0]
    assert f[0] == pytest.approx(fn, rel=1e-11)
    assert math.hypot(f[1], f[2]) == pytest.approx(mu * fn, rel=1e-11)
    assert np.allclose(f[1:] / math.hypot(f[1], f[2]), -b[1:] / math.hypot(b[1], b[2]))
    assert np.allclose(solution.acceleration, a0 + f / MASS, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("cone", ["elliptic", "pyramidal"])
@pytest.mark.parametrize("normal_dynamics", [True, False])
def test_the_robots_inside_cone_closed_form_is_the_primal_minimiser(normal_dynamics,
                                                                    cone) -> None:  # fmt: skip
    # reference.cone solves the bottom zone by eliminating the wheels (scalar closed form);
    # wherever it claims the inside of the cone, its Newton solve (reference.robot_cone_solver,
    # itself checked against this module's generic solver) must agree.
    from ddxval.parameters import PAPER_PARAMETERS
    from ddxval.reference.cone import ConeLaw, ConeModel
    from ddxval.soft_contact import SoftConstraint

    constraint = SoftConstraint(impratio=2.0, cone=cone)
    model = ConeModel(ConeLaw(PAPER_PARAMETERS, constraint, normal_dynamics, 1e-4),
                      lambda t: 0.0, lambda t: 0.0)  # fmt: skip
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(200):
        a0 = [0.0, 0.0, -9.81 if normal_dynamics else 0.0, 0.0, *rng.normal(0, 20, 2).tolist()]
        v, u, omega = rng.normal(0, 0.5), rng.normal(0, 0.01), rng.normal(0, 1.0)
        args = (a0, rng.uniform(0, 4e-4), v, u, omega, *rng.normal(v / 0.05, 0.3, 2).tolist(),
                rng.normal(0, 0.002), rng.uniform(-math.pi, math.pi))  # fmt: skip
        fast = model._solve_uncached(*args)
        closed_form = model._inside_cone
        model._inside_cone = lambda *a: None  # type: ignore[method-assign]
        generic = model._solve_uncached(*args)
        model._inside_cone = closed_form  # type: ignore[method-assign]
        assert np.allclose(fast[0], generic[0], rtol=1e-12, atol=1e-12)
        assert np.allclose(fast[1], generic[1], rtol=1e-12, atol=1e-10)
        compared += 1
    assert compared == 200


def solve_pyramid(a0, aref, r_normal, impratio, mu):
    return solve_cone_problem(
        np.asarray(a0, float), MASS * np.eye(3), ROWS, np.asarray(aref, float)[None, :],
        np.array([r_normal]), impratio, mu, cone="pyramidal",
    )  # fmt: skip


def test_pyramid_inside_every_edge_is_a_damper() -> None:
    # Every edge active: f = sum_e D (-jar_e) (1, +-mu g_k) with jar_e = jar_n +- mu jar_tk, so
    # f_n = -4 D jar_n, f_tk = -2 mu^2 D jar_tk, D = 1 / R_e, R_e = 2 mu^2/impratio (1 + mu^2) R:
    # each row a damper, a = (m a0 + W aref) / (m + W) with W = (4 D, 2 mu^2 D, 2 mu^2 D).
    mu, r, impratio = 0.6, 0.05, 2.0
    d = 1 / (2 * mu**2 / impratio * (1 + mu**2) * r)
    a0, aref = np.array([-9.81, 0.01, -0.02]), np.array([20.0, 0.0, 0.0])
    w = np.array([4 * d, 2 * mu**2 * d, 2 * mu**2 * d])
    solution = solve_pyramid(a0, aref, r, impratio, mu)
    assert solution.zone[0] == BOTTOM
    assert np.allclose(solution.acceleration, (MASS * a0 + w * aref) / (MASS + w), rtol=1e-13)


@settings(max_examples=40, deadline=None)
@given(mu=st.floats(0.05, 1.0), first=st.floats(5.0, 50.0), second=st.floats(-50.0, 50.0))
def test_pyramid_face_closed_form(mu: float, first: float, second: float) -> None:
    # Sliding with b = a0 - aref, b_t = (first, second): the edges opposing the slide, e_k =
    # jar_n - mu |jar_tk|, push p_k = -D e_k along (1, -mu sign(b_tk)) (the others slack), and
    # jar = b + f / m. With c_k = b_n - mu |b_tk| and s = p_1 + p_2 (the normal force):
    # p_k (1 + D mu^2 / m) = -D (c_k + s / m), so s = -D (c_1 + c_2) / (1 + D mu^2 / m + 2 D / m)
    # and |f_t1| + |f_t2| = mu s: the pyramid's face. Where one |b_tk| is too small for its edge
    # to push (p_k <= 0) that edge is slack too: p_k = 0 and s = p_other = -D c / (1 + D (1 +
    # mu^2) / m).
    r, impratio = 0.05, 1.0
    d = 1 / (2 * mu**2 / impratio * (1 + mu**2) * r)
    a0, aref = np.array([-9.81, 0.0, 0.0]), np.array([0.0, -first, -second])
    b = a0 - aref
    c = [b[0] - mu * abs(b[1]), b[0] - mu * abs(b[2])]
    s = -d * (c[0] + c[1]) / (1 + d * mu**2 / MASS + 2 * d / MASS)
    pushes = [-d * (ck + s / MASS) / (1 + d * mu**2 / MASS) for ck in c]
    for k in (0, 1):
        if pushes[1 - k] <= 0:  # only edge k pushes
            pushes = [0.0, 0.0]
            pushes[k] = s = -d * c[k] / (1 + d * (1 + mu**2) / MASS)
    force = np.array([s, -mu * np.sign(b[1]) * pushes[0], -mu * np.sign(b[2]) * pushes[1]])
    jar = b + force / MASS
    assume(s > 0 and jar[0] > 0)  # lifting: the edges along the slide are slack
    for k, push in zip((1, 2), pushes, strict=True):  # and a slack opposing edge is slack
        assume(push > 0 or jar[0] - mu * abs(jar[k]) >= 0)
    assume(min(pushes) == 0 or min(pushes) > 1e-9 * s)  # off the kink between the cases
    solution = solve_pyramid(a0, aref, r, impratio, mu)
    assert solution.zone[0] == MIDDLE
    assert np.allclose(solution.force[0], force, rtol=1e-10, atol=1e-10 * s)
    f = solution.force[0]
    assert abs(f[1]) + abs(f[2]) == pytest.approx(mu * f[0], rel=1e-10)
