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
"""

from __future__ import annotations

from bgmodel.elements import IR, Element
from bgmodel.expr import Expr, piecewise, sqrt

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


def wheel_cone(
    name: str,
    coefficients: tuple[Expr, Expr, Expr, Expr, Expr],
    v: Expr,
    omega: Expr,
) -> Element:
    """A wheel's cone as an IR-field on (slip, lateral) (module docstring).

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
