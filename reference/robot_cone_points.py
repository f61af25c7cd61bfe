"""MuJoCo's elliptic-cone primal problem for wheels that touch the floor at several points.

A cylinder's or a capsule's wheel touches the floor at two points, +-w/2 along the axle from its
centre plane (``ddxval.mjcf.contact_points``), each a contact of its own with its normal,
forward and lateral rows (``reference.cone``'s derivation, the contact at lateral position y_p
instead of +-l): normal a_z (absent with the height held), forward a_f - y_p omega' - rho w_j',
lateral a_l, in the cone law's accelerations a = (a_f, a_l, a_z, omega', w1', w2'). Every point
sits at the same depth (the planar twin's axle stays level), so all share one impedance, one
regulariser and one lever rho, and all normal rows share a_z and their reference acceleration,
all lateral rows a_l and theirs.

The cost, its zones and their Hessians are ``reference.robot_cone_solver``'s, contact by
contact, and so is the Newton iteration (``newton_minimum``); the Newton step eliminates the
wheels as there: each wheel's acceleration w_j' appears in its own points' forward rows alone,
so the Hessian's wheel block is diagonal, H_ww = J + rho^2 sum_p B_p,ff, and its Schur
complement on (a_f, a_l, a_z, omega') is a 4 x 4 positive definite system.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from ddxval.reference.robot_cone_solver import (
    ContactState,
    Evaluation,
    cholesky_solve_4,
    contact_state,
    newton_minimum,
    zone_hessian,
)

Vector = list[float]


class PointConeProblem(NamedTuple):
    """One right-hand side's contact problem on several points per wheel.

    Attributes:
        a0: unconstrained accelerations (6).
        mass: the diagonal of M: (m, m, m, Iz, J, J), kg and kg m^2.
        positions_m: each contact's lateral position y_p along the chassis' left axis (wheel 1's
            points first), m: s_j (l + offset), s_j = +1 left, -1 right.
        wheels: each contact's wheel, 0 (left) or 1 (right).
        rho_m: the contact points' depth below the wheel centre, r - x/2.
        normal_rows: whether the normal rows see a_z (False: the height is held).
        aref_normal, aref_lateral: the reference accelerations every point's normal and lateral
            rows share; aref_forward: each point's forward row's.
        d_normal, d_tangent: 1/R_n and 1/R_t.  mu_f: the friction coefficient; mu: the
            regularised cone's mu_f / sqrt(impratio).
        frame: None: the points' cone is the elliptic one (the shared Newton loop of
            ``reference.robot_cone_solver`` reads it; several points per wheel are modelled on
            the elliptic cone only).
    """

    a0: Vector
    mass: Vector
    positions_m: tuple[float, ...]
    wheels: tuple[int, ...]
    rho_m: float
    normal_rows: bool
    aref_normal: float
    aref_forward: tuple[float, ...]
    aref_lateral: float
    d_normal: float
    d_tangent: float
    mu_f: float
    mu: float
    frame: None = None


@dataclass(frozen=True)
class PointConeSolution:
    """The minimiser: accelerations (6), each point's (normal, forward, lateral) force, zones."""

    acceleration: Vector
    force: tuple[tuple[float, float, float], ...]
    zone: tuple[int, ...]
    iterations: int


def evaluate(a: Vector, p: PointConeProblem) -> Evaluation:
    """Cost, gradient, M (a - a0), J^T f and every point's contact at the accelerations ``a``."""
    rho, nz = p.rho_m, 1.0 if p.normal_rows else 0.0
    jar_n = nz * a[2] - p.aref_normal
    jar_l = a[1] - p.aref_lateral
    pull = [0.0] * 6
    contacts: list[ContactState] = []
    cost = 0.0
    for y, wheel, aref in zip(p.positions_m, p.wheels, p.aref_forward, strict=True):
        contact = contact_state(jar_n, a[0] - y * a[3] - rho * a[4 + wheel] - aref, jar_l, p)  # type: ignore[arg-type]
        normal, forward, lateral = contact.force
        pull[0] += forward
        pull[1] += lateral
        pull[2] += nz * normal
        pull[3] -= y * forward
        pull[4 + wheel] -= rho * forward
        cost += contact.cost
        contacts.append(contact)
    offset = [x - x0 for x, x0 in zip(a, p.a0, strict=True)]
    push = [m * d for m, d in zip(p.mass, offset, strict=True)]
    cost += 0.5 * sum([q * d for q, d in zip(push, offset, strict=True)])
    gradient = [q - r for q, r in zip(push, pull, strict=True)]
    return cost, gradient, push, pull, tuple(contacts)


def newton_step(contacts: tuple[ContactState, ...], gradient: Vector,
                p: PointConeProblem) -> Vector:  # fmt: skip
    """-H^-1 gradient, the wheels eliminated first (module docstring). Each contact adds
    J^T B J with its rows N = nz e_z, F = e_f - y_p e_yaw - rho e_wj, L = e_l (B its zone's
    Hessian): on (a_f, a_l, a_z, omega') as ``robot_cone_solver.newton_step`` writes it out,
    its wheel's coupling H[w_j, q] = -rho (B_fn N + B_ff F + B_fl L) and diagonal rho^2 B_ff;
    each wheel is eliminated once its points are summed."""
    nz, rho = (1.0 if p.normal_rows else 0.0), p.rho_m
    m = p.mass
    h = [[m[0], 0.0, 0.0, 0.0], [0.0, m[1], 0.0, 0.0], [0.0, 0.0, m[2], 0.0],
         [0.0, 0.0, 0.0, m[3]]]  # on (a_f, a_l, a_z, omega'), upper triangle  # fmt: skip
    h0, h1, h2, h3 = h
    couplings = [[0.0] * 4, [0.0] * 4]
    wheels = [m[4], m[5]]
    for contact, y, wheel in zip(contacts, p.positions_m, p.wheels, strict=True):
        block = zone_hessian(contact, p)  # type: ignore[arg-type]
        if block is None:
            continue
        (bnn, bnf, bnl), (_, bff, bfl), (_, _, bll) = block
        sl = -y  # the forward row's yaw entry
        h0[0] += bff
        h0[1] += bfl
        h0[2] += bnf * nz
        h0[3] += bff * sl
        h1[1] += bll
        h1[2] += bnl * nz
        h1[3] += bfl * sl
        h2[2] += bnn * nz * nz
        h2[3] += bnf * nz * sl
        h3[3] += bff * sl * sl
        c = couplings[wheel]
        c[0] -= rho * bff
        c[1] -= rho * bfl
        c[2] -= rho * bnf * nz
        c[3] -= rho * bff * sl
        wheels[wheel] += rho * rho * bff
    rhs = gradient[:4]
    for c, hw, gw in zip(couplings, wheels, gradient[4:], strict=True):
        for i in range(4):
            row, scale = h[i], c[i] / hw
            for k in range(i, 4):
                row[k] -= scale * c[k]
            rhs[i] -= scale * gw
    x = cholesky_solve_4(h, rhs)
    step = [-v for v in x]
    for c, hw, gw in zip(couplings, wheels, gradient[4:], strict=True):
        step.append((c[0] * x[0] + c[1] * x[1] + c[2] * x[2] + c[3] * x[3] - gw) / hw)
    return step


def solve_point_cone(p: PointConeProblem, start: Vector) -> PointConeSolution:
    """The accelerations minimising MuJoCo's primal cost on every point's contact: Newton from
    ``start`` (``reference.robot_cone_solver.newton_minimum``)."""
    a, contacts, iterations = newton_minimum(p, start, evaluate, newton_step)
    return PointConeSolution(a, tuple(c.force for c in contacts),
                             tuple(c.zone for c in contacts), iterations)  # fmt: skip
