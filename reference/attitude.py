"""The free chassis' attitude in the reference: its pitch and roll on the contacts' sinks move
its centre of mass over the axle.

A free chassis stands on its wheels' and casters' soft contacts. As their loads move (the roll
load transfer between the wheels, the pitch load transfer between the wheels and one caster),
their sinks follow, and the rigid chassis rolls and pitches with them. Sphere wheels touch the
floor right below their centres, so the axle stays over the wheels' contact points; a point of
the chassis z above the axle swings over them. With wheel j's sink change ds_j (-2 its lever's
shift, ``reference.robot.rolling_levers``: the lever is r - s/2) the roll, right side down, is

    psi = (ds_2 - ds_1) / (2 l),

which moves the chassis' inertial centre (``reference.casters``: (x_i, z_i) in the chassis'
frame) sideways by E = -L psi (to the right in a left turn), L = z_i cos(phi_0) - x_i
sin(phi_0) its height above the axle on the chassis pitched by phi_0 at rest. On one caster
(the pitch load transfer's chassis, ``ReferenceOptions.pitch_arm_m``) the caster carries what
the wheels give up, dN_c = -(q_1 + q_2) (q_j the wheels' lagged load changes: the weight is
unchanged, the caster's sink taken to follow with the wheels' lag), and sinks by
ds_c = s'_c dN_c + s''_c dN_c^2 (its sink's slope and half curvature in its load at rest). The
caster's sink is s_c = r_c - z_o - z_c cos(phi) + x_c sin(phi) for the axle's height
z_o = r - mean(s_j) and the pitch phi (nose down), so

    dphi = (ds_c - mean(ds_j)) / a_c,   a_c = x_c cos(phi_0) + z_c sin(phi_0),

and the inertial centre, x_i cos(phi) + z_i sin(phi) ahead of the axle, moves ahead by
L dphi, the same L. (Accelerating, the wheels take load from a caster ahead: the nose rises
and a centre of mass above the axle moves back; a caster behind has a negative a_c.)

In the graph the chassis' inertial centre is then at D = d + L dphi ahead of the axle and
E beside it (``reference.robot.chassis`` with ``attitude``): its velocity (v - E omega,
u + D omega) through modulated transformers, which hand the yaw D times the lateral and -E
times the longitudinal force it takes, the turning chassis' whole coupling. The centre's own
motion over the chassis (its rates dD/dt, dE/dt, micrometres per second, whose forces
M (d2D/dt2 - omega dE/dt, d2E/dt2 + omega dD/dt) the closed form puts at 2.7 um of
geared_spheres' 10 s turn) is left out.
"""

from __future__ import annotations

from bgmodel.expr import Expr, symbol
from ddxval.parameters import RobotParameters
from ddxval.reference.options import ReferenceOptions

ATTITUDE_PARAMETERS = ("k_e", "k_d0", "k_d1", "k_d2")
"""The attitude's coefficients: E = k_e (shift_1 - shift_2) and D - d = k_d0 (shift_1 +
shift_2) + k_d1 Q + k_d2 Q^2, Q = q_1 + q_2 (``offsets``)."""


def _shift(load: Expr) -> Expr:
    """A wheel's lever shift at the lagged load change ``load`` (``rolling_levers``)."""
    slope, curve = symbol("rho_N", "param"), symbol("rho_NN", "param")
    cubic = symbol("rho_NNN", "param")
    return slope * load + curve * load * load + cubic * load * load * load


def offsets() -> tuple[Expr, Expr]:
    """(D - d, E): the inertial centre's moves ahead of and beside its rest place (module
    docstring), as expressions of the wheels' lagged load changes (states ``load1``,
    ``load2`` of ``rolling_levers``) and the parameters ``ATTITUDE_PARAMETERS``: the lever
    shift of wheel j is -ds_j / 2, so psi = (shift_1 - shift_2) / l, E = -L psi, and
    dphi = (shift_1 + shift_2 + ds_c) / a_c."""
    q1, q2 = symbol("load1", "state"), symbol("load2", "state")
    shift1, shift2 = _shift(q1), _shift(q2)
    k_e, k_d0, k_d1, k_d2 = (symbol(name, "param") for name in ATTITUDE_PARAMETERS)
    total = q1 + q2
    ahead = k_d0 * (shift1 + shift2) + k_d1 * total + k_d2 * total * total
    return ahead, k_e * (shift1 - shift2)


def attitude_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """``ATTITUDE_PARAMETERS`` of the options' geometry (module docstring): k_e = -L / l;
    with a caster arm a_c, k_d0 = L / a_c, k_d1 = -L s'_c / a_c, k_d2 = L s''_c / a_c."""
    height, arm = options.cm_height_m, options.caster_arm_m
    values = dict.fromkeys(ATTITUDE_PARAMETERS, 0.0)
    values["k_e"] = -height / parameters.half_axle_m
    if arm != 0.0:
        values["k_d0"] = height / arm
        values["k_d1"] = -height * options.caster_sink_slope_m_per_N / arm
        values["k_d2"] = height * options.caster_sink_curve_m_per_N2 / arm
    return values
