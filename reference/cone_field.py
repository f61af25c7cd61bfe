"""MuJoCo's elliptic friction cone in the robot's bond graph: one IR-field per wheel.

Inside the cone a wheel's MuJoCo friction row is the soft graph's pair I:M_c + R:c (its force
-D jar = -m_c J qacc - c J v, ``reference.robot``); the cone replaces, per wheel, both rows'
pairs by one IR-field (``bgmodel.elements.IR``) whose efforts are the projection of -D jar onto
the regularised elliptic cone, MuJoCo's force f = -ds/djar (``reference.cone_solver`` derives
the cost s, its zones and their forces). The field sits in derivative causality on its two
ports, and the graph's accelerations then solve the stationarity of MuJoCo's primal problem,
M (a - a0) = J^T f(J a - aref), by the engine's Newton inside the right-hand side (a
semi-smooth Newton: the law is piecewise, differentiated piece by piece).

A wheel's field (side s = +1 left, -1 right) has two ports:

- ``slip``, on the wheel's 0_F: flow slip = rho w - (v - s l omega), effort the ground force F
  along the heading. MuJoCo's forward row is J_f nu = -slip and, in the fixed axes MuJoCo
  solves in (a_f = v' - u omega), J_f a = -(slip' + u omega): jar_f = -(slip' + u omega) -
  B slip (aref_f = -B J_f nu), and F = f_f, the row force pushing the chassis;
- ``lateral``, on the chassis' 1_u: flow u; J_l a = u' + v omega (MuJoCo's J-dot v left out):
  jar_l = u' + v omega + B u, and the port's effort resists, -f_l.

The normal row, with the chassis' height held at the rest sink s (no normal motion: vz = 0),
has jar_n = -a_n with a_n = K d(s) s, its reference acceleration (MuJoCo's solref stiffness K
and impedance d): it does no work and is no port; its force f_n = -D_n jar_n = m g / 2 inside
the cone, and rises with the slip on the cone's surface. Coefficients, all graph parameters:
D_t = m_c = 1/R_t, B = c / m_c, D_n = m_c / impratio, mu_f = mu and the regularised cone's
mu_f / sqrt(impratio).

With the normal dynamics (``wheel_cone_on_floor``; the graph of ``reference.robot``'s
``_floor_graph``) the height is free: the chassis gains its vertical junction 1_z (flow vz, I:m_z
= m, Se:weight = -m g, integrator z: the height above the wheels' touching the floor, the
penetration x = -z; margin 0) and each field a third port:

- ``normal``, on 1_z: flow vz. MuJoCo's normal row is J_n a = vz' with aref_n = -B vz - K d(x)
  dist, dist = z (``mj_referenceConstraint``): jar_n = vz' + B vz + K d(x) z; the port's effort
  resists, -f_n, so m vz' = -m g + f_n1 + f_n2.
- Every coefficient follows the penetration, as MuJoCo evaluates it at each step: d(x) the
  impedance of solimp (``getimpedance``: ``impedance``), R_n = (1 - d)/d A (``mj_makeImpedance``,
  A = 1/m + l^2 / (3 Iz), ``ddxval.soft_contact``), D_n = 1/R_n, D_t = impratio D_n; B and K
  from solref after refsafe (K = 0 on the friction rows).
- The contact point sits half-way in, rho = r - x/2 = r + z/2: each wheel's TF_r has that
  modulus, so the slip's rate the engine derives, d(rho w - v + s l omega)/dt, holds rho' w =
  vz w / 2, which MuJoCo's J a = a_f - s l omega' - rho w' leaves out (no J-dot v): the forward
  row's jar_f = -(slip' - vz w / 2 + u omega) - B slip.

The fields then solve MuJoCo's primal stationarity M (a - a0) = J^T f(J a - aref) on all six rows
of both wheels at once, the cone projection coupling each wheel's normal and tangential rows.
A field may also carry one zone of the projection alone (``ZONES``): the bottom zone, every row
its own damper f = -D jar (affine in the rates: the engine eliminates it without Newton; where
its forces lie inside both cones it is the primal problem's solution, the problem being convex),
or the top zone, no force (off the floor: the chassis falls, the wheels spin freely, the flight
mode of ``reference.cone``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from bgmodel.elements import IR, Element
from bgmodel.expr import Expr, absolute, exp, log, minimum, piecewise, sqrt

Zone = Literal["cone", "bottom", "top"]
ZONES: tuple[str, ...] = ("cone", "bottom", "top")
"""A field's law: the whole projection onto the cone, or its bottom or top zone alone."""
TANGENT_FLOOR_M2_S4 = 1e-200
"""Added under |jar_t|^2: the middle zone divides by |jar_t|, and every piece of a piecewise law
is evaluated (at rest jar_t = 0, in the bottom zone). The middle zone needs
|jar_t| > mu^2 |jar_n| / mu_f > 0, and a floor 1e-100 m/s^2 under |jar_t| changes no value
above 1e-92 m/s^2: round-off."""


def elliptic_cone_force(
    jar: tuple[Expr, Expr, Expr], d_normal: Expr, d_tangent: Expr, mu_f: Expr, mu: Expr
) -> tuple[Expr, Expr, Expr]:
    """MuJoCo's contact force f = -ds/djar (normal, tangent 1, tangent 2), N, of one contact's
    jar, m/s^2 (``reference.cone_solver``): top zone jar_n >= mu_f t, none; bottom zone
    mu^2 jar_n + mu_f t <= 0, -D jar; else on the cone, f_n = (mu_f t - jar_n) D_n / (1 + mu^2)
    and f_t = -mu_f f_n jar_t / t (t = |jar_t|)."""
    jn, j1, j2 = jar
    t = sqrt(j1 * j1 + j2 * j2 + TANGENT_FLOOR_M2_S4)
    top, bottom = jn - mu_f * t >= 0.0, mu * mu * jn + mu_f * t <= 0.0
    normal = d_normal / (1.0 + mu * mu) * (mu_f * t - jn)
    slide = mu_f * normal / t

    def zoned(inside: Expr, on_cone: Expr) -> Expr:
        return piecewise((0.0, top), (inside, bottom), otherwise=on_cone)

    return (zoned(-d_normal * jn, normal), zoned(-d_tangent * j1, -slide * j1),
            zoned(-d_tangent * j2, -slide * j2))  # fmt: skip


def impedance(x: Expr, solimp: tuple[Expr, Expr, Expr, Expr, Expr]) -> Expr:
    """MuJoCo's impedance d(x) at violation x, m (``ddxval.soft_contact.SoftConstraint``'s
    ``impedance``, from getimpedance) of the graph's solimp = (dmin, dmax, width, mid, power):
    with h = min(|x| / width, 1), y = h^p / mid^(p - 1) for h <= mid, else
    1 - (1 - h)^p / (1 - mid)^(p - 1), and d = dmin + y (dmax - dmin). The powers of a
    parameter p are written exp(p log h) (a power's exponent is a number in ``bgmodel.expr``):
    exp(-inf) = 0 at h = 0, and h <= 1 keeps log(1 - h) off negative numbers."""
    dmin, dmax, width, mid, p = solimp
    h = minimum(absolute(x) / width, 1.0)
    low = exp(p * log(h) - (p - 1.0) * log(mid))
    high = 1.0 - exp(p * log(1.0 - h) - (p - 1.0) * log(1.0 - mid))
    return dmin + piecewise((low, h <= mid), otherwise=high) * (dmax - dmin)


@dataclass(frozen=True)
class NormalRow:
    """A wheel's normal row with the chassis' height free (module docstring).

    Attributes:
        height: the chassis' height z, m (a state; the penetration is x = -z).
        impedance: d(x) (``impedance``).
        inverse_inertia: A, 1/kg: the regulariser R_n = (1 - d)/d A.
        damping, stiffness: solref's B (1/s) and K (1/s^2) after refsafe.
        wheel: the wheel's speed w, rad/s (its lever's rate vz / 2 times w is taken back).
    """

    height: Expr
    impedance: Expr
    inverse_inertia: Expr
    damping: Expr
    stiffness: Expr
    wheel: Expr


def wheel_cone(
    name: str,
    coefficients: tuple[Expr, Expr, Expr, Expr, Expr],
    v: Expr,
    omega: Expr,
) -> Element:
    """A wheel's cone as an IR-field on (slip, lateral), the height held (module docstring).

    Args:
        name: the field's name.
        coefficients: m_c = D_t (kg), c = B D_t (N s/m), impratio, mu_f and a_n (m/s^2).
        v, omega: the chassis' forward speed (m/s) and yaw rate (rad/s) signals.
    """
    m_c, c, impratio, mu_f, a_n = coefficients
    damping = c / m_c

    def law(rates: tuple[Expr, ...], flows: tuple[Expr, ...], _: tuple[Expr, ...]) -> list[Expr]:
        (slip_rate, u_rate), (slip, u) = rates, flows
        jar = (-a_n, -(slip_rate + u * omega) - damping * slip, u_rate + v * omega + damping * u)
        _, forward, lateral = elliptic_cone_force(jar, m_c / impratio, m_c, mu_f,
                                                  mu_f / sqrt(impratio))  # fmt: skip
        return [forward, -lateral]

    return IR(name, 2, law)


def zone_force(zone: Zone, jar: tuple[Expr, Expr, Expr], d_normal: Expr, d_tangent: Expr,
               mu_f: Expr, mu: Expr) -> tuple[Expr, ...]:  # fmt: skip
    """A contact's force (normal, tangent 1, tangent 2), N, in ``zone``: the projection
    (``elliptic_cone_force``), its bottom zone -D jar alone, or its top zone, none."""
    if zone == "bottom":
        return (-d_normal * jar[0], -d_tangent * jar[1], -d_tangent * jar[2])
    if zone == "top":
        return (0.0, 0.0, 0.0)  # type: ignore[return-value]
    return elliptic_cone_force(jar, d_normal, d_tangent, mu_f, mu)


def wheel_cone_on_floor(name: str, normal: NormalRow, cone: tuple[Expr, Expr], v: Expr,
                        omega: Expr, zone: Zone = "cone") -> Element:  # fmt: skip
    """A wheel's cone as an IR-field on (slip, lateral, normal), the height free (module
    docstring), its law the projection or one zone of it (``zone_force``); ``cone`` is
    (impratio, mu_f), ``v``, ``omega`` as ``wheel_cone``'s."""
    impratio, mu_f = cone
    d = normal.impedance
    d_normal = d / ((1.0 - d) * normal.inverse_inertia)
    b = normal.damping

    def law(rates: tuple[Expr, ...], flows: tuple[Expr, ...], _: tuple[Expr, ...]) -> list[Expr]:
        (slip_rate, u_rate, vz_rate), (slip, u, vz) = rates, flows
        jar = (vz_rate + b * vz + normal.stiffness * d * normal.height,
               -(slip_rate - 0.5 * vz * normal.wheel + u * omega) - b * slip,
               u_rate + v * omega + b * u)  # fmt: skip
        force = zone_force(zone, jar, d_normal, impratio * d_normal, mu_f,
                           mu_f / sqrt(impratio))  # fmt: skip
        return [force[1], -force[2], -force[0]]

    return IR(name, 3, law)
