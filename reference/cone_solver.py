"""MuJoCo's elliptic-cone contact problem for condim-3 contacts, solved exactly (Newton).

Given the unconstrained accelerations ``a0`` (M a0 = the smooth forces), the mass matrix M, and
k contacts with rows J (normal, tangent 1, tangent 2 each), reference accelerations aref and
regularisers R (normal R_n; tangential R_t = R_n / impratio), MuJoCo's accelerations minimise
the convex primal cost (``engine_solver.c``, the Newton solver's cost; ``mj_constraintUpdate_impl``
in ``engine_core_constraint.c`` for s)

    c(a) = 1/2 (a - a0)^T M (a - a0) + sum_c s_c(J_c a - aref_c),

with, per contact, jar = (jar_n, jar_t) = J_c a - aref_c, D = 1/R, friction coefficient mu_f
and the regularised cone's mu = mu_f sqrt(R_t / R_n) = mu_f / sqrt(impratio)
(``mj_makeImpedance``), and t = |jar_t|:

- top zone, jar_n >= mu_f t: s = 0 (the contact separates; no force);
- bottom zone, mu^2 jar_n + mu_f t <= 0: s = 1/2 (D_n jar_n^2 + D_t t^2) (inside the cone:
  every row its own damper-spring, f = -D jar);
- middle zone otherwise (sliding on the cone's surface): MuJoCo maps jar to U = (mu jar_n,
  mu_f jar_t), N = U_0, T = |U_t| and takes s = 1/2 Dm (N - mu T)^2 with
  Dm = D_n / (mu^2 (1 + mu^2)); in jar terms s = 1/2 C e^2 with C = D_n / (1 + mu^2) and
  e = jar_n - mu_f t, so the force f = -ds/djar is

      f_n = -C e = (mu_f t - jar_n) / (R_n (1 + mu^2)),   f_t = -mu_f f_n jar_t / t,

  on the cone |f_t| = mu_f f_n. The zones meet with equal forces (s is C^1 and convex).

The gradient of c is M (a - a0) - J^T f(jar), its Hessian M + J^T H_s J with H_s = 0 (top),
diag(D_n, D_t, D_t) (bottom) and, in the middle zone, with j = jar_t / t,
[[C, -C mu_f j^T], [-C mu_f j, C mu_f^2 j j^T - C e mu_f (I - j j^T) / t]] (positive
semidefinite: e < 0 there). Newton's method with a backtracking line search on c converges to
the unique minimiser; it ends when the gradient reaches round-off (or, once the cost is too flat
to tell steps apart, when a step no longer shrinks the gradient: its round-off floor), and
``ConeSolveError`` is raised if it does not within ``MAX_ITERATIONS``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
MAX_ITERATIONS = 60
GRADIENT_ROUNDOFF = 1e-14
"""Newton stops when the gradient is this small against the forces it balances (round-off)."""
COST_ROUNDOFF = 1e-12
"""Below this relative decrease the cost cannot tell steps apart; the gradient's norm does."""


class ConeSolveError(RuntimeError):
    """Newton's method did not converge on the contact problem."""


TOP, BOTTOM, MIDDLE = 0, 1, 2
ZONE_NAMES = ("top", "bottom", "middle")


@dataclass(frozen=True)
class ConeSolution:
    """The minimiser of the primal problem.

    Attributes:
        acceleration: a, shape (n,).
        force: contact forces, shape (k, 3) (normal, tangent 1, tangent 2).
        zone: each contact's zone, shape (k,): TOP, BOTTOM or MIDDLE.
        iterations: Newton iterations taken.
    """

    acceleration: Array
    force: Array
    zone: NDArray[np.int64]
    iterations: int


def _zones_and_forces(
    jar: Array, d_normal: Array, d_tangent: Array, mu_f: float, mu: float
) -> tuple[NDArray[np.int64], Array, float, list[float], list[float]]:
    """Per contact: zone, force f = -ds/djar, the summed cost s, the middle zone's e and t
    (scalar arithmetic: the contacts are few and numpy's overhead would dominate)."""
    k = len(jar)
    zone = np.empty(k, dtype=np.int64)
    force = np.zeros((k, 3))
    cost = 0.0
    es: list[float] = []
    ts: list[float] = []
    for c in range(k):
        jn, j1, j2 = float(jar[c, 0]), float(jar[c, 1]), float(jar[c, 2])
        t = math.hypot(j1, j2)
        e = jn - mu_f * t
        es.append(e)
        ts.append(t)
        if e >= 0.0:
            zone[c] = TOP
        elif mu * mu * jn + mu_f * t <= 0.0:
            zone[c] = BOTTOM
            dn, dt = float(d_normal[c]), float(d_tangent[c])
            force[c, 0], force[c, 1], force[c, 2] = -dn * jn, -dt * j1, -dt * j2
            cost += 0.5 * (dn * jn * jn + dt * t * t)
        else:
            zone[c] = MIDDLE
            cm = float(d_normal[c]) / (1.0 + mu * mu)
            fn = -cm * e
            force[c, 0], force[c, 1], force[c, 2] = fn, -mu_f * fn * j1 / t, -mu_f * fn * j2 / t
            cost += 0.5 * cm * e * e
    return zone, force, cost, es, ts


def solve_cone_problem(
    a0: Array,
    mass: Array,
    jacobian: Array,
    aref: Array,
    r_normal: Array,
    impratio: float,
    friction: float,
    start: Array | None = None,
    try_inside: bool = True,
) -> ConeSolution:
    """The accelerations minimising MuJoCo's primal cost (module docstring).

    Args:
        a0: unconstrained accelerations, shape (n,).
        mass: the mass matrix M, shape (n, n), symmetric positive definite.
        jacobian: contact rows, shape (k, 3, n) (normal, tangent 1, tangent 2).
        aref: reference accelerations, shape (k, 3).
        r_normal: each contact's normal regulariser R_n, shape (k,) (R_t = R_n / impratio).
        impratio: MuJoCo's impratio.
        friction: the contacts' friction coefficient mu_f (> 0).
        start: a first guess of the accelerations (e.g. the previous solution).
        try_inside: first try the inside of the cone (every contact in the bottom zone: one
            linear solve); a caller that has ruled it out skips it.
    """
    d_normal = 1.0 / r_normal
    d_tangent = impratio * d_normal
    mu_f = friction
    mu = friction / np.sqrt(impratio)
    if try_inside:
        inside = _inside_cone(a0, mass, jacobian, aref, d_normal, d_tangent, mu_f, mu)
        if inside is not None:
            return inside
    return _newton(a0.copy() if start is None else start.copy(), a0, mass, jacobian, aref,
                   d_normal, d_tangent, mu_f, mu)  # fmt: skip


def _newton(
    a: Array, a0: Array, mass: Array, jacobian: Array, aref: Array, d_normal: Array,
    d_tangent: Array, mu_f: float, mu: float,
) -> ConeSolution:  # fmt: skip
    """Newton's method from ``a`` with a backtracking line search (module docstring)."""
    k, _, n = jacobian.shape
    rows = jacobian.reshape(3 * k, n)

    def cost_of(acc: Array) -> tuple[float, Array, Array, Array, Array, Array]:
        jar = (rows @ acc).reshape(k, 3) - aref
        zone, force, s, e, t = _zones_and_forces(jar, d_normal, d_tangent, mu_f, mu)
        da = acc - a0
        return 0.5 * float(da @ mass @ da) + s, jar, zone, force, e, t

    cost, jar, zone, force, e, t = cost_of(a)
    gradient = mass @ (a - a0) - rows.T @ force.reshape(-1)
    inertial = mass @ a0
    floor = math.sqrt(float(inertial @ inertial))
    for iteration in range(MAX_ITERATIONS):
        size = math.sqrt(float(gradient @ gradient))
        push, pull = mass @ (a - a0), rows.T @ force.reshape(-1)
        scale = math.sqrt(float(push @ push)) + math.sqrt(float(pull @ pull)) + floor
        if size <= GRADIENT_ROUNDOFF * scale:
            return ConeSolution(a, force, zone, iteration)
        hessian = mass.copy()
        for c in range(k):
            block = _zone_hessian(zone[c], jar[c], e[c], t[c], d_normal[c], d_tangent[c], mu_f, mu)
            if block is not None:
                hessian += jacobian[c].T @ block @ jacobian[c]
        step = -np.linalg.solve(hessian, gradient)
        decrement = float(-gradient @ step)
        length = 1.0
        while True:
            trial = a + length * step
            trial_cost, trial_jar, trial_zone, trial_force, trial_e, trial_t = cost_of(trial)
            trial_gradient = mass @ (trial - a0) - rows.T @ trial_force.reshape(-1)
            if decrement <= COST_ROUNDOFF * (abs(cost) + 1e-300):
                # The cost is flat to round-off: Newton's own progress decides, and a step
                # that no longer shrinks the gradient means its round-off floor is reached.
                if math.sqrt(float(trial_gradient @ trial_gradient)) < size:
                    break
                return ConeSolution(a, force, zone, iteration)
            if trial_cost <= cost - 1e-4 * length * decrement:
                break  # Armijo's sufficient decrease
            length *= 0.5
            if length < 1e-12:
                return ConeSolution(a, force, zone, iteration)  # round-off floor reached
        a, cost, jar, zone, force, e, t, gradient = (
            trial, trial_cost, trial_jar, trial_zone, trial_force, trial_e, trial_t,
            trial_gradient,
        )  # fmt: skip
    raise ConeSolveError(
        f"elliptic-cone contact problem: Newton did not converge in {MAX_ITERATIONS} iterations "
        f"(zones {[ZONE_NAMES[z] for z in zone]})"
    )


def _inside_cone(
    a0: Array, mass: Array, jacobian: Array, aref: Array, d_normal: Array, d_tangent: Array,
    mu_f: float, mu: float,
) -> ConeSolution | None:
    """The solution if every contact is in the bottom zone (one linear solve of the quadratic
    cost's stationarity, (M + J^T D J) a = M a0 + J^T D aref), else None."""
    k = len(jacobian)
    weights = np.empty((k, 3))
    weights[:, 0] = d_normal
    weights[:, 1:] = d_tangent[:, None]
    rows = jacobian.reshape(3 * k, -1)
    weighted = rows.T * weights.reshape(-1)
    a = np.linalg.solve(mass + weighted @ rows, mass @ a0 + weighted @ aref.reshape(-1))
    jar = (rows @ a).reshape(k, 3) - aref
    zone, force, _, _, _ = _zones_and_forces(jar, d_normal, d_tangent, mu_f, mu)
    if np.all(zone == BOTTOM):
        return ConeSolution(a, force, zone, 0)
    return None


def _zone_hessian(
    zone: int, jar: Array, e: float, t: float, dn: float, dt: float, mu_f: float, mu: float
) -> Array | None:
    """d^2 s / d jar^2 of one contact in its zone (module docstring); None in the top zone."""
    if zone == TOP:
        return None
    if zone == BOTTOM:
        return np.diag([dn, dt, dt])
    c = dn / (1.0 + mu * mu)
    j1, j2 = float(jar[1]) / t, float(jar[2]) / t
    along = c * mu_f * mu_f  # on j j^T
    across = -c * e * mu_f / t  # on I - j j^T
    return np.array([
        [c, -c * mu_f * j1, -c * mu_f * j2],
        [-c * mu_f * j1, along * j1 * j1 + across * (1.0 - j1 * j1),
         (along - across) * j1 * j2],
        [-c * mu_f * j2, (along - across) * j1 * j2,
         along * j2 * j2 + across * (1.0 - j2 * j2)],
    ])  # fmt: skip
