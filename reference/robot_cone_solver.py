"""MuJoCo's primal contact problem specialised to the robot's two wheel contacts, on its
elliptic or pyramidal cone.

The same problem, the same Newton iteration and the same stopping rules as
``reference.cone_solver`` (its module docstring derives the cost, its zones, gradient and
Hessian), written in plain Python floats for the cone law's six accelerations
a = (a_f, a_l, a_z, omega', w1', w2') (``reference.cone``): on arrays this small numpy's
per-call overhead is most of the time of a right-hand side.

The rows are sparse: wheel j's normal row is a_z (absent with the height held), its forward
row a_f - s_j l omega' - rho w_j', its lateral row a_l. So J^T H_j J adds to the Hessian only
where two rows' nonzeros meet, and each wheel's acceleration w_j' appears in its own forward
row alone: the Hessian's wheel block is diagonal, H_ww = J + rho^2 H_j,ff. Newton's linear
system is solved by eliminating the two wheels (their Schur complement on the other four) and a
4 x 4 Cholesky factorisation of the rest (positive definite: M is, and J^T H_s J >= 0).

With a condim-4 or condim-6 contact each wheel also has a torsional row (J a = omega') and a
rolling row (J a = w_j'; its partner about the heading has J = 0 on the planar chassis and
carries nothing), written as MuJoCo's cone sees them (``ddxval.rotational_friction``): scaled by
their levers l_j = mu_j / mu_f, so that every tangential row has weight D_t and the cone is the
same isotropic one with four tangential components, t = |(jar_f, jar_l, l_s jar_s, l_r jar_r)|.
The scaled rows' forces g_j make the torques l_j g_j. The torsional row adds to the yaw's rows,
the rolling row to its own wheel's: the wheel block stays diagonal and is eliminated as before.
On the pyramidal cone (``RobotConeProblem.frame`` given) each wheel's three rows make the four
edges of ``reference.cone_solver.PyramidalCone`` along the contact frame's tangents, which are
fixed in the world and so turn in the chassis' axes (``ddxval.soft_contact.frame_tangents``):
jar_tk = t_kf jar_f + t_kl jar_l, and an edge's Hessian row g_e = (1, +-mu_f t_kf, +-mu_f t_kl)
in (normal, forward, lateral); the same elimination solves Newton's system.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

from ddxval.reference.cone_solver import (
    BOTTOM,
    COST_ROUNDOFF,
    FLAT_PROGRESS,
    GRADIENT_ROUNDOFF,
    MAX_ITERATIONS,
    MIDDLE,
    TOP,
    ZONE_NAMES,
    ConeSolveError,
)

Vector = list[float]
SIDE_SIGNS = (1.0, -1.0)
"""Wheel 1 on the left (+l), wheel 2 on the right (-l)."""


class RobotConeProblem(NamedTuple):
    """One right-hand side's contact problem (accelerations in ``reference.cone``'s order).

    Attributes:
        a0: unconstrained accelerations (6).
        mass: the diagonal of M: (m, m, m, Iz, J, J), kg and kg m^2.
        arm_m: half axle l.  rho_m: the contact point's depth below the wheel centre.
        normal_rows: whether the normal rows see a_z (False: the height is held).
        aref_normal, aref_lateral: reference accelerations of both wheels' normal and lateral
            rows (the wheels share z and u); aref_forward: each wheel's forward row.
        d_normal, d_tangent: 1/R_n and 1/R_t.  mu_f: the friction coefficient; mu: the
            regularised cone's mu_f / sqrt(impratio).
        spin_lever_m, roll_lever_m: the torsional and rolling rows' levers l_s, l_r = mu_j /
            mu_f (0: no such row; module docstring).
        aref_spin: the scaled torsional rows' reference acceleration (both wheels: they turn
            with the chassis), -B l_s omega; aref_roll: each wheel's scaled rolling row's,
            -B l_r w_j.
        frame: the pyramidal cone's contact frame tangents t1, t2 in the chassis' axes, each
            (forward, lateral) (``ddxval.soft_contact.frame_tangents``); None: the elliptic
            cone.  d_edge: the pyramid's 1/R_e (its edges' own D; d_normal, d_tangent, mu
            unused).
    """

    a0: Vector
    mass: Vector
    arm_m: float
    rho_m: float
    normal_rows: bool
    aref_normal: float
    aref_forward: tuple[float, float]
    aref_lateral: float
    d_normal: float
    d_tangent: float
    mu_f: float
    mu: float
    spin_lever_m: float = 0.0
    roll_lever_m: float = 0.0
    aref_spin: float = 0.0
    aref_roll: tuple[float, float] = (0.0, 0.0)

    @property
    def rotational(self) -> bool:
        """Whether the contacts have torsional or rolling rows (five rows each, else three)."""
        return self.spin_lever_m > 0.0 or self.roll_lever_m > 0.0
    frame: tuple[tuple[float, float], tuple[float, float]] | None = None
    d_edge: float = 0.0


class ContactState(NamedTuple):
    """One contact at one point: jar, zone, force f = -ds/djar, cost s, and e, t (named
    tuples: built several times per right-hand side, where a frozen dataclass costs more).
    jar and force are (normal, forward, lateral), and with rotational rows (torsional,
    rolling) too, scaled (module docstring)."""

    jar: tuple[float, ...]
    zone: int
    force: tuple[float, ...]
    cost: float
    e: float
    t: float


@dataclass(frozen=True)
class RobotConeSolution:
    """The minimiser: accelerations (6), each wheel's (normal, forward, lateral) force (and
    with rotational rows its scaled (torsional, rolling) rows' forces g_j), zones."""

    acceleration: Vector
    force: tuple[tuple[float, ...], tuple[float, ...]]
    zone: tuple[int, int]
    iterations: int


def contact_state(jn: float, jf: float, jl: float, p: RobotConeProblem) -> ContactState:
    """The zone and force of one contact (``reference.cone_solver``'s module docstring)."""
    if p.frame is not None:
        return pyramid_state(jn, jf, jl, p)
    t = math.hypot(jf, jl)
    e = jn - p.mu_f * t
    if e >= 0.0:
        return ContactState((jn, jf, jl), TOP, (0.0, 0.0, 0.0), 0.0, e, t)
    if p.mu * p.mu * jn + p.mu_f * t <= 0.0:
        dn, dt = p.d_normal, p.d_tangent
        force = (-dn * jn, -dt * jf, -dt * jl)
        return ContactState((jn, jf, jl), BOTTOM, force, 0.5 * (dn * jn * jn + dt * t * t), e, t)
    cm = p.d_normal / (1.0 + p.mu * p.mu)
    fn = -cm * e
    force = (fn, -p.mu_f * fn * jf / t, -p.mu_f * fn * jl / t)
    return ContactState((jn, jf, jl), MIDDLE, force, 0.5 * cm * e * e, e, t)


def rotational_contact_state(jar: tuple[float, float, float, float, float],
                             p: RobotConeProblem) -> ContactState:  # fmt: skip
    """``contact_state`` of a contact with its scaled torsional and rolling rows: the same
    zones, its four tangential components alike (module docstring)."""
    jn, jf, jl, js, jr = jar
    t = math.hypot(jf, jl, js, jr)
    e = jn - p.mu_f * t
    if e >= 0.0:
        return ContactState(jar, TOP, (0.0,) * 5, 0.0, e, t)
    if p.mu * p.mu * jn + p.mu_f * t <= 0.0:
        dn, dt = p.d_normal, p.d_tangent
        force = (-dn * jn, -dt * jf, -dt * jl, -dt * js, -dt * jr)
        return ContactState(jar, BOTTOM, force, 0.5 * (dn * jn * jn + dt * t * t), e, t)
    cm = p.d_normal / (1.0 + p.mu * p.mu)
    fn = -cm * e
    slide = p.mu_f * fn / t
    force = (fn, -slide * jf, -slide * jl, -slide * js, -slide * jr)
    return ContactState(jar, MIDDLE, force, 0.5 * cm * e * e, e, t)
def pyramid_state(jn: float, jf: float, jl: float, p: RobotConeProblem) -> ContactState:
    """One contact on the pyramid (``reference.cone_solver.PyramidalCone``), its edges along
    the frame's tangents: jar_tk = t_kf jar_f + t_kl jar_l; f_n the active edges' pushes,
    f_tk = mu_f (push_k+ - push_k-), returned as (f_n, f_f, f_l). ``e`` and ``t`` carry
    jar_t1 and jar_t2 (``pyramid_hessian``)."""
    (t1f, t1l), (t2f, t2l) = p.frame  # type: ignore[misc]
    mu, d = p.mu_f, p.d_edge
    j1, j2 = t1f * jf + t1l * jl, t2f * jf + t2l * jl
    pushes = []
    cost = 0.0
    for edge in (jn + mu * j1, jn - mu * j1, jn + mu * j2, jn - mu * j2):
        if edge < 0.0:
            pushes.append(-d * edge)
            cost += 0.5 * d * edge * edge
        else:
            pushes.append(0.0)
    active = sum(1 for push in pushes if push > 0.0)
    zone = TOP if active == 0 else BOTTOM if active == 4 else MIDDLE
    f1, f2 = mu * (pushes[0] - pushes[1]), mu * (pushes[2] - pushes[3])
    force = (sum(pushes), t1f * f1 + t2f * f2, t1l * f1 + t2l * f2)
    return ContactState((jn, jf, jl), zone, force, cost, j1, j2)


def pyramid_hessian(c: ContactState, p: RobotConeProblem) -> tuple[tuple[float, ...], ...]:
    """d^2 s / d jar^2 of one pyramid contact in (normal, forward, lateral): D_e g_e g_e^T over
    its active edges, g_e = (1, s mu_f t_kf, s mu_f t_kl) (s = +-1; module docstring)."""
    (t1f, t1l), (t2f, t2l) = p.frame  # type: ignore[misc]
    mu, d, jn = p.mu_f, p.d_edge, c.jar[0]
    nn = nf = nl = ff = fl = ll = 0.0
    for tangent, (tf, tl) in ((c.e, (t1f, t1l)), (c.t, (t2f, t2l))):
        for sign in (1.0, -1.0):
            if jn + sign * mu * tangent < 0.0:
                gf, gl = sign * mu * tf, sign * mu * tl
                nn += d
                nf += d * gf
                nl += d * gl
                ff += d * gf * gf
                fl += d * gf * gl
                ll += d * gl * gl
    return ((nn, nf, nl), (nf, ff, fl), (nl, fl, ll))


def evaluate(
    a: Vector, p: RobotConeProblem
) -> tuple[float, Vector, Vector, Vector, tuple[ContactState, ContactState]]:
    """Cost, gradient, M (a - a0), J^T f and both contacts at the accelerations ``a``."""
    arm, rho, forward = p.arm_m, p.rho_m, p.aref_forward
    jar_n = (a[2] if p.normal_rows else 0.0) - p.aref_normal
    jar_l = a[1] - p.aref_lateral
    if p.rotational:
        first, second, pull = _rotational_pull(a, jar_n, jar_l, p)
    else:
        first = contact_state(jar_n, a[0] - arm * a[3] - rho * a[4] - forward[0], jar_l, p)
        second = contact_state(jar_n, a[0] + arm * a[3] - rho * a[5] - forward[1], jar_l, p)
        (n1, f1, l1), (n2, f2, l2) = first.force, second.force
        pull = [f1 + f2, l1 + l2, n1 + n2 if p.normal_rows else 0.0,
                -arm * (f1 - f2), -rho * f1, -rho * f2]  # fmt: skip
    offset = [x - x0 for x, x0 in zip(a, p.a0, strict=True)]
    push = [m * d for m, d in zip(p.mass, offset, strict=True)]
    cost = 0.5 * sum([q * d for q, d in zip(push, offset, strict=True)])
    cost += first.cost + second.cost
    gradient = [q - r for q, r in zip(push, pull, strict=True)]
    return cost, gradient, push, pull, (first, second)


def _rotational_pull(a: Vector, jar_n: float, jar_l: float, p: RobotConeProblem
                     ) -> tuple[ContactState, ContactState, Vector]:  # fmt: skip
    """Both contacts with their rotational rows at ``a``, and J^T f: the torsional rows' forces
    on the yaw, the rolling rows' on their wheels, each through its lever."""
    arm, rho, forward = p.arm_m, p.rho_m, p.aref_forward
    spin, roll = p.spin_lever_m, p.roll_lever_m
    jar_s = spin * a[3] - p.aref_spin
    first = rotational_contact_state((jar_n, a[0] - arm * a[3] - rho * a[4] - forward[0], jar_l,
                                      jar_s, roll * a[4] - p.aref_roll[0]), p)  # fmt: skip
    second = rotational_contact_state((jar_n, a[0] + arm * a[3] - rho * a[5] - forward[1], jar_l,
                                       jar_s, roll * a[5] - p.aref_roll[1]), p)  # fmt: skip
    (n1, f1, l1, s1, r1), (n2, f2, l2, s2, r2) = first.force, second.force
    pull = [f1 + f2, l1 + l2, n1 + n2 if p.normal_rows else 0.0,
            -arm * (f1 - f2) + spin * (s1 + s2), -rho * f1 + roll * r1, -rho * f2 + roll * r2]
    return first, second, pull


def zone_hessian(c: ContactState, p: RobotConeProblem) -> tuple[tuple[float, ...], ...] | None:
    """d^2 s / d jar^2 of one contact in (normal, forward, lateral) (and its scaled rotational
    rows: ``rotational_hessian``); None in the top zone."""
    if c.zone == TOP:
        return None
    if len(c.jar) == 5:
        return rotational_hessian(c, p)
    if p.frame is not None:
        return pyramid_hessian(c, p)
    if c.zone == BOTTOM:
        dn, dt = p.d_normal, p.d_tangent
        return ((dn, 0.0, 0.0), (0.0, dt, 0.0), (0.0, 0.0, dt))
    cm = p.d_normal / (1.0 + p.mu * p.mu)
    j1, j2 = c.jar[1] / c.t, c.jar[2] / c.t
    along = cm * p.mu_f * p.mu_f  # on j j^T
    across = -cm * c.e * p.mu_f / c.t  # on I - j j^T
    cross = (along - across) * j1 * j2
    return (
        (cm, -cm * p.mu_f * j1, -cm * p.mu_f * j2),
        (-cm * p.mu_f * j1, along * j1 * j1 + across * (1.0 - j1 * j1), cross),
        (-cm * p.mu_f * j2, cross, along * j2 * j2 + across * (1.0 - j2 * j2)),
    )


def rotational_hessian(c: ContactState, p: RobotConeProblem) -> tuple[tuple[float, ...], ...]:
    """``zone_hessian`` of a contact with its scaled rotational rows (5 x 5, the bottom or
    middle zone): the condim-3 blocks with j = jar_t / t of four components (written out: built
    for every contact at every Newton step)."""
    if c.zone == BOTTOM:
        dn, dt = p.d_normal, p.d_tangent
        return ((dn, 0.0, 0.0, 0.0, 0.0), (0.0, dt, 0.0, 0.0, 0.0), (0.0, 0.0, dt, 0.0, 0.0),
                (0.0, 0.0, 0.0, dt, 0.0), (0.0, 0.0, 0.0, 0.0, dt))  # fmt: skip
    cm = p.d_normal / (1.0 + p.mu * p.mu)
    _, j1, j2, j3, j4 = c.jar
    j1, j2, j3, j4 = j1 / c.t, j2 / c.t, j3 / c.t, j4 / c.t
    across = -cm * c.e * p.mu_f / c.t  # on I - j j^T
    d = cm * p.mu_f * p.mu_f - across  # on j j^T: along - across
    k = -cm * p.mu_f
    return (
        (cm, k * j1, k * j2, k * j3, k * j4),
        (k * j1, d * j1 * j1 + across, d * j1 * j2, d * j1 * j3, d * j1 * j4),
        (k * j2, d * j2 * j1, d * j2 * j2 + across, d * j2 * j3, d * j2 * j4),
        (k * j3, d * j3 * j1, d * j3 * j2, d * j3 * j3 + across, d * j3 * j4),
        (k * j4, d * j4 * j1, d * j4 * j2, d * j4 * j3, d * j4 * j4 + across),
    )


def newton_step(contacts: tuple[ContactState, ContactState], gradient: Vector,
                p: RobotConeProblem) -> Vector:  # fmt: skip
    """-H^-1 gradient, the wheels eliminated first (module docstring)."""
    m = p.mass
    h = [[m[0], 0.0, 0.0, 0.0], [0.0, m[1], 0.0, 0.0], [0.0, 0.0, m[2], 0.0],
         [0.0, 0.0, 0.0, m[3]]]  # on (a_f, a_l, a_z, omega')  # fmt: skip
    rhs = gradient[:4]
    wheels = []
    nz, rho = (1.0 if p.normal_rows else 0.0), p.rho_m
    for j, s in enumerate(SIDE_SIGNS):
        block = zone_hessian(contacts[j], p)
        if block is None:
            wheels.append((m[4 + j], gradient[4 + j], (0.0, 0.0, 0.0, 0.0)))
            continue
        sl = -s * p.arm_m  # the forward row's yaw entry
        # J^T B J on the four: rows N = nz e_z, F = e_f + sl e_yaw, L = e_l.
        # The wheel: H[w_j, w_j] = J + rho^2 B_ff, H[w_j, q] = -rho (B_fn N + B_ff F + B_fl L),
        # eliminated: H_qq -= c c^T / H_ww, rhs -= c g_w / H_ww.
        if len(block) == 5:
            (bnn, bnf, bnl, _, _), (_, bff, bfl, _, _), (_, _, bll, _, _) = block[:3]
            wheel, coupling = _rotational_coupling(block, m[4 + j], sl, nz, p)
        else:
            (bnn, bnf, bnl), (_, bff, bfl), (_, _, bll) = block
            wheel = m[4 + j] + rho * rho * bff
            coupling = (-rho * bff, -rho * bfl, -rho * bnf * nz, -rho * bff * sl)
        g_wheel = gradient[4 + j]
        c0, c1, c2, c3 = coupling
        s0, s1, s2, s3 = c0 / wheel, c1 / wheel, c2 / wheel, c3 / wheel
        h0, h1, h2, h3 = h
        h0[0] += bff - c0 * s0
        h0[1] += bfl - c0 * s1
        h0[2] += bnf * nz - c0 * s2
        h0[3] += bff * sl - c0 * s3
        h1[1] += bll - c1 * s1
        h1[2] += bnl * nz - c1 * s2
        h1[3] += bfl * sl - c1 * s3
        h2[2] += bnn * nz * nz - c2 * s2
        h2[3] += bnf * nz * sl - c2 * s3
        h3[3] += bff * sl * sl - c3 * s3
        if len(block) == 5:  # the torsional row's own entries, all on the yaw
            spin = p.spin_lever_m
            bfs, bls, bns, bss = block[1][3], block[2][3], block[0][3], block[3][3]
            h0[3] += bfs * spin
            h1[3] += bls * spin
            h2[3] += bns * nz * spin
            h3[3] += (2.0 * bfs * sl + bss * spin) * spin
        rhs[0] -= s0 * g_wheel
        rhs[1] -= s1 * g_wheel
        rhs[2] -= s2 * g_wheel
        rhs[3] -= s3 * g_wheel
        wheels.append((wheel, g_wheel, coupling))
    x = cholesky_solve_4(h, rhs)  # the upper triangle was accumulated
    step = [-v for v in x]
    for wheel, g_wheel, coupling in wheels:
        c0, c1, c2, c3 = coupling
        step.append((c0 * x[0] + c1 * x[1] + c2 * x[2] + c3 * x[3] - g_wheel) / wheel)
    return step


def _rotational_coupling(block: tuple[tuple[float, ...], ...], inertia: float, sl: float,
                         nz: float, p: RobotConeProblem) -> tuple[float, Vector]:  # fmt: skip
    """(H_ww, H_wq) of a wheel whose contact has rotational rows: its acceleration enters the
    forward row with -rho and the rolling row with l_r, so with v_b = -rho B_fb + l_r B_rb,
    H_ww = J + rho^2 B_ff - 2 rho l_r B_fr + l_r^2 B_rr and H_wq = (v_f, v_l, v_n nz,
    v_f sl + v_s l_s) on (a_f, a_l, a_z, omega') (the torsional row l_s e_yaw)."""
    rho, roll, spin = p.rho_m, p.roll_lever_m, p.spin_lever_m
    (fn, ff, fl, fs, fr), (rn, rf, rl, rs, rr) = block[1], block[4]
    v_f = -rho * ff + roll * rf
    wheel = inertia + rho * rho * ff - 2.0 * rho * roll * fr + roll * roll * rr
    return wheel, [v_f, -rho * fl + roll * rl, (-rho * fn + roll * rn) * nz,
                   v_f * sl + (-rho * fs + roll * rs) * spin]  # fmt: skip


def cholesky_solve_4(h: list[Vector], b: Vector) -> Vector:
    """x with h x = b for a 4 x 4 symmetric positive definite h given by its upper triangle
    (h = L L^T written out entry by entry: a loop's overhead would double the cost)."""
    (h00, h01, h02, h03), (_, h11, h12, h13), (_, _, h22, h23), (_, _, _, h33) = h
    l00 = math.sqrt(h00)
    l10, l20, l30 = h01 / l00, h02 / l00, h03 / l00
    l11 = math.sqrt(h11 - l10 * l10)
    l21, l31 = (h12 - l20 * l10) / l11, (h13 - l30 * l10) / l11
    l22 = math.sqrt(h22 - l20 * l20 - l21 * l21)
    l32 = (h23 - l30 * l20 - l31 * l21) / l22
    l33 = math.sqrt(h33 - l30 * l30 - l31 * l31 - l32 * l32)
    y0 = b[0] / l00
    y1 = (b[1] - l10 * y0) / l11
    y2 = (b[2] - l20 * y0 - l21 * y1) / l22
    y3 = (b[3] - l30 * y0 - l31 * y1 - l32 * y2) / l33
    x3 = y3 / l33
    x2 = (y2 - l32 * x3) / l22
    x1 = (y1 - l21 * x2 - l31 * x3) / l11
    return [(y0 - l10 * x1 - l20 * x2 - l30 * x3) / l00, x1, x2, x3]


def solve_robot_cone(p: RobotConeProblem, start: Vector) -> RobotConeSolution:
    """The accelerations minimising MuJoCo's primal cost: Newton from ``start`` with
    ``reference.cone_solver``'s backtracking line search and stopping rules."""
    a, contacts, iteration = newton_minimum(p, start, evaluate, newton_step)
    return _solution(a, contacts, iteration)  # type: ignore[arg-type]


Evaluation = tuple[float, Vector, Vector, Vector, tuple[ContactState, ...]]
"""Cost, gradient, M (a - a0), J^T f and the contacts at some accelerations (``evaluate``)."""


def newton_minimum(
    p: Any,
    start: Vector,
    evaluate_at: Callable[[Vector, Any], Evaluation],
    step_at: Callable[[Any, Vector, Any], Vector],
) -> tuple[Vector, tuple[ContactState, ...], int]:
    """(accelerations, contacts, iterations) at the minimum of a robot's contact problem ``p``
    (anything with the cost's ``a0`` and ``mass``: ``RobotConeProblem`` and
    ``reference.robot_cone_points``' problem): Newton from ``start`` with
    ``reference.cone_solver``'s backtracking line search and stopping rules, the problem's
    cost, gradient and contacts from ``evaluate_at`` and its Newton step from ``step_at``."""
    a = list(start)
    cost, gradient, push, pull, contacts = evaluate_at(a, p)
    floor = math.hypot(*[m * x0 for m, x0 in zip(p.mass, p.a0, strict=True)])
    for iteration in range(MAX_ITERATIONS):
        size = _norm(gradient)
        if size <= GRADIENT_ROUNDOFF * (_norm(push) + _norm(pull) + floor):
            return a, contacts, iteration
        step = step_at(contacts, gradient, p)
        decrement = -sum([g * d for g, d in zip(gradient, step, strict=True)])
        length = 1.0
        while True:
            trial = [x + length * d for x, d in zip(a, step, strict=True)]
            trial_point = evaluate_at(trial, p)
            if decrement <= COST_ROUNDOFF * (abs(cost) + 1e-300):
                # The cost is flat to round-off: Newton's own progress decides, and a step
                # that no longer shrinks the gradient means its round-off floor is reached.
                if _norm(trial_point[1]) < FLAT_PROGRESS * size:
                    break
                return a, contacts, iteration
            if trial_point[0] <= cost - 1e-4 * length * decrement:
                break  # Armijo's sufficient decrease
            length *= 0.5
            if length < 1e-12:
                return a, contacts, iteration  # round-off floor reached
        a = trial
        cost, gradient, push, pull, contacts = trial_point
    cone = "elliptic" if p.frame is None else "pyramidal"
    raise ConeSolveError(
        f"{cone}-cone contact problem: Newton did not converge in {MAX_ITERATIONS} iterations "
        f"(zones {[ZONE_NAMES[c.zone] for c in contacts]})"
    )


def _norm(x: Vector) -> float:
    return math.hypot(*x)


def _solution(a: Vector, contacts: tuple[ContactState, ContactState],
              iteration: int) -> RobotConeSolution:  # fmt: skip
    return RobotConeSolution(a, (contacts[0].force, contacts[1].force),
                             (contacts[0].zone, contacts[1].zone), iteration)  # fmt: skip
