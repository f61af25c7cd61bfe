"""MuJoCo's soft wheel-floor contact, in closed form, for the planar twin.

Both sides use this: the MuJoCo twin validates its constraint settings with ``SoftConstraint``,
and the bond-graph reference's ``soft`` contact law takes its coefficients from
``soft_contact``, so that the reference can reproduce, term by term, what MuJoCo's contact does
to the robot. Nothing here runs MuJoCo; every number follows from the settings and the robot
parameters by the formulas below.

Where the formulas come from (MuJoCo's "Computation" chapter, section "Soft constraints", and
its C source, ``engine_core_constraint.c``: ``getimpedance``, ``mj_makeImpedance``,
``mj_diagApprox``, ``mj_referenceConstraint``; ``engine_setconst.c``: ``body_invweight0``):

- Impedance d(x) of a constraint at violation x (``solimp = dmin, dmax, width, mid, power``):
  with y = a (x/width)^power for x/width <= mid (a = mid^(1-power)), else
  y = 1 - b (1 - x/width)^power (b = (1-mid)^(1-power)), d = dmin + y (dmax - dmin); d = dmax
  from x >= width on.
- Reference acceleration of a row, aref = -B (J v) - K d(x) x, with (standard ``solref``
  timeconst, dampratio, timeconst raised to >= 2 timestep unless refsafe is off)
  B = 2 / (dmax timeconst), K = 1 / (dmax^2 timeconst^2 dampratio^2); friction rows of an
  elliptic cone have K = 0.
- Regulariser R = (1 - d)/d * A of each row, A the diagonal approximation of the inverse
  inertia J M^-1 J^T: for a contact, the sum of both bodies' ``body_invweight0`` translational
  entries (the floor's is 0). The friction rows then get R_f = R_n / impratio.
- Inside the friction cone, every row's force solves J qacc = aref - R f (the quadratic zone of
  the elliptic-cone cost: each row independent), i.e. f = (aref - J qacc) / R.

What that means for the planar twin (slides x, y, z and a yaw hinge at the axle midpoint, which is
the centre of mass; total mass m and yaw inertia Iz booked exactly):

- ``body_invweight0`` of a wheel is the mean diagonal of the translational J M^-1 J^T at its
  centre, (0, +-l, 0) from the yaw axis: M = diag(m, m, m, Iz, J, J) there (no cross terms, the
  masses being symmetric about the axle midpoint), so A = (1/m + l^2/Iz + 1/m + 1/m) / 3 =
  1/m + l^2 / (3 Iz).
- At rest, the normal row holds N = m g / 2 per wheel with qacc = 0 and J v = 0, so
  N = K d(s) s / R_n(s) = K d(s)^2 s / ((1 - d(s)) A): one equation for the sink s (solved
  here by bracketing; the left side is increasing in s).
- MuJoCo places the contact point half-way through the penetration, so the wheel rolls about a
  point r - s/2 from its centre: the rolling radius.
- A friction row has no stiffness term: a steady tangential force F needs a creep velocity
  R_f F / B, i.e. friction is a linear damper B / R_f on the contact point's sliding velocity,
  plus an inertia-like term: the force also resists J qacc with weight 1 / R_f. MuJoCo leaves
  the J-dot v term out of contact rows, so J qacc is the acceleration of the wheel's material
  point at the contact, including the chassis' centripetal acceleration v omega while it turns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq

from ddxval.errors import ParameterError
from ddxval.parameters import RobotParameters


def _positive(where: str, name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number > 0", where)
    if value <= 0:
        raise ParameterError(name, value, "a finite number > 0", where)
    return float(value)


@dataclass(frozen=True)
class SoftConstraint:
    """MuJoCo's constraint settings of the wheel-floor contact (as in its XML and mjOption).

    Attributes:
        solref: (timeconst_s, dampratio), MuJoCo's standard reference format.
        solimp: impedance (dmin, dmax, width_m, midpoint, power).
        impratio: ratio of frictional to normal constraint impedance (R_f = R_n / impratio).
        timestep_s: the simulation step; it enters through refsafe (timeconst >= 2 timestep).
    """

    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    impratio: float = 1.0
    timestep_s: float = 0.001

    def __post_init__(self) -> None:
        where = "soft constraint"
        if not isinstance(self.solref, (tuple, list)) or len(self.solref) != 2:
            raise ParameterError(
                "solref", self.solref, "two numbers (timeconst_s, dampratio)", where
            )
        if not isinstance(self.solimp, (tuple, list)) or len(self.solimp) != 5:
            raise ParameterError("solimp", self.solimp, "five numbers", where)
        solref = tuple(_positive(where, f"solref[{i}]", v) for i, v in enumerate(self.solref))
        for i, value in enumerate(self.solimp):
            _positive(where, f"solimp[{i}]", value)
        solimp = tuple(float(v) for v in self.solimp)
        dmin, dmax, width, mid, power = solimp
        if not (dmin <= dmax < 1):
            raise ParameterError("solimp", solimp, "0 < dmin <= dmax < 1", where)
        if not (width > 0 and 0 < mid < 1 and power >= 1):
            raise ParameterError("solimp", solimp, "width > 0, 0 < midpoint < 1, power >= 1", where)
        object.__setattr__(self, "solref", solref)
        object.__setattr__(self, "solimp", solimp)
        object.__setattr__(self, "impratio", _positive(where, "impratio", self.impratio))
        object.__setattr__(self, "timestep_s", _positive(where, "timestep_s", self.timestep_s))

    @property
    def timeconst_s(self) -> float:
        """solref's time constant after MuJoCo's refsafe rule, max(timeconst, 2 timestep)."""
        return max(self.solref[0], 2.0 * self.timestep_s)

    @property
    def damping_1_s(self) -> float:
        """B = 2 / (dmax timeconst), 1/s: the reference acceleration's velocity gain."""
        return 2.0 / (self.solimp[1] * self.timeconst_s)

    @property
    def stiffness_1_s2(self) -> float:
        """K = 1 / (dmax^2 timeconst^2 dampratio^2), 1/s^2 (normal rows only)."""
        dmax, (_, dampratio) = self.solimp[1], self.solref
        return 1.0 / (dmax**2 * self.timeconst_s**2 * dampratio**2)

    def impedance(self, violation_m: float) -> float:
        """d(x): MuJoCo's impedance at constraint violation ``violation_m`` >= 0 (getimpedance)."""
        dmin, dmax, width, mid, power = self.solimp
        if dmin == dmax:
            return 0.5 * (dmin + dmax)
        x = abs(violation_m) / width
        if x >= 1.0:
            return dmax
        if x <= mid:
            y = x**power / mid ** (power - 1.0)
        else:
            y = 1.0 - (1.0 - x) ** power / (1.0 - mid) ** (power - 1.0)
        return dmin + y * (dmax - dmin)


@dataclass(frozen=True)
class SoftContact:
    """The coefficients of MuJoCo's contact on one wheel of the twin at rest.

    Attributes:
        sink_m: the wheel's penetration into the floor under its load (m g / 2: planar twin).
        impedance: d(sink).
        inverse_inertia_1_kg: A, MuJoCo's diagonal approximation (1/m + l^2 / (3 Iz): planar).
        normal_regulariser_1_kg: R_n = (1 - d)/d * A.
        friction_regulariser_1_kg: R_f = R_n / impratio.
        damping_1_s: B of the reference acceleration.
        rolling_radius_m: r - sink/2, the lever arm of the contact point.
    """

    sink_m: float
    impedance: float
    inverse_inertia_1_kg: float
    normal_regulariser_1_kg: float
    friction_regulariser_1_kg: float
    damping_1_s: float
    rolling_radius_m: float

    @property
    def creep_damping_N_s_per_m(self) -> float:
        """B / R_f: the friction force per unit sliding velocity of the contact point."""
        return self.damping_1_s / self.friction_regulariser_1_kg

    @property
    def contact_mass_kg(self) -> float:
        """1 / R_f: how strongly a friction row resists the contact point's acceleration."""
        return 1.0 / self.friction_regulariser_1_kg


@dataclass(frozen=True)
class WheelSupport:
    """How each wheel of the twin rests on the floor, where that is not the planar twin's
    m g / 2 and A = 1/m + l^2 / (3 Iz) (the free chassis on casters: ``ddxval.mjcf.support``).

    Attributes:
        normal_load_N: each wheel's normal load at rest, N.
        inverse_inertia_1_kg: A, MuJoCo's diagonal approximation of the wheel contact's
            inverse inertia (the wheel body's ``body_invweight0``), 1/kg.
    """

    normal_load_N: float
    inverse_inertia_1_kg: float

    def __post_init__(self) -> None:
        where = "wheel support"
        object.__setattr__(self, "normal_load_N", _positive(where, "normal_load_N",
                                                            self.normal_load_N))  # fmt: skip
        object.__setattr__(self, "inverse_inertia_1_kg", _positive(
            where, "inverse_inertia_1_kg", self.inverse_inertia_1_kg))  # fmt: skip


def planar_inverse_inertia_1_kg(parameters: RobotParameters) -> float:
    """A = 1/m + l^2 / (3 Iz): a wheel contact's inverse inertia in the planar twin."""
    p = parameters
    return 1.0 / p.mass_kg + p.half_axle_m**2 / (3.0 * p.yaw_inertia_kg_m2)


def planar_support(parameters: RobotParameters) -> WheelSupport:
    """The planar twin's wheel support: m g / 2 on each wheel, A = 1/m + l^2 / (3 Iz)."""
    return WheelSupport(parameters.wheel_normal_load_N, planar_inverse_inertia_1_kg(parameters))


def rest_force_N(constraint: SoftConstraint, sink_m: float, inverse_inertia_1_kg: float) -> float:
    """The normal force of a resting contact (J v = 0, qacc = 0) sunk by ``sink_m``:
    f = aref / R = K d(s)^2 s / ((1 - d(s)) A); 0 where it does not touch (s <= 0)."""
    if sink_m <= 0.0:
        return 0.0
    d = constraint.impedance(sink_m)
    return constraint.stiffness_1_s2 * d * d * sink_m / ((1.0 - d) * inverse_inertia_1_kg)


def rest_sink_m(constraint: SoftConstraint, load_N: float, inverse_inertia_1_kg: float,
                limit_m: float) -> float:  # fmt: skip
    """The sink s at which a resting contact of weight A carries ``load_N`` (``rest_force_N``
    = load, increasing in s; solved by bracketing on (0, limit_m])."""

    def excess_force(sink: float) -> float:
        return rest_force_N(constraint, sink, inverse_inertia_1_kg) - load_N

    if excess_force(limit_m) <= 0.0:
        raise ParameterError(
            "solref", constraint.solref, "a contact stiff enough to hold the wheel above its axle"
        )
    return float(brentq(excess_force, 0.0, limit_m, xtol=1e-18, rtol=4 * 2.0**-52, maxiter=200))


LOAD_STEP = 1e-3
"""Relative load step of the central differences of the sink s(N) (``lever_load_coefficients``)."""


def lever_load_coefficients(
    constraint: SoftConstraint, support: WheelSupport, wheel_radius_m: float
) -> tuple[float, float]:
    """(rho_N, rho_NN): how a wheel's lever arm rho(N) = r - s(N)/2 follows its load about the
    rest load N_0, rho = rho(N_0) + rho_N dN + rho_NN dN^2, i.e. rho_N = -s'(N_0)/2 and
    rho_NN = -s''(N_0)/4, by central differences of ``rest_sink_m`` (a step of LOAD_STEP N_0:
    the truncation error is of order LOAD_STEP^2)."""
    load, a = support.normal_load_N, support.inverse_inertia_1_kg
    step = LOAD_STEP * load
    sinks = [rest_sink_m(constraint, load + k * step, a, wheel_radius_m) for k in (-1, 0, 1)]
    slope = (sinks[2] - sinks[0]) / (2.0 * step)
    curve = (sinks[2] - 2.0 * sinks[1] + sinks[0]) / step**2
    return -0.5 * slope, -0.25 * curve


def lever_load_cubic_coefficient(
    constraint: SoftConstraint, support: WheelSupport, wheel_radius_m: float
) -> float:
    """rho_NNN = -s3(N_0)/12, s3 the sink's third derivative in the load: the third-order term
    of a wheel's lever arm r - s(N)/2 about its rest load (``lever_load_coefficients`` gives
    the first two), by the central difference (s(N+2h) - 2 s(N+h) + 2 s(N-h) - s(N-2h)) /
    (2 h^3), h = LOAD_STEP N_0.

    The roll load transfer moves the two wheels' loads by -+dN/2: the even terms of the lever
    cancel in the levers' difference, which turns the robot, and the odd ones add. Where the
    sink's law is not linear (d(s) varies) the cubic term is 1e-4 of the linear one at 10/15 V
    on two casters, which over the 20 s turn is about a micrometre of the final position.
    """
    load, a = support.normal_load_N, support.inverse_inertia_1_kg
    step = LOAD_STEP * load
    sinks = [rest_sink_m(constraint, load + k * step, a, wheel_radius_m) for k in (-2, -1, 1, 2)]
    third = (sinks[3] - 2.0 * sinks[2] + 2.0 * sinks[1] - sinks[0]) / (2.0 * step**3)
    return -third / 12.0


def regulariser_ratio(constraint: SoftConstraint, rest_sink_m: float, sink_m: float) -> float:
    """R(s_0) / R(s): how much stiffer a contact's friction rows are at sink ``sink_m`` than at
    its rest sink, R = (1 - d)/d A (A cancels: the same contact), so the creep B/R_f and the
    contact mass 1/R_f both scale by it (R_f = R_n / impratio)."""
    d0, d = constraint.impedance(rest_sink_m), constraint.impedance(sink_m)
    return d * (1.0 - d0) / ((1.0 - d) * d0)


def creep_load_coefficients(
    constraint: SoftConstraint, support: WheelSupport, wheel_radius_m: float
) -> tuple[float, float]:
    """(f_N, f_NN): the square root of a wheel's creep factor g(N) = R(s(N_0)) / R(s(N))
    (``regulariser_ratio``) about its rest load N_0, sqrt(g) = 1 + f_N dN + f_NN dN^2, by
    central differences (a step of LOAD_STEP N_0, as ``lever_load_coefficients``).

    MuJoCo evaluates the impedance d at each contact's current sink, so its regularisers, and
    with them the creep B/R_f and the contact mass 1/R_f, follow the wheel's load: a wheel
    carrying more sinks deeper, where d is larger and R smaller. The reference scales each
    wheel's friction rows by g = (1 + f_N dN + f_NN dN^2)^2 (``reference.robot``: a modulated
    transformer of that root between the contact and its rows keeps the graph power-conserving).
    """
    load, a = support.normal_load_N, support.inverse_inertia_1_kg
    step = LOAD_STEP * load
    sinks = [rest_sink_m(constraint, load + k * step, a, wheel_radius_m) for k in (-1, 0, 1)]
    roots = [math.sqrt(regulariser_ratio(constraint, sinks[1], s)) for s in sinks]
    slope = (roots[2] - roots[0]) / (2.0 * step)
    curve = (roots[2] - 2.0 * roots[1] + roots[0]) / step**2
    return slope, 0.5 * curve


def sink_lag_s(
    parameters: RobotParameters, constraint: SoftConstraint, support: WheelSupport
) -> float:
    """tau_n = B / (R_n dN/ds): how long a wheel's sink takes to follow a change of its load.

    The normal row's force is (aref - J qacc) / R_n with aref = B ds/dt + K d(s) s (s the sink,
    J v = -ds/dt): N = G(s) / A + (B / R_n) ds/dt, the static law plus a damper (J qacc, the
    sink's acceleration, is negligible at this pace). About the rest sink, a load change dN
    moves the sink as dN / (dN/ds) through a first-order lag of time constant
    (B / R_n) / (dN/ds); dN/ds by a central difference of ``rest_force_N`` (step LOAD_STEP s).
    """
    contact = soft_contact(parameters, constraint, support)
    sink, a = contact.sink_m, support.inverse_inertia_1_kg
    step = LOAD_STEP * sink
    slope = (rest_force_N(constraint, sink + step, a)
             - rest_force_N(constraint, sink - step, a)) / (2.0 * step)  # fmt: skip
    return contact.damping_1_s / (contact.normal_regulariser_1_kg * slope)


def soft_contact(
    parameters: RobotParameters,
    constraint: SoftConstraint,
    support: WheelSupport | None = None,
    points: int = 1,
) -> SoftContact:
    """MuJoCo's contact coefficients for the twin of ``parameters`` (module docstring): the
    planar twin's, or those of a wheel resting as ``support`` says (its load sets the sink,
    and with it d and the rolling radius; its A the regularisers).

    With ``points`` > 1, those of each of the wheel's contact points, all at one depth below
    its centre (a cylinder's or a capsule's two on the level planar twin:
    ``ddxval.mjcf.contact_points``): at rest every point's normal row holds G(s)/A at the
    common sink s, A the wheel body's (MuJoCo's diagonal approximation takes the body's
    ``body_invweight0``, the same for each of its contacts), so each carries load / points and
    sinks by ``rest_sink_m`` of that share; its impedance d(s), its regularisers and its
    rolling radius r - s/2 follow from that sink."""
    p = parameters
    support = planar_support(p) if support is None else support
    if isinstance(points, bool) or not isinstance(points, int) or points < 1:
        raise ParameterError("points", points, "an integer >= 1", "soft contact")
    inverse_inertia = support.inverse_inertia_1_kg
    load = support.normal_load_N / points
    sink = rest_sink_m(constraint, load, inverse_inertia, p.wheel_radius_m)
    d = constraint.impedance(sink)
    normal = (1.0 - d) / d * inverse_inertia
    return SoftContact(
        sink_m=sink,
        impedance=d,
        inverse_inertia_1_kg=inverse_inertia,
        normal_regulariser_1_kg=normal,
        friction_regulariser_1_kg=normal / constraint.impratio,
        damping_1_s=constraint.damping_1_s,
        rolling_radius_m=p.wheel_radius_m - 0.5 * sink,
    )


def contact_regulariser_at_surface_1_kg(
    parameters: RobotParameters, constraint: SoftConstraint
) -> float:
    """R(0) = (1 - dmin)/dmin * A: a wheel's normal regulariser where it just touches the floor."""
    inverse_inertia = planar_inverse_inertia_1_kg(parameters)
    d = constraint.impedance(0.0)
    return (1.0 - d) / d * inverse_inertia


def cone_mu_squared(parameters: RobotParameters, constraint: SoftConstraint) -> float:
    """mu^2 of MuJoCo's regularised cone: mu_f^2 R_t / R_n = mu_f^2 / impratio."""
    return parameters.friction_coefficient**2 / constraint.impratio


@dataclass(frozen=True)
class StraightSkid:
    """Both wheels sliding alike in a straight line at the floor's surface (x = 0, vz = 0),
    in MuJoCo's elliptic cone (the middle zone; module docstring of ``reference.cone``).

    Attributes:
        normal_force_N: each wheel's on-contact normal force f_n.
        lifts: whether the contact cannot hold (2 f_n > m g: the chassis is pushed up).
        contact_share: lam = m g / (2 f_n), the sliding mode's share of time in contact
            (1 where the contact holds).
        transmitted_friction_N: each wheel's time-averaged friction, lam mu_f f_n (= mu_f m g / 2
            in the sliding mode: the mean normal load is m g / 2).
    """

    normal_force_N: float
    lifts: bool
    contact_share: float
    transmitted_friction_N: float


def straight_skid(
    parameters: RobotParameters,
    constraint: SoftConstraint,
    free_tangential_jar_m_s2: float,
    contact_point_inverse_mass_1_kg: float,
) -> StraightSkid:
    """The straight skid's normal force, lift and contact share, in closed form.

    Derivation, at x = 0 (d = dmin, R_n = R(0), aref_n = 0) and vz = 0, every row of the two
    wheels alike: jar_n = a_z; the tangential jar_t = q + kappa f_t, with q the value without
    friction (``free_tangential_jar_m_s2``: the contact point's acceleration from the motors plus
    B times its sliding velocity) and kappa = ``contact_point_inverse_mass_1_kg`` the contact
    point's acceleration per unit friction force of each wheel (2/m + rho^2/J on a straight
    run: both wheels push the chassis). In the middle zone, with c = 1 / (R(0) (1 + mu^2)):
    f_n = c (mu_f |jar_t| - a_z), f_t = -mu_f f_n sign(q), so |jar_t| = |q| - kappa mu_f f_n and
    m a_z = 2 f_n - m g. Hence

        f_n = c (mu_f |q| + g) / (1 + c mu_f^2 kappa + 2 c / m),

    and the contact lifts (a_z > 0) iff mu_f |q| > N (R(0) (1 + mu^2) + mu_f^2 kappa),
    N = m g / 2: with the contact point not accelerating (a steady slide at speed u_t,
    |jar_t| = B |u_t|) iff mu_f B |u_t| > N R(0) (1 + mu^2). Inside the cone (the bottom zone:
    mu^2 a_z + mu_f |jar_t| <= 0 at the solution) nothing lifts and this does not apply.
    """
    p = parameters
    c = 1.0 / (contact_regulariser_at_surface_1_kg(p, constraint)
               * (1.0 + cone_mu_squared(p, constraint)))  # fmt: skip
    mu, g, m = p.friction_coefficient, p.gravity_m_s2, p.mass_kg
    kappa = contact_point_inverse_mass_1_kg
    fn = c * (mu * abs(free_tangential_jar_m_s2) + g) / (1.0 + c * mu * mu * kappa + 2.0 * c / m)
    lifts = 2.0 * fn > m * g
    share = m * g / (2.0 * fn) if lifts else 1.0
    return StraightSkid(fn, lifts, share, share * mu * fn)


def steady_lift_slip_speed_m_s(parameters: RobotParameters, constraint: SoftConstraint) -> float:
    """The sliding speed u_t above which a steady straight slide (contact point not
    accelerating) lifts the wheels: u* = N R(0) (1 + mu^2) / (mu_f B) (``straight_skid``)."""
    p = parameters
    regulariser = contact_regulariser_at_surface_1_kg(p, constraint)
    return (p.wheel_normal_load_N * regulariser * (1.0 + cone_mu_squared(p, constraint))
            / (p.friction_coefficient * constraint.damping_1_s))  # fmt: skip
