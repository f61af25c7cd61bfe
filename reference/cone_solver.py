"""MuJoCo's contact problem for condim-3 contacts on its elliptic or pyramidal cone, solved
exactly (Newton).

Given the unconstrained accelerations ``a0`` (M a0 = the smooth forces), the mass matrix M, and
k contacts with rows J (normal, tangent 1, tangent 2 each), reference accelerations aref and
regularisers R (normal R_n; tangential R_t = R_n / impratio), MuJoCo's accelerations minimise
the convex primal cost (``engine_solver.c``, the Newton solver's cost; ``mj_constraintUpdate_impl``
in ``engine_core_constraint.c`` for s)

    c(a) = 1/2 (a - a0)^T M (a - a0) + sum_c s_c(J_c a - aref_c),

with, per contact of the elliptic cone, jar = (jar_n, jar_t) = J_c a - aref_c, D = 1/R,
friction coefficient mu_f and the regularised cone's mu = mu_f sqrt(R_t / R_n) =
mu_f / sqrt(impratio) (``mj_makeImpedance``), and t = |jar_t|:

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
semidefinite: e < 0 there).

The pyramidal cone (``PyramidalCone``; derived in ``ddxval.soft_contact``'s module docstring)
has per contact four edges jar_e = jar_n +- mu_f jar_tk, each its own unilateral row of cost
1/2 D_e min(0, jar_e)^2: piecewise quadratic, its Hessian D_e g_e g_e^T summed over the active
edges, g_e = (1, +-mu_f, 0) or (1, 0, +-mu_f); its tangents are the rows' (the contact frame's).

Newton's method with a backtracking line search on c converges to
the unique minimiser; it ends when the gradient reaches round-off (or, once the cost is too flat
to tell steps apart, when a step no longer shrinks the gradient: its round-off floor), and
``ConeSolveError`` is raised if it does not within ``MAX_ITERATIONS``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ddxval.soft_contact import Cone

Array = NDArray[np.float64]
MAX_ITERATIONS = 60
GRADIENT_ROUNDOFF = 1e-14
"""Newton stops when the gradient is this small against the forces it balances (round-off)."""
COST_ROUNDOFF = 1e-12
"""Below this relative decrease the cost cannot tell steps apart; the gradient's norm does ..."""
FLAT_PROGRESS = 0.5
"""... a step there counting as progress only if it shrinks the gradient by this factor at least
(Newton's quadratic convergence does far more; at the gradient's round-off floor it creeps, by
parts in 1e8 a step on a pyramid's edges, and would run to ``MAX_ITERATIONS``)."""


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


class EllipticCone:
    """The elliptic cone's cost per contact (module docstring), D_n = 1/R_n, D_t = impratio D_n.

    ``forces`` (scalar arithmetic: the contacts are few and numpy's overhead would dominate)
    gives each contact's zone and force f = -ds/djar and the summed cost s; ``hessian`` one
    contact's d^2 s / djar^2 in its zone (None in the top zone); ``inside_weights`` the rows'
    weights where every contact is inside (the bottom zone: f = -weight jar row by row)."""

    def __init__(self, r_normal: Array, impratio: float, mu_f: float) -> None:
        self.d_normal = 1.0 / r_normal
        self.d_tangent = impratio * self.d_normal
        self.mu_f, self.mu = mu_f, mu_f / math.sqrt(impratio)

    def forces(self, jar: Array) -> tuple[NDArray[np.int64], Array, float]:
        k = len(jar)
        zone = np.empty(k, dtype=np.int64)
        force = np.zeros((k, 3))
        cost = 0.0
        mu_f, mu = self.mu_f, self.mu
        for c in range(k):
            jn, j1, j2 = float(jar[c, 0]), float(jar[c, 1]), float(jar[c, 2])
            t = math.hypot(j1, j2)
            e = jn - mu_f * t
            if e >= 0.0:
                zone[c] = TOP
            elif mu * mu * jn + mu_f * t <= 0.0:
                zone[c] = BOTTOM
                dn, dt = float(self.d_normal[c]), float(self.d_tangent[c])
                force[c, 0], force[c, 1], force[c, 2] = -dn * jn, -dt * j1, -dt * j2
                cost += 0.5 * (dn * jn * jn + dt * t * t)
            else:
                zone[c] = MIDDLE
                cm = float(self.d_normal[c]) / (1.0 + mu * mu)
                fn = -cm * e
                force[c, 0], force[c, 1], force[c, 2] = fn, -mu_f * fn * j1 / t, -mu_f * fn * j2 / t
                cost += 0.5 * cm * e * e
        return zone, force, cost

    def hessian(self, zone: int, jar: Array, c: int) -> Array | None:
        if zone == TOP:
            return None
        dn, dt = float(self.d_normal[c]), float(self.d_tangent[c])
        if zone == BOTTOM:
            return np.diag([dn, dt, dt])
        mu_f, mu = self.mu_f, self.mu
        t = math.hypot(float(jar[1]), float(jar[2]))
        e = float(jar[0]) - mu_f * t
        cm = dn / (1.0 + mu * mu)
        j1, j2 = float(jar[1]) / t, float(jar[2]) / t
        along = cm * mu_f * mu_f  # on j j^T
        across = -cm * e * mu_f / t  # on I - j j^T
        return np.array([
            [cm, -cm * mu_f * j1, -cm * mu_f * j2],
            [-cm * mu_f * j1, along * j1 * j1 + across * (1.0 - j1 * j1),
             (along - across) * j1 * j2],
            [-cm * mu_f * j2, (along - across) * j1 * j2,
             along * j2 * j2 + across * (1.0 - j2 * j2)],
        ])  # fmt: skip

    def inside_weights(self) -> Array:
        return np.stack([self.d_normal, self.d_tangent, self.d_tangent], axis=1)


PYRAMID_EDGES = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0))
"""A condim-3 pyramid's edges J_n + mu (s1 J_t1 + s2 J_t2), as (s1, s2)."""


class PyramidalCone:
    """The pyramidal cone's cost per contact (``ddxval.soft_contact``'s module docstring): the
    four edges jar_e = jar_n + mu (s1 jar_t1 + s2 jar_t2) of ``PYRAMID_EDGES``, each
    s_e = 1/2 D min(0, jar_e)^2 with D = 1/R_e, R_e = 2 mu^2 / impratio (1 + mu^2) R_n; the
    contact's force f = -ds/djar = sum_e D max(0, -jar_e) (1, mu s1, mu s2). Zones: top no edge
    active, bottom all four (inside the cone: f = -(4 D, 2 mu^2 D, 2 mu^2 D) jar row by row),
    middle some. Methods as ``EllipticCone``'s."""

    def __init__(self, r_normal: Array, impratio: float, mu_f: float) -> None:
        self.d_edge = 1.0 / (2.0 * mu_f * mu_f / impratio * (1.0 + mu_f * mu_f) * r_normal)
        self.mu_f = mu_f

    def forces(self, jar: Array) -> tuple[NDArray[np.int64], Array, float]:
        k = len(jar)
        zone = np.empty(k, dtype=np.int64)
        force = np.zeros((k, 3))
        cost, mu = 0.0, self.mu_f
        for c in range(k):
            jn, j1, j2 = float(jar[c, 0]), float(jar[c, 1]), float(jar[c, 2])
            d, active = float(self.d_edge[c]), 0
            for s1, s2 in PYRAMID_EDGES:
                edge = jn + mu * (s1 * j1 + s2 * j2)
                if edge < 0.0:
                    active += 1
                    push = -d * edge
                    force[c] += (push, mu * s1 * push, mu * s2 * push)
                    cost += 0.5 * d * edge * edge
            zone[c] = TOP if active == 0 else BOTTOM if active == len(PYRAMID_EDGES) else MIDDLE
        return zone, force, cost

    def hessian(self, zone: int, jar: Array, c: int) -> Array | None:
        if zone == TOP:
            return None
        jn, j1, j2, mu = float(jar[0]), float(jar[1]), float(jar[2]), self.mu_f
        block = np.zeros((3, 3))
        for s1, s2 in PYRAMID_EDGES:
            if jn + mu * (s1 * j1 + s2 * j2) < 0.0:
                row = np.array([1.0, mu * s1, mu * s2])
                block += float(self.d_edge[c]) * np.outer(row, row)
        return block

    def inside_weights(self) -> Array:
        tangent = 2.0 * self.mu_f * self.mu_f * self.d_edge
        return np.stack([len(PYRAMID_EDGES) * self.d_edge, tangent, tangent], axis=1)


ContactCost = EllipticCone | PyramidalCone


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
    cone: Cone = "elliptic",
) -> ConeSolution:
    """The accelerations minimising MuJoCo's primal cost (module docstring).

    Args:
        a0: unconstrained accelerations, shape (n,).
        mass: the mass matrix M, shape (n, n), symmetric positive definite.
        jacobian: contact rows, shape (k, 3, n) (normal, tangent 1, tangent 2: the contact
            frame's, whose tangents the pyramid's edges follow).
        aref: reference accelerations, shape (k, 3).
        r_normal: each contact's normal regulariser R_n = (1 - d)/d A, shape (k,) (the
            elliptic's rows: R_t = R_n / impratio; the pyramid's edges: ``PyramidalCone``).
        impratio: MuJoCo's impratio.
        friction: the contacts' friction coefficient mu_f (> 0).
        start: a first guess of the accelerations (e.g. the previous solution).
        try_inside: first try the inside of the cone (every contact in the bottom zone: one
            linear solve); a caller that has ruled it out skips it.
        cone: ``elliptic`` or ``pyramidal``.
    """
    law: ContactCost = (EllipticCone if cone == "elliptic" else PyramidalCone)(
        np.asarray(r_normal, dtype=float), impratio, friction
    )
    if try_inside:
        inside = _inside_cone(a0, mass, jacobian, aref, law)
        if inside is not None:
            return inside
    return _newton(a0.copy() if start is None else start.copy(), a0, mass, jacobian, aref, law)


def _newton(
    a: Array, a0: Array, mass: Array, jacobian: Array, aref: Array, law: ContactCost
) -> ConeSolution:
    """Newton's method from ``a`` with a backtracking line search (module docstring)."""
    k, _, n = jacobian.shape
    rows = jacobian.reshape(3 * k, n)

    def cost_of(acc: Array) -> tuple[float, Array, NDArray[np.int64], Array]:
        jar = (rows @ acc).reshape(k, 3) - aref
        zone, force, s = law.forces(jar)
        da = acc - a0
        return 0.5 * float(da @ mass @ da) + s, jar, zone, force

    cost, jar, zone, force = cost_of(a)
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
            block = law.hessian(int(zone[c]), jar[c], c)
            if block is not None:
                hessian += jacobian[c].T @ block @ jacobian[c]
        step = -np.linalg.solve(hessian, gradient)
        decrement = float(-gradient @ step)
        length = 1.0
        while True:
            trial = a + length * step
            trial_cost, trial_jar, trial_zone, trial_force = cost_of(trial)
            trial_gradient = mass @ (trial - a0) - rows.T @ trial_force.reshape(-1)
            if decrement <= COST_ROUNDOFF * (abs(cost) + 1e-300):
                # The cost is flat to round-off: Newton's own progress decides, and a step
                # that no longer shrinks the gradient means its round-off floor is reached.
                if math.sqrt(float(trial_gradient @ trial_gradient)) < FLAT_PROGRESS * size:
                    break
                return ConeSolution(a, force, zone, iteration)
            if trial_cost <= cost - 1e-4 * length * decrement:
                break  # Armijo's sufficient decrease
            length *= 0.5
            if length < 1e-12:
                return ConeSolution(a, force, zone, iteration)  # round-off floor reached
        a, cost, jar, zone, force, gradient = (
            trial, trial_cost, trial_jar, trial_zone, trial_force, trial_gradient
        )
    raise ConeSolveError(
        f"{type(law).__name__} contact problem: Newton did not converge in {MAX_ITERATIONS} "
        f"iterations (zones {[ZONE_NAMES[z] for z in zone]})"
    )


def _inside_cone(
    a0: Array, mass: Array, jacobian: Array, aref: Array, law: ContactCost
) -> ConeSolution | None:
    """The solution if every contact is in the bottom zone (one linear solve of the quadratic
    cost's stationarity, (M + J^T W J) a = M a0 + J^T W aref, W the rows' weights), else None."""
    k = len(jacobian)
    weights = law.inside_weights()
    rows = jacobian.reshape(3 * k, -1)
    weighted = rows.T * weights.reshape(-1)
    a = np.linalg.solve(mass + weighted @ rows, mass @ a0 + weighted @ aref.reshape(-1))
    jar = (rows @ a).reshape(k, 3) - aref
    zone, force, _ = law.forces(jar)
    if np.all(zone == BOTTOM):
        return ConeSolution(a, force, zone, 0)
    return None
