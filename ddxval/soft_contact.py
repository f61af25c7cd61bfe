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

MuJoCo's pyramidal cone (``mjOption.cone``, MuJoCo's own default; ``SoftConstraint.cone``)
replaces a condim-3 contact's normal and two friction rows (``mj_instantiateContact``,
``mj_diagApprox``, ``mj_makeImpedance``):

- by 2 (dim - 1) = 4 unilateral edges J_e = J_n +- mu J_tk (k = 1, 2 the contact frame's
  tangents, mu the geom friction), each at the contact's distance: the normal's impedance d,
  and in aref the normal's stiffness, aref_e = -B J_e v - K d dist = aref_n +- mu aref_tk, so
  jar_e = J_e qacc - aref_e = jar_n +- mu jar_tk;
- each edge's diagonal approximation is (1 + mu^2) A, the first edge's regulariser
  R_0 = (1 - d)/d (1 + mu^2) A, and every edge gets R_e = 2 mu_r^2 R_0 with the regularised
  cone's mu_r^2 = mu^2 / impratio;
- an edge pushes only while its row is violated: f_e = max(0, -jar_e) / R_e (the primal cost
  1/2 min(0, jar_e)^2 / R_e), and the contact's force is f_n = sum f_e, f_tk = mu (f_k+ - f_k-).

While every edge is active the rows separate as the elliptic ones do: f_n = -2 (dim - 1) jar_n
/ R_e and f_tk = -2 mu^2 jar_tk / R_e, i.e. a normal regulariser R_n = R_e / (2 (dim - 1)) =
mu^2 (1 + mu^2) / ((dim - 1) impratio) (1 - d)/d A (the four edges share the normal: at
mu = 0.6 a quarter of the elliptic's at the same d, so the wheel sinks about a quarter as
deep) and a friction regulariser R_f = R_e / (2 mu^2) = (1 + mu^2) / impratio (1 - d)/d A,
(1 + mu^2) times the elliptic's at the same d: the creep B/R_f is lower, the wheels creep more.
The edge k- stays active while jar_n - mu jar_tk < 0; with the forces above that is
|f_tk| < mu f_n / (dim - 1) = mu f_n / 2 for each tangent: the linear law holds up to half the
friction limit along the frame's tangents. Beyond, edges go slack; the forces the four edges can
make, f_e >= 0, span the pyramid |f_t1| + |f_t2| <= mu f_n, and a wheel sliding at the floor's
surface, where only the edges opposing its slide push, has its friction on that face: along a
tangent mu f_n (the elliptic's limit), at 45 degrees to both mu f_n / sqrt(2).

The contact frame of a sphere on the floor is built from the normal (+z) alone
(``mju_makeFrame``): t1 is the world's y axis made orthogonal to the normal, +y, and
t2 = n x t1 = -x. It is fixed in the world: in the chassis' axes at heading theta, t1 = (sin,
cos) and t2 = (-cos, sin) (forward, lateral components), which matters only once an edge goes
slack.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, TypeVar, get_args

from scipy.optimize import brentq

from ddxval.errors import ParameterError
from ddxval.parameters import RobotParameters

T = TypeVar("T")
"""A float or an array of them (the frame's formulas hold elementwise)."""
Cone = Literal["elliptic", "pyramidal"]
CONES: tuple[str, ...] = get_args(Cone)
PYRAMID_TANGENTS = 2
"""The tangential directions of a condim-3 contact, dim - 1: its pyramid has 2 (dim - 1) = 4
edges, a pair per tangent (``mj_instantiateContact``)."""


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
        cone: MuJoCo's friction cone, ``elliptic`` or ``pyramidal`` (module docstring).
    """

    solref: tuple[float, float] = (0.02, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    impratio: float = 1.0
    timestep_s: float = 0.001
    cone: Cone = "elliptic"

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
        if self.cone not in CONES:
            raise ParameterError("cone", self.cone, "one of " + ", ".join(map(repr, CONES)), where)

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
        normal_regulariser_1_kg: R_n = (1 - d)/d * A (pyramidal: R_e / 4).
        friction_regulariser_1_kg: R_f = R_n / impratio (pyramidal: R_e / (2 mu^2)).
        damping_1_s: B of the reference acceleration.
        rolling_radius_m: r - sink/2, the lever arm of the contact point.
        edge_regulariser_1_kg: R_e of each edge of the pyramidal cone, or None (elliptic); the
            normal and friction regularisers are then those every edge active gives (module
            docstring).
    """

    sink_m: float
    impedance: float
    inverse_inertia_1_kg: float
    normal_regulariser_1_kg: float
    friction_regulariser_1_kg: float
    damping_1_s: float
    rolling_radius_m: float
    edge_regulariser_1_kg: float | None = None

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


def _normal_weight_1_kg(constraint: SoftConstraint, support: WheelSupport,
                        friction_coefficient: float) -> float:  # fmt: skip
    """The weight a wheel's rest sink takes its load with: A, times the pyramid's normal factor
    on the pyramidal cone (``normal_factor``: its normal row is its four edges')."""
    return normal_factor(constraint, friction_coefficient) * support.inverse_inertia_1_kg


def lever_load_coefficients(
    constraint: SoftConstraint, support: WheelSupport, wheel_radius_m: float,
    friction_coefficient: float, points: int = 1,
) -> tuple[float, float]:
    """(rho_N, rho_NN): how a wheel's lever arm rho(N) = r - s(N)/2 follows its load about the
    rest load N_0, rho = rho(N_0) + rho_N dN + rho_NN dN^2, i.e. rho_N = -s'(N_0)/2 and
    rho_NN = -s''(N_0)/4, by central differences of ``rest_sink_m`` (a step of LOAD_STEP N_0:
    the truncation error is of order LOAD_STEP^2), the contact's normal weight on its cone
    (``_normal_weight_1_kg``, which takes its friction coefficient). A wheel on ``points``
    contact points at one depth (``soft_contact``) sinks as each point under N / points."""
    load, a = support.normal_load_N, _normal_weight_1_kg(constraint, support, friction_coefficient)
    step = LOAD_STEP * load
    sinks = [rest_sink_m(constraint, (load + k * step) / points, a, wheel_radius_m)
             for k in (-1, 0, 1)]  # fmt: skip
    slope = (sinks[2] - sinks[0]) / (2.0 * step)
    curve = (sinks[2] - 2.0 * sinks[1] + sinks[0]) / step**2
    return -0.5 * slope, -0.25 * curve


def lever_load_cubic_coefficient(
    constraint: SoftConstraint, support: WheelSupport, wheel_radius_m: float,
    friction_coefficient: float, points: int = 1,
) -> float:
    """rho_NNN = -s3(N_0)/12, s3 the sink's third derivative in the load: the third-order term
    of a wheel's lever arm r - s(N)/2 about its rest load (``lever_load_coefficients`` gives
    the first two), by the central difference (s(N+2h) - 2 s(N+h) + 2 s(N-h) - s(N-2h)) /
    (2 h^3), h = LOAD_STEP N_0.

    The roll load transfer moves the two wheels' loads by -+dN/2: the even terms of the lever
    cancel in the levers' difference, which turns the robot, and the odd ones add. Where the
    sink's law is not linear (d(s) varies) the cubic term is 1e-4 of the linear one at 10/15 V
    on two casters, which over the 20 s turn is about a micrometre of the final position. On
    ``points`` contact points, as ``lever_load_coefficients``.
    """
    load, a = support.normal_load_N, _normal_weight_1_kg(constraint, support, friction_coefficient)
    step = LOAD_STEP * load
    sinks = [rest_sink_m(constraint, (load + k * step) / points, a, wheel_radius_m)
             for k in (-2, -1, 1, 2)]  # fmt: skip
    third = (sinks[3] - 2.0 * sinks[2] + 2.0 * sinks[1] - sinks[0]) / (2.0 * step**3)
    return -third / 12.0


def regulariser_ratio(constraint: SoftConstraint, rest_sink_m: float, sink_m: float) -> float:
    """R(s_0) / R(s): how much stiffer a contact's friction rows are at sink ``sink_m`` than at
    its rest sink, R = (1 - d)/d A (A cancels: the same contact), so the creep B/R_f and the
    contact mass 1/R_f both scale by it (R_f = R_n / impratio)."""
    d0, d = constraint.impedance(rest_sink_m), constraint.impedance(sink_m)
    return d * (1.0 - d0) / ((1.0 - d) * d0)


def creep_load_coefficients(
    constraint: SoftConstraint, support: WheelSupport, wheel_radius_m: float,
    friction_coefficient: float, points: int = 1,
) -> tuple[float, float]:
    """(f_N, f_NN): the square root of a wheel's creep factor g(N) = R(s(N_0)) / R(s(N))
    (``regulariser_ratio``) about its rest load N_0, sqrt(g) = 1 + f_N dN + f_NN dN^2, by
    central differences (a step of LOAD_STEP N_0, as ``lever_load_coefficients``).

    MuJoCo evaluates the impedance d at each contact's current sink, so its regularisers, and
    with them the creep B/R_f and the contact mass 1/R_f, follow the wheel's load: a wheel
    carrying more sinks deeper, where d is larger and R smaller. The reference scales each
    wheel's friction rows by g = (1 + f_N dN + f_NN dN^2)^2 (``reference.robot``: a modulated
    transformer of that root between the contact and its rows keeps the graph power-conserving).
    On ``points`` contact points each point's, its load N / points (``lever_load_coefficients``).
    """
    load, a = support.normal_load_N, _normal_weight_1_kg(constraint, support, friction_coefficient)
    step = LOAD_STEP * load
    sinks = [rest_sink_m(constraint, (load + k * step) / points, a, wheel_radius_m)
             for k in (-1, 0, 1)]  # fmt: skip
    roots = [math.sqrt(regulariser_ratio(constraint, sinks[1], s)) for s in sinks]
    slope = (roots[2] - roots[0]) / (2.0 * step)
    curve = (roots[2] - 2.0 * roots[1] + roots[0]) / step**2
    return slope, 0.5 * curve


def sink_lag_s(
    parameters: RobotParameters, constraint: SoftConstraint, support: WheelSupport,
    points: int = 1,
) -> float:
    """tau_n = B / (R_n dN/ds): how long a wheel's sink takes to follow a change of its load.

    The normal row's force is (aref - J qacc) / R_n with aref = B ds/dt + K d(s) s (s the sink,
    J v = -ds/dt): N = G(s) / A + (B / R_n) ds/dt, the static law plus a damper (J qacc, the
    sink's acceleration, is negligible at this pace). About the rest sink, a load change dN
    moves the sink as dN / (dN/ds) through a first-order lag of time constant
    (B / R_n) / (dN/ds); dN/ds by a central difference of ``rest_force_N`` (step LOAD_STEP s).
    On ``points`` contact points each point's (its share of the load through its own row): the
    wheel's load follows with the same lag.
    """
    contact = soft_contact(parameters, constraint, support, points)
    sink = contact.sink_m
    a = normal_factor(constraint, parameters.friction_coefficient) * support.inverse_inertia_1_kg
    step = LOAD_STEP * sink
    slope = (rest_force_N(constraint, sink + step, a)
             - rest_force_N(constraint, sink - step, a)) / (2.0 * step)  # fmt: skip
    return contact.damping_1_s / (contact.normal_regulariser_1_kg * slope)


def edge_factor(constraint: SoftConstraint, friction_coefficient: float) -> float:
    """R_e / ((1 - d)/d A) of a pyramid edge: 2 mu_r^2 (1 + mu^2), mu_r^2 = mu^2 / impratio."""
    mu2 = friction_coefficient * friction_coefficient
    return 2.0 * mu2 / constraint.impratio * (1.0 + mu2)


def normal_factor(constraint: SoftConstraint, friction_coefficient: float) -> float:
    """R_n / ((1 - d)/d A) of a contact's normal: 1 on the elliptic cone, the pyramid's edge
    factor shared by its 2 (dim - 1) edges, mu^2 (1 + mu^2) / ((dim - 1) impratio), on the
    pyramidal (while every edge is active: module docstring)."""
    if constraint.cone == "elliptic":
        return 1.0
    return edge_factor(constraint, friction_coefficient) / (2.0 * PYRAMID_TANGENTS)


def soft_contact(
    parameters: RobotParameters,
    constraint: SoftConstraint,
    support: WheelSupport | None = None,
    points: int = 1,
) -> SoftContact:
    """MuJoCo's contact coefficients for the twin of ``parameters`` (module docstring): the
    planar twin's, or those of a wheel resting as ``support`` says (its load sets the sink,
    and with it d and the rolling radius; its A the regularisers), on the constraint's cone
    (the pyramidal's while every edge is active).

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
    weight = normal_factor(constraint, p.friction_coefficient) * inverse_inertia
    load = support.normal_load_N / points
    sink = rest_sink_m(constraint, load, weight, p.wheel_radius_m)
    d = constraint.impedance(sink)
    normal = (1.0 - d) / d * weight
    friction, edge = normal / constraint.impratio, None
    if constraint.cone == "pyramidal":
        mu = p.friction_coefficient
        edge = edge_factor(constraint, mu) * (1.0 - d) / d * inverse_inertia
        friction = edge / (2.0 * mu * mu)
    return SoftContact(
        sink_m=sink,
        impedance=d,
        inverse_inertia_1_kg=inverse_inertia,
        normal_regulariser_1_kg=normal,
        friction_regulariser_1_kg=friction,
        damping_1_s=constraint.damping_1_s,
        rolling_radius_m=p.wheel_radius_m - 0.5 * sink,
        edge_regulariser_1_kg=edge,
    )


def frame_tangents(cos_heading: T, sin_heading: T) -> tuple[tuple[T, T], tuple[T, T]]:
    """The wheel contact frame's tangents t1 = +y, t2 = -x of the world (module docstring) in
    the chassis' axes at heading theta: ((sin, cos), (-cos, sin)) as (forward, lateral)
    components; floats or arrays."""
    return (sin_heading, cos_heading), (-cos_heading, sin_heading)


def frame_forces(forward_N: T, lateral_N: T, cos_heading: T, sin_heading: T) -> tuple[T, T]:
    """(f_t1, f_t2): a wheel's friction (forward, lateral in the chassis' axes) along the
    contact frame's tangents (``frame_tangents``)."""
    (t1f, t1l), (t2f, t2l) = frame_tangents(cos_heading, sin_heading)
    return t1f * forward_N + t1l * lateral_N, t2f * forward_N + t2l * lateral_N


def pyramid_active_limit_N(normal_N: T, friction_coefficient: float) -> T:
    """mu f_n / (dim - 1): the friction along each frame tangent up to which every edge of the
    pyramid stays active and its law is the linear one (module docstring)."""
    return friction_coefficient * normal_N / PYRAMID_TANGENTS


def pyramid_friction_limit_N(normal_N: float, friction_coefficient: float,
                             angle_rad: float) -> float:  # fmt: skip
    """The largest friction the pyramid transmits at ``angle_rad`` from the frame's first
    tangent, on its face |f_t1| + |f_t2| = mu f_n: mu f_n / (|cos| + |sin|)."""
    return friction_coefficient * normal_N / (abs(math.cos(angle_rad)) + abs(math.sin(angle_rad)))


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


def skid_regulariser_1_kg(parameters: RobotParameters, constraint: SoftConstraint) -> float:
    """1/c of a wheel sliding at the floor's surface (``straight_skid``): the weight of
    f_n = c (mu_f |jar_t| - jar_n) on the cone's surface. Elliptic (its middle zone):
    R(0) (1 + mu^2), mu^2 = mu_f^2 / impratio. Pyramidal, sliding along a frame tangent: only
    the edge opposing the slide pushes, f_n = (mu_f |jar_t| - jar_n) / R_e(0), so R_e(0) =
    2 mu_f^2 (1 + mu_f^2) / impratio R(0) (at mu_f = 0.1, 0.02 R(0): the pyramid lifts a
    sliding wheel at a 50th of the elliptic's slide)."""
    regulariser = contact_regulariser_at_surface_1_kg(parameters, constraint)
    if constraint.cone == "pyramidal":
        return edge_factor(constraint, parameters.friction_coefficient) * regulariser
    return regulariser * (1.0 + cone_mu_squared(parameters, constraint))


@dataclass(frozen=True)
class StraightSkid:
    """Both wheels sliding alike in a straight line at the floor's surface (x = 0, vz = 0),
    on MuJoCo's elliptic cone (the middle zone; module docstring of ``reference.cone``) or its
    pyramid with the heading along a frame tangent (the robot's start, theta = 0).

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

    Derivation, at x = 0 (d = dmin, aref_n = 0) and vz = 0, every row of the two wheels alike:
    jar_n = a_z; the tangential jar_t = q + kappa f_t, with q the value without friction
    (``free_tangential_jar_m_s2``: the contact point's acceleration from the motors plus B
    times its sliding velocity) and kappa = ``contact_point_inverse_mass_1_kg`` the contact
    point's acceleration per unit friction force of each wheel (2/m + rho^2/J on a straight
    run: both wheels push the chassis). On the cone's surface, with c = 1 /
    ``skid_regulariser_1_kg`` (elliptic 1 / (R(0) (1 + mu^2)); the pyramid along a tangent
    1 / R_e(0), its one pushing edge; the other tangent's edges have jar = a_z, slack once the
    chassis lifts): f_n = c (mu_f |jar_t| - a_z), f_t = -mu_f f_n sign(q), so
    |jar_t| = |q| - kappa mu_f f_n and m a_z = 2 f_n - m g. Hence

        f_n = c (mu_f |q| + g) / (1 + c mu_f^2 kappa + 2 c / m),

    and the contact lifts (a_z > 0) iff mu_f |q| > N (1/c + mu_f^2 kappa), N = m g / 2: with
    the contact point not accelerating (a steady slide at speed u_t, |jar_t| = B |u_t|) iff
    mu_f B |u_t| > N / c. Inside the cone (the elliptic's bottom zone, the pyramid's every edge
    active) nothing lifts and this does not apply.
    """
    p = parameters
    c = 1.0 / skid_regulariser_1_kg(p, constraint)
    mu, g, m = p.friction_coefficient, p.gravity_m_s2, p.mass_kg
    kappa = contact_point_inverse_mass_1_kg
    fn = c * (mu * abs(free_tangential_jar_m_s2) + g) / (1.0 + c * mu * mu * kappa + 2.0 * c / m)
    lifts = 2.0 * fn > m * g
    share = m * g / (2.0 * fn) if lifts else 1.0
    return StraightSkid(fn, lifts, share, share * mu * fn)


def steady_lift_slip_speed_m_s(parameters: RobotParameters, constraint: SoftConstraint) -> float:
    """The sliding speed u_t above which a steady straight slide (contact point not
    accelerating) lifts the wheels: u* = N / (c mu_f B) (``straight_skid``; elliptic
    N R(0) (1 + mu^2) / (mu_f B))."""
    p = parameters
    return (p.wheel_normal_load_N * skid_regulariser_1_kg(p, constraint)
            / (p.friction_coefficient * constraint.damping_1_s))  # fmt: skip
