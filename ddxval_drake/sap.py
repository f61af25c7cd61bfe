"""Drake's discrete step for this robot, replicated: the SAP problem its plant builds and the
solver's Newton iterations, so that what SAP's stopping test leaves is computed, not observed.

Drake 1.58's discrete ``MultibodyPlant`` (``CompliantContactManager``, ``SapDriver``) advances
the state x0 = (q0, v0) over one step dt by solving a convex problem for the next velocities
v (Castro, Permenter and Han, "An Unconstrained Convex Formulation of Compliant Contact", 2021;
Drake's multibody/contact_solvers/sap/). For the twin (``build``) it reads, with the velocities
v = (z', x', y', theta', w1, w2) in the plant's own order (the vertical slide, the planar
joint's world-frame x, y and yaw, the left and right wheels):

- **Dynamics matrix.** A = M + dt D, M = diag(m, m, m, Iz, J, J): the lift is massless, the
  chassis and both wheel discs move together in x, y, z, the yaw inertia Iz is booked about the
  axle midpoint, and each wheel joint carries its disc's spin inertia plus the rotor's
  reflected inertia, J in all (``build.mass_split``). No kinetic energy term depends on q
  (a wheel disc is axisymmetric about its spin axis), so there are no Coriolis terms. D is the
  joint damping, B on each wheel, taken implicitly.
- **Free motion.** v* = v0 + dt A^-1 (tau - D v0 - m g e_z), tau = (0, 0, 0, 0, k i1, k i2)
  with the motors' currents of the step's start.
- **Contacts.** One per wheel: a sphere of radius r whose centre sits at height z over the
  half space, penetration x0 = r - z. The contact point C lies half-way between the witness
  points (the geometries' stiffnesses are equal), at depth x0 / 2, a lever rho = r - x0 / 2
  below the wheel's centre, so the wheel's material point at C moves at
  (x', y') - (l_n theta' + rho w_n) (cos theta, sin theta) along the floor, l_n = +l, -l,
  and at z' along the normal: the contact Jacobian's rows, at q0. Friction is isotropic, so
  the tangent basis (here the world's x, y) does not matter.
- **Hunt & Crossley (SapHuntCrossleyConstraint).** The normal impulse
  n(v_n) = dt (f_e0 - dt k v_n)+ (1 - d v_n)+, f_e0 = k x0, its antiderivative N(v_n) the
  normal part of the cost (-N); friction is the gradient of mu n_f |v_t|_s, the soft norm
  |v_t|_s = sqrt(|v_t|^2 + eps^2) - eps with eps = max(v_s, mu R_t n0), R_t = sigma w_t,
  sigma = 1e-3, w_t = |W|_F / 3 the root-mean-square of the constraint's Delassus block
  W = J_c diag(A)^-1 J_c^T, and n0 = dt f_e0 (1 - d v_n0)+ the impulse at the previous
  velocities. ``lagged``: n_f = n0, the normal and tangential parts decouple; ``similar``:
  the impulse is taken at z = v_n - mu |v_t|_s and n_f = n(z), which couples them. No joint
  has limits and no actuator an effort limit or PD gains: these are the only constraints.
  (The ``sap`` approximation's regularised cone, SapFrictionConeConstraint with its near-rigid
  regime, is not one of the twin's options.)

The solver (SapSolver) minimises l(v) = 1/2 |v - v*|_A^2 + the constraints' costs by Newton's
method from the previous velocities v0: dv = -H^-1 grad l, H = A + J^T G J (G each
constraint's Hessian), then an exact line search along dv, the root of dl/dalpha in [0, 1.5]
by Newton's method with a bisection fallback from the guess -l'(0) / l''(1.5), to 1e-8 of
|l'(0)| (1.5 if l still falls there). Before each Newton step it tests

    |diag(A)^(-1/2) grad l| <= eps_a + eps_r max(|diag(A)^(-1/2) A v|, |diag(A)^(-1/2) J^T gamma|)

(eps_a = 1e-14, eps_r = 1e-6) and returns the first iterate that passes, or the one after which
the cost fell by less than 1e-15 of itself with a step alpha > 0.5. Passing at v0 returns the
previous velocities (the straight run's freeze, ``contact`` item 4); in a turn some Newton step
is always taken, and the iterate returned keeps an error below the tolerance whose size depends
on where that step lands: SAP's leftover. ``tolerance`` replaces eps_r: ``DRAKE_TOLERANCE`` is
Drake's, ``ROUND_OFF_TOLERANCE`` solves each step to round-off (the exact minimiser: the step
Drake's plant would take with an exact solver).

The positions then advance as q = q0 + dt v (every joint's q' is its v). The plant's update is
an unrestricted one (it keeps a sample of its results for its output ports), which Drake's
simulator applies before the discrete ones at the same time, so the motors' update
(``build``) sees the wheel speeds the plant's update produced:
i+ = a i + (1 - a) (U - k w+) / R.

Everything runs compiled (numba: a few microseconds a step; the first use in a fresh checkout
compiles for 10-20 s and caches the result beside this file).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from ddxval.parameters import RobotParameters
from ddxval.scenario import Scenario
from ddxval.trajectory import Trajectory
from ddxval_drake.options import DrakeOptions
from ddxval_drake.simulate import prepare, readout

Array = NDArray[np.float64]

DRAKE_TOLERANCE = 1.0e-6
"""SAP's relative optimality tolerance eps_r (SapSolverParameters::rel_tolerance, Drake 1.58)."""
ROUND_OFF_TOLERANCE = 1.0e-12
"""A relative tolerance that solves every step to round-off: Newton converges quadratically,
so the iterate that passes 1e-12 lies at the floor of round-off (about 1e-15 of the momentum);
a tighter one could wait for a residual that round-off never reaches."""
ABS_TOLERANCE = 1.0e-14
"""SAP's absolute optimality tolerance eps_a, square root of a joule."""
COST_ABS_TOLERANCE, COST_REL_TOLERANCE = 1.0e-30, 1.0e-15
"""SAP's cost criterion: it stops when the cost falls by less than these (J; relative)."""
MAX_ITERATIONS = 100
"""SAP's Newton steps at most (more is an error, as in Drake)."""
ALPHA_MAX = 1.5
"""The exact line search's largest step."""
LINE_SEARCH_TOLERANCE = 1.0e-8
"""The line search stops at |l'(alpha)| below this fraction of |l'(0)|."""
LINE_SEARCH_ITERATIONS = 100
SIGMA = 1.0e-3
"""SAP's dimensionless friction regularisation, R_t = sigma w_t."""
NV = 6
"""Generalised velocities z', x', y', theta', w1, w2 (and positions z, x, y, theta, phi1, phi2)."""
RECORD = 2 * NV + 2 + 7
"""A sample's columns: q, v, currents, then the six contact impulses over dt (per wheel the
force on it along world x, y and z, N) and the penetration, m, of the step that produced it."""

# The constant vector's layout (``constants``).
_DT, _M, _IZ, _J, _B, _R, _L, _K, _D, _MU, _VS, _G, _KT, _DECAY, _GAIN, _SIMILAR = range(16)


def constants(parameters: RobotParameters, options: DrakeOptions) -> Array:
    """The robot's and its contact's constants as one vector for the compiled code."""
    p, dt = parameters, options.time_step_s
    decay = math.exp(-p.resistance_ohm * dt / p.inductance_H)
    return np.array([
        dt, p.mass_kg, p.yaw_inertia_kg_m2, p.rotor_inertia_kg_m2,
        p.viscous_friction_Nm_s_per_rad, p.wheel_radius_m, p.half_axle_m,
        options.point_contact_stiffness_N_m, options.hunt_crossley_dissipation_s_m,
        p.friction_coefficient, options.stiction_tolerance_m_s, p.gravity_m_s2,
        p.motor_constant_Nm_per_A, decay, (1.0 - decay) / p.resistance_ohm,
        1.0 if options.contact_approximation == "similar" else 0.0,
    ])  # fmt: skip


@numba.njit(cache=True)
def _dot(a: Array, b: Array) -> float:
    s = 0.0
    for i in range(a.shape[0]):
        s += a[i] * b[i]
    return s


@numba.njit(cache=True)
def _times(jac: Array, v: Array, out: Array) -> None:
    """out = J v (6 x 6)."""
    for i in range(NV):
        s = 0.0
        for k in range(NV):
            s += jac[i, k] * v[k]
        out[i] = s


@numba.njit(cache=True)
def _problem(q: Array, v0: Array, currents: Array, c: Array, a: Array, v_star: Array,
             jac: Array, contact: Array) -> bool:  # fmt: skip
    """Fill A's diagonal, v*, the contact Jacobian (rows: wheel 1's x, y, normal, then
    wheel 2's) and per wheel (f_e0, n0, eps) into ``contact`` (2 x 3); whether the wheels
    touch the floor (module docstring)."""
    dt = c[_DT]
    a[0] = a[1] = a[2] = c[_M]
    a[3] = c[_IZ]
    a[4] = a[5] = c[_J] + dt * c[_B]
    for i in range(NV):
        v_star[i] = v0[i]
    v_star[0] -= dt * c[_G]
    for n in range(2):
        v_star[4 + n] += dt * (c[_KT] * currents[n] - c[_B] * v0[4 + n]) / a[4 + n]
    depth = c[_R] - q[0]
    jac[:, :] = 0.0
    if depth <= 0.0:
        return False
    lever = c[_R] - 0.5 * depth
    cos, sin = math.cos(q[3]), math.sin(q[3])
    for n in range(2):
        arm = c[_L] if n == 0 else -c[_L]
        row = 3 * n
        jac[row, 1] = 1.0
        jac[row, 3] = -arm * cos
        jac[row, 4 + n] = -lever * cos
        jac[row + 1, 2] = 1.0
        jac[row + 1, 3] = -arm * sin
        jac[row + 1, 4 + n] = -lever * sin
        jac[row + 2, 0] = 1.0
        frobenius = 0.0
        for i in range(3):
            for j in range(3):
                s = 0.0
                for k in range(NV):
                    s += jac[row + i, k] * jac[row + j, k] / a[k]
                frobenius += s * s
        fe0 = c[_K] * depth
        n0 = max(0.0, dt * fe0) * max(0.0, 1.0 - c[_D] * v0[0])
        contact[n, 0] = fe0
        contact[n, 1] = n0
        contact[n, 2] = max(c[_VS], c[_MU] * SIGMA * math.sqrt(frobenius) / 3.0 * n0)
    return True


@numba.njit(cache=True)
def _constraints(vc: Array, contact: Array, c: Array, gamma: Array, hessian: Array) -> float:
    """The contacts' cost at constraint velocities ``vc``; their impulses into ``gamma`` and
    Hessians into ``hessian`` (2 x 3 x 3)."""
    dt, k, d, mu = c[_DT], c[_K], c[_D], c[_MU]
    similar = c[_SIMILAR] > 0.5
    cost = 0.0
    for n in range(2):
        row = 3 * n
        fe0, n0, e = contact[n, 0], contact[n, 1], contact[n, 2]
        tx, ty, vn = vc[row], vc[row + 1], vc[row + 2]
        soft = math.sqrt(tx * tx + ty * ty + e * e) - e
        ux, uy = tx / (soft + e), ty / (soft + e)
        z = vn - mu * soft if similar else vn
        # The normal impulse n(z), its slope n'(z) and its antiderivative N(z), constant past
        # the velocity where n vanishes.
        elastic = fe0 - dt * k * z
        damping = 1.0 - d * z
        impulse, slope = 0.0, 0.0
        if elastic > 0.0 and damping > 0.0:
            impulse = dt * elastic * damping
            slope = -dt * (k * dt * damping + d * elastic)
        clamped = min(z, min(fe0 / dt / (k + 1e-20), 1.0 / (d + 1e-20)))
        drop = -dt * k * clamped
        elastic_part = clamped * (fe0 + 0.5 * drop)
        damping_part = d * clamped * clamped / 2.0 * (fe0 + 2.0 / 3.0 * drop)
        antiderivative = dt * (elastic_part - damping_part)
        friction = impulse if similar else n0
        cost += -antiderivative if similar else mu * soft * n0 - antiderivative
        gamma[row] = -mu * friction * ux
        gamma[row + 1] = -mu * friction * uy
        gamma[row + 2] = impulse
        across = mu * friction / (soft + e)
        coupling = -mu * mu * slope if similar else 0.0
        hessian[n, 0, 0] = across * (1.0 - ux * ux) + coupling * ux * ux
        hessian[n, 0, 1] = hessian[n, 1, 0] = -across * ux * uy + coupling * ux * uy
        hessian[n, 1, 1] = across * (1.0 - uy * uy) + coupling * uy * uy
        normal = mu * slope if similar else 0.0
        hessian[n, 0, 2] = hessian[n, 2, 0] = normal * ux
        hessian[n, 1, 2] = hessian[n, 2, 1] = normal * uy
        hessian[n, 2, 2] = -slope
    return cost


@numba.njit(cache=True)
def _cost(v: Array, a: Array, v_star: Array, jac: Array, contact: Array, c: Array,
          vc: Array, gamma: Array, hessian: Array) -> float:  # fmt: skip
    """l(v), the impulses and Hessians at v written in place."""
    _times(jac, v, vc)
    momentum = 0.0
    for i in range(NV):
        momentum += (v[i] - v_star[i]) * a[i] * (v[i] - v_star[i])
    return 0.5 * momentum + _constraints(vc, contact, c, gamma, hessian)


@numba.njit(cache=True)
def _along(alpha: float, v: Array, dv: Array, dvc: Array, dp: Array, curvature: float,
           momentum: float, a: Array, v_star: Array, jac: Array, contact: Array, c: Array,
           scratch: Array, vc: Array, gamma: Array,
           hessian: Array) -> tuple[float, float, float]:  # fmt: skip
    """l, dl/dalpha, d2l/dalpha2 at v + alpha dv, the momentum part from its expansion in
    alpha (as SAP computes it)."""
    for i in range(NV):
        scratch[i] = v[i] + alpha * dv[i]
    _times(jac, scratch, vc)
    regular = _constraints(vc, contact, c, gamma, hessian)
    gain_dp, slope = 0.0, 0.0
    for i in range(NV):
        gain_dp += dp[i] * (v[i] - v_star[i])
        slope += dp[i] * (scratch[i] - v_star[i]) - dvc[i] * gamma[i]
    cost = momentum + alpha * gain_dp + 0.5 * alpha * alpha * curvature + regular
    second = curvature
    for n in range(2):
        for i in range(3):
            for j in range(3):
                second += dvc[3 * n + i] * hessian[n, i, j] * dvc[3 * n + j]
    return cost, slope, second


@numba.njit(cache=True)
def _line_search(v: Array, dv: Array, grad: Array, a: Array, v_star: Array, jac: Array,
                 contact: Array, c: Array, scratch: Array, vc: Array, gamma: Array,
                 hessian: Array) -> float:  # fmt: skip
    """SAP's exact line search along dv (module docstring): the step alpha."""
    dvc = np.empty(NV)
    _times(jac, dv, dvc)
    dp = a * dv
    curvature = _dot(dv, dp)
    momentum = 0.0
    for i in range(NV):
        momentum += 0.5 * (v[i] - v_star[i]) * a[i] * (v[i] - v_star[i])
    slope0 = _dot(grad, dv)
    cost_max, slope_max, second_max = _along(ALPHA_MAX, v, dv, dvc, dp, curvature, momentum, a,
                                             v_star, jac, contact, c, scratch, vc, gamma,
                                             hessian)  # fmt: skip
    if slope_max <= 0.0:
        return ALPHA_MAX
    if -slope0 < COST_ABS_TOLERANCE + COST_REL_TOLERANCE * cost_max:
        return 1.0
    # Newton's method on f(alpha) = l'(alpha) / |l'(0)| with a bisection fallback, in the
    # bracket [0, ALPHA_MAX] where f changes sign.
    scale = -slope0
    guess = min(scale / second_max, ALPHA_MAX)
    low, high, f_high = 0.0, ALPHA_MAX, slope_max / scale
    if abs(f_high) < LINE_SEARCH_TOLERANCE:
        return high
    x_tolerance = LINE_SEARCH_TOLERANCE * guess
    root = guess
    minus_dx = low - high
    for _ in range(LINE_SEARCH_ITERATIONS):
        _, f, df = _along(root, v, dv, dvc, dp, curvature, momentum, a, v_star, jac, contact, c,
                          scratch, vc, gamma, hessian)  # fmt: skip
        f, df = f / scale, df / scale
        if (math.copysign(1.0, f) < 0.0) != (math.copysign(1.0, f_high) < 0.0):
            low = root
        else:
            high, f_high = root, f
        if abs(f) < LINE_SEARCH_TOLERANCE:
            return root
        previous = minus_dx
        if 2.0 * abs(f) > abs(previous * df):  # Newton is slow: bisect
            minus_dx = 0.5 * (low - high)
            root = low - minus_dx
        else:
            minus_dx = f / df
            if low <= root - minus_dx <= high:
                root -= minus_dx
            else:
                minus_dx = 0.5 * (low - high)
                root = low - minus_dx
        if abs(minus_dx) < x_tolerance:
            return root
    raise RuntimeError("SAP's line search did not converge")


@numba.njit(cache=True)
def _newton_direction(a: Array, jac: Array, hessian: Array, grad: Array) -> Array:
    """dv = -H^-1 grad l, H = A + J^T G J, by a dense Cholesky factorisation."""
    h = np.zeros((NV, NV))
    for i in range(NV):
        h[i, i] = a[i]
    for n in range(2):
        for i in range(NV):
            for j in range(i + 1):
                s = 0.0
                for p in range(3):
                    for q in range(3):
                        s += jac[3 * n + p, i] * hessian[n, p, q] * jac[3 * n + q, j]
                h[i, j] += s
    low = np.zeros((NV, NV))
    for i in range(NV):
        for j in range(i + 1):
            s = h[i, j]
            for k in range(j):
                s -= low[i, k] * low[j, k]
            low[i, j] = math.sqrt(s) if i == j else s / low[j, j]
    y = np.empty(NV)
    for i in range(NV):
        s = -grad[i]
        for k in range(i):
            s -= low[i, k] * y[k]
        y[i] = s / low[i, i]
    dv = np.empty(NV)
    for i in range(NV - 1, -1, -1):
        s = y[i]
        for k in range(i + 1, NV):
            s -= low[k, i] * dv[k]
        dv[i] = s / low[i, i]
    return dv


@numba.njit(cache=True)
def _solve(v0: Array, a: Array, v_star: Array, jac: Array, contact: Array, c: Array,
           tolerance: float, gamma: Array) -> tuple[Array, int, float, float]:  # fmt: skip
    """SAP's Newton iterations from v0 until its stopping test at relative ``tolerance``
    passes: (v, Newton steps taken, scaled residual and momentum scale at the exit); the
    impulses at v into ``gamma``."""
    vc, scratch = np.empty(NV), np.empty(NV)
    hessian = np.zeros((2, 3, 3))
    grad, impulses = np.empty(NV), np.empty(NV)
    v = v0.copy()
    cost = _cost(v, a, v_star, jac, contact, c, vc, gamma, hessian)
    cost_reached = False
    for k in range(MAX_ITERATIONS + 1):
        residual, momentum, generalised = 0.0, 0.0, 0.0
        for i in range(NV):
            s = 0.0
            for j in range(NV):
                s += jac[j, i] * gamma[j]
            impulses[i] = s
            grad[i] = a[i] * (v[i] - v_star[i]) - s
            residual += grad[i] * grad[i] / a[i]
            momentum += a[i] * v[i] * v[i]
            generalised += s * s / a[i]
        residual = math.sqrt(residual)
        scale = math.sqrt(max(momentum, generalised))
        if residual <= ABS_TOLERANCE + tolerance * scale or cost_reached:
            return v, k, residual, scale
        if k == MAX_ITERATIONS:
            break
        dv = _newton_direction(a, jac, hessian, grad)
        alpha = _line_search(v, dv, grad, a, v_star, jac, contact, c, scratch, vc, gamma,
                             hessian)  # fmt: skip
        for i in range(NV):
            v[i] += alpha * dv[i]
        previous = cost
        cost = _cost(v, a, v_star, jac, contact, c, vc, gamma, hessian)
        mean = 0.5 * (abs(cost) + abs(previous))
        cost_reached = (abs(previous - cost) < COST_ABS_TOLERANCE + COST_REL_TOLERANCE * mean
                        and alpha > 0.5)  # fmt: skip
    raise RuntimeError("SAP did not converge in its iterations")


@numba.njit(cache=True)
def _step(q: Array, v0: Array, currents: Array, c: Array, tolerance: float,
          gamma: Array) -> tuple[Array, Array, int, float, float, float]:  # fmt: skip
    """One plant update: (q, v, Newton steps, exit residual, momentum scale, leftover), the
    leftover |A^(1/2) (v - v_exact)| of the returned velocities from the step solved to
    round-off (0 when ``tolerance`` is round-off's); the impulses into ``gamma``."""
    a, v_star, jac = np.empty(NV), np.empty(NV), np.empty((NV, NV))
    contact = np.zeros((2, 3))
    gamma[:] = 0.0
    if not _problem(q, v0, currents, c, a, v_star, jac, contact):
        return q + c[_DT] * v_star, v_star, 0, 0.0, 0.0, 0.0
    v, k, residual, scale = _solve(v0, a, v_star, jac, contact, c, tolerance, gamma)
    leftover = 0.0
    if tolerance > ROUND_OFF_TOLERANCE:
        exact, _, _, _ = _solve(v, a, v_star, jac, contact, c, ROUND_OFF_TOLERANCE,
                                np.empty(NV))  # fmt: skip
        for i in range(NV):
            leftover += a[i] * (v[i] - exact[i]) ** 2
        leftover = math.sqrt(leftover)
    return q + c[_DT] * v, v, k, residual, scale, leftover


@numba.njit(cache=True)
def _run(q0: Array, v0: Array, currents0: Array, voltages: Array, c: Array, tolerance: float,
         sample_steps: Array) -> tuple[Array, Array, Array, Array, Array]:  # fmt: skip
    """Steps 0 .. n-1 at the voltages of each step (n x 2): a ``RECORD`` row after each of
    ``sample_steps`` updates (non-decreasing; at 0 the impulses of the first step), and per
    step the Newton steps taken, the exit residual, the momentum scale and the leftover."""
    n = voltages.shape[0]
    samples = np.zeros((sample_steps.shape[0], RECORD))
    iterations = np.zeros(n, dtype=np.int64)
    residuals, scales, leftover = np.zeros(n), np.zeros(n), np.zeros(n)
    gamma = np.zeros(NV)
    q, v, currents = q0.copy(), v0.copy(), currents0.copy()
    s = 0
    for j in range(n + 1):
        recorded = s
        while s < sample_steps.shape[0] and sample_steps[s] == j:
            samples[s, :NV] = q
            samples[s, NV:2 * NV] = v
            samples[s, 2 * NV:2 * NV + 2] = currents
            s += 1
        if j == n:
            break
        depth = c[_R] - q[0]
        q_next, v_next, k, residual, scale, left = _step(q, v, currents, c, tolerance, gamma)
        # The forces of this step belong to the samples after it (and at 0 to those before).
        t = recorded if j == 0 else s
        while t < sample_steps.shape[0] and sample_steps[t] <= j + 1:
            samples[t, 2 * NV + 2:2 * NV + 8] = gamma / c[_DT]
            samples[t, RECORD - 1] = max(depth, 0.0)
            t += 1
        currents = c[_DECAY] * currents + c[_GAIN] * (voltages[j] - c[_KT] * v_next[4:6])
        q, v = q_next, v_next
        iterations[j] = k
        residuals[j], scales[j], leftover[j] = residual, scale, left
    return samples, iterations, residuals, scales, leftover


@dataclass(frozen=True)
class SapStep:
    """One replicated plant update: the next positions and velocities (the plant's order),
    the Newton steps SAP took, its exit residual |diag(A)^(-1/2) grad l| and momentum scale
    (the stopping test's two sides), and the leftover |A^(1/2) (v - v_exact)|, all three in
    square roots of a joule. The cost's Hessian is at least A, so leftover <= residual."""

    positions: Array
    velocities: Array
    iterations: int
    residual: float
    scale: float
    leftover: float


def step(
    parameters: RobotParameters,
    options: DrakeOptions,
    positions: Array,
    velocities: Array,
    currents_A: Array,
    tolerance: float = DRAKE_TOLERANCE,
) -> SapStep:
    """One update of Drake's plant from (q0, v0), the motors' currents of the step's start
    (module docstring); ``tolerance`` SAP's relative one (Drake's by default)."""
    q, v, k, residual, scale, left = _step(
        np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float),
        np.asarray(currents_A, dtype=float), constants(parameters, options), float(tolerance),
        np.zeros(NV),
    )  # fmt: skip
    return SapStep(q, v, int(k), float(residual), float(scale), float(left))


@dataclass(frozen=True)
class ReplicaRun:
    """A replicated run.

    Attributes:
        samples: per sample a ``RECORD`` row (q, v, currents, the contact forces and the
            penetration of the step that produced it).
        iterations: per step, the Newton steps SAP took.
        residual, scale, leftover: per step, as in ``SapStep``.
        time_step_s: the step.
    """

    samples: Array
    iterations: NDArray[np.int64]
    residual: Array
    scale: Array
    leftover: Array
    time_step_s: float

    @property
    def final_position_m(self) -> Array:
        """The last sample's centre of mass (x, y), m."""
        return self.samples[-1, 1:3].copy()


def run(
    parameters: RobotParameters,
    options: DrakeOptions,
    state: Array,
    currents_A: Array,
    voltages_V: Array,
    sample_steps: NDArray[np.int64],
    tolerance: float = DRAKE_TOLERANCE,
) -> ReplicaRun:
    """Replicate Drake's updates from the plant state ``state`` (q, v) and the motors'
    ``currents_A``, step j at ``voltages_V[j]`` (n x 2), recording the state after each of
    ``sample_steps`` updates."""
    state = np.asarray(state, dtype=float)
    samples, iterations, residual, scale, leftover = _run(
        state[:NV].copy(), state[NV:].copy(), np.asarray(currents_A, dtype=float),
        np.ascontiguousarray(voltages_V, dtype=float), constants(parameters, options),
        float(tolerance), np.asarray(sample_steps, dtype=np.int64),
    )  # fmt: skip
    return ReplicaRun(samples, iterations, residual, scale, leftover, options.time_step_s)


def replicate(
    scenario: Scenario, options: DrakeOptions, tolerance: float = DRAKE_TOLERANCE
) -> ReplicaRun:
    """``scenario`` replicated with ``options`` from the twin's settled state at t = 0
    (``simulate.prepare``), the voltages held over each step as the twin holds them."""
    twin, settled = prepare(scenario.parameters, options)
    dt = options.time_step_s
    steps = scenario.sample_steps(dt, "time_step_s")
    t = np.arange(int(steps[-1])) * dt
    voltages = np.stack([scenario.left_voltage(t), scenario.right_voltage(t)], axis=1)
    state = twin.plant.GetPositionsAndVelocities(twin.plant.GetMyContextFromRoot(settled))
    currents = twin.motors.GetMyContextFromRoot(settled).get_discrete_state_vector().value()
    return run(scenario.parameters, options, state, currents, voltages, steps, tolerance)


def trajectory(scenario: Scenario, options: DrakeOptions, replica: ReplicaRun) -> Trajectory:
    """The twin's ``Trajectory`` of a replicated run (``simulate.readout`` of its samples)."""
    twin, _ = prepare(scenario.parameters, options)
    samples = replica.samples
    forces = samples[:, 2 * NV + 2:2 * NV + 8].reshape(-1, 2, 3)
    depths = np.repeat(samples[:, RECORD - 1:], 2, axis=1)
    info: dict[str, float | int | str] = {
        "contact_approximation": options.contact_approximation,
        "timestep_s": options.time_step_s,
        "steps": int(replica.iterations.shape[0]),
        "cm_ahead_of_axle_m": 0.0,
    }
    states = samples[:, :2 * NV]
    return readout(twin, scenario, states, samples[:, 2 * NV:2 * NV + 2], forces, depths, info)
