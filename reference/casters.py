"""Ball casters in the reference: a rolling ball resists its centre's acceleration as a mass.

A ball caster is a sphere (mass m_b, inertia I_b about its centre, radius r_b) on a frictionless
ball joint whose centre moves with the chassis at velocity v_c. Rolling on the floor without
sliding, its spin about the horizontal axes is fixed by v_c: v_c = r_b omega_b x z (omega_b,h
= z x v_c / r_b), and the floor's horizontal force f at its contact point, r_b below the
centre, is the only torque on it: I_b d(omega_b)/dt = (-r_b z) x f. Together,

    f = -(I_b / r_b^2) a_c,

a_c the centre's acceleration in the world (its centripetal part included); its spin about the
vertical is free (no torque: a condim-3 contact has no torsional row) and takes no part. The
joint then pushes the chassis with -(m_b + I_b / r_b^2) a_c at the ball's centre: the chassis
moves as if a point mass m_b + I_b / r_b^2 sat there. Its m_b is the ball's own mass, already in
the robot's mass (and weight); the rolling mass m_r = I_b / r_b^2 is inertia alone, without
weight. Its horizontal angular momentum's rate, (I_b / r_b)(-a_c,y, a_c,x), is that of the same
point mass at the centre's height r_b about the floor: the rolling mass carries pitch and roll
moments at the ball's centre, where ``ddxval.mjcf.robot_support.roll_transfer`` takes it.

The reference's chassis is one rigid body on the axle's line (the casters on the centre line,
``ddxval.mjcf.robot_support``): its mass m at d ahead of the axle and its yaw inertia Iz about
its centre of mass, with each ball's rolling mass m_k at x_k ahead, compose into

    M = m + sum m_k,   d_i = (m d + sum m_k x_k) / M,
    Iz_i = Iz + m (d - d_i)^2 + sum m_k (x_k - d_i)^2,

the chassis as it resists acceleration (``chassis_inertia``). Its weight and its reported point
stay the robot's: m g and its centre of mass at d.

MuJoCo's ball rolls on soft friction rows (``ball_creep``). Inside the cone each row holds
J qacc = -B s - R f, s = J v the contact point's slip, B the rows' damping, and R f negligible
(the ball's translational weight A, in R = (1 - d)/d A, is the chassis', tiny beside the
1 / m_r its spin gives the rows). J qacc omits J-dot v, so the slip's true rate is
ds/dt = -B s + kappa, kappa = J-dot v. For the ball's contact point, r_b below the centre c
of a ball spinning at omega_b on a chassis turning at omega z about its joint's origin O
(free joint: O's velocity v_O and the chassis' angular velocity are the coordinates; the
ball joint's angular velocity is relative, in a frame turning with the bodies):

    kappa = omega z x (omega z x (c - O)) + (omega z x omega_b) x (-r_b z) = -omega z x v_O,

the rolling spin omega_b = z x v_c / r_b (no vertical spin) making the second term
-omega z x v_c, v_c = v_O + omega z x (c - O): the same for every ball, wherever it sits. With O
on the axle midpoint (the robot's frame, where the twin's builder and the test robots place the
chassis' joint), v_O = (v, u) in chassis axes, kappa = omega (u, -v), and the slip, in chassis
axes, follows

    ds_x/dt = -B s_x + omega u + omega s_y,    ds_y/dt = -B s_y - omega v - omega s_x.

The ball's spin follows v_c - s, so the floor pushes it by -m_r d(v_c - s)/dt: the rigid
ball's -m_r a_c and m_r (kappa - B s) more, which the chassis feels at the ball's centre,
(x_k, 0): each ball's share m_k of sum m_k along the chassis' axes and sum m_k x_k times the
lateral part about its yaw (``ball_creep``). In a steady turn the slip stands at
s = kappa / B in the turning frame, and the extra push m_r omega z x s = m_r omega^2 v_O / B
drives the robot forward.

The ball rolls on its contact point, half-way into its sink s_b (``ddxval.mjcf.robot_support
.ball_casters``), and the sink follows the caster's load: as the robot accelerates, the pitch
load transfer unloads a ball ahead by dN, its sink changes by s' dN + s'' dN^2 and its rolling
radius by minus half that, so its rolling mass I_b / rho^2 changes with the load (on
geared_spheres 2.8e-4 lighter after 1 s of its turn's torques, the ball 1.07 N lighter). MuJoCo's
rows resist rho times the spin's rate, so the floor pushes the ball by its current rolling mass
times the same accelerations; the radius' own rate, in the J-dot v the slip takes up, slows the
spin as the radius grows, and the floor pushes the ball by m_r v_c (drho/dt) / rho more
(``ball_load``).
"""

from __future__ import annotations

from dataclasses import dataclass

from bgmodel.elements import Se
from bgmodel.expr import Expr, symbol
from bgmodel.graph import BondGraph, signal_symbol
from ddxval.parameters import RobotParameters
from ddxval.reference.attitude import offsets
from ddxval.reference.options import ReferenceOptions

CHASSIS = "chassis"
BALL_CREEP_PARAMETERS = ("m_rb", "q_rb", "b_b")
"""The ball casters' creep parameters: their rolling masses' sum (kg) and moment about the axle
(kg m), their rows' damping B (1/s)."""
BALL_LOAD_PARAMETERS = ("rho_b", "s_c1", "s_c2")
"""The ball's load-following rolling mass: its rolling radius at rest (m) and its sink's slope
(m/N) and half curvature (m/N^2) in its load (``ball_load``)."""


@dataclass(frozen=True)
class ChassisInertia:
    """The chassis as it resists acceleration (module docstring).

    Attributes:
        mass_kg: M, the robot's mass and its ball casters' rolling masses.
        yaw_inertia_kg_m2: Iz_i, about the inertial centre.
        ahead_of_axle_m: d_i, the inertial centre ahead of the axle midpoint.
    """

    mass_kg: float
    yaw_inertia_kg_m2: float
    ahead_of_axle_m: float


def chassis_inertia(parameters: RobotParameters, options: ReferenceOptions) -> ChassisInertia:
    """The robot's mass m and yaw inertia Iz (``yaw_inertia_kg_m2`` where the options set it,
    else the parameters') with its centre of mass ``cm_ahead_of_axle_m``, composed with the
    ball casters' rolling masses (``caster_rolling_masses_kg`` at ``caster_centres_ahead_m``);
    m, Iz and d themselves without ball casters."""
    m, d = parameters.mass_kg, options.cm_ahead_of_axle_m
    iz = options.yaw_inertia_kg_m2 or parameters.yaw_inertia_kg_m2
    balls = tuple(zip(options.caster_rolling_masses_kg, options.caster_centres_ahead_m,
                      strict=True))  # fmt: skip
    total = m + sum(mass for mass, _ in balls)
    ahead = (m * d + sum(mass * x for mass, x in balls)) / total
    yaw = iz + m * (d - ahead) ** 2 + sum(mass * (x - ahead) ** 2 for mass, x in balls)
    return ChassisInertia(total, yaw, ahead)


def composes_inertia(options: ReferenceOptions) -> bool:
    """Whether the chassis resists acceleration with more than the parameters' m and Iz: ball
    casters' rolling masses, or the robot's own yaw inertia (``yaw_inertia_kg_m2``)."""
    return bool(options.caster_rolling_masses_kg) or options.yaw_inertia_kg_m2 != 0.0


def inertial_parameters(parameters: RobotParameters,
                        options: ReferenceOptions) -> RobotParameters:  # fmt: skip
    """``parameters`` with the chassis' inertial mass and yaw inertia (``chassis_inertia``),
    for what resists acceleration (its weight is still ``parameters.mass_kg`` g)."""
    if not composes_inertia(options):
        return parameters
    inertia = chassis_inertia(parameters, options)
    return parameters.replace(mass_kg=inertia.mass_kg, yaw_inertia_kg_m2=inertia.yaw_inertia_kg_m2)


def ball_creep_values(options: ReferenceOptions) -> dict[str, float]:
    """``ball_creep``'s parameters (``BALL_CREEP_PARAMETERS``) of the options' ball casters and
    the twin's soft constraint (its friction rows' damping B)."""
    masses, centres = options.caster_rolling_masses_kg, options.caster_centres_ahead_m
    return {"m_rb": sum(masses), "q_rb": sum(m * x for m, x in zip(masses, centres, strict=True)),
            "b_b": options.soft.damping_1_s}


def _chassis(name: str) -> Expr:
    return signal_symbol(f"{CHASSIS}.{name}")


def ball_creep(g: BondGraph, mass: Expr, moment: Expr, damping: Expr) -> None:
    """The ball casters' creep (module docstring) on a robot graph whose chassis has a lateral
    junction: the slip (s_x, s_y) as two states, and the floor's push on the balls beyond
    their rolling, mass (kappa - B s), as efforts on the chassis' forward and lateral
    junctions and, its lateral part times ``moment``, on its yaw."""
    u, v, omega = _chassis("u"), _chassis("v"), _chassis("theta_dot")
    s_x, s_y = symbol("s_bx", "state"), symbol("s_by", "state")
    g.integrate("s_bx", -damping * s_x + omega * u + omega * s_y)
    g.integrate("s_by", -damping * s_y - omega * v - omega * s_x)
    along, across = _creep_excess(damping)
    push_chassis(g, "Se_ball", mass * along, mass * across, moment * across)


def _creep_excess(damping: Expr) -> tuple[Expr, Expr]:
    """kappa - B s of the balls' slip (``ball_creep``'s states), along and across the chassis:
    (omega u - B s_x, -omega v - B s_y)."""
    u, v, omega = _chassis("u"), _chassis("v"), _chassis("theta_dot")
    s_x, s_y = symbol("s_bx", "state"), symbol("s_by", "state")
    return omega * u - damping * s_x, -omega * v - damping * s_y


def push_chassis(g: BondGraph, name: str, along: Expr, across: Expr, yaw: Expr) -> None:
    """Efforts ``name``_x, _y and _yaw on the chassis' forward and lateral junctions and its
    yaw."""
    for suffix, effort, port in (("x", along, "forward"), ("y", across, "lateral"),
                                 ("yaw", yaw, "yaw")):  # fmt: skip
        g.add(Se(f"{name}_{suffix}", effort))
        g.bond(f"{name}_{suffix}", f"{CHASSIS}.{port}")


def ball_load_values(options: ReferenceOptions) -> dict[str, float]:
    """``ball_load``'s parameters (``BALL_LOAD_PARAMETERS``): the one ball's rolling radius at
    rest and the attitude's caster sink coefficients."""
    return {"rho_b": options.ball_rolling_radius_m, "s_c1": options.caster_sink_slope_m_per_N,
            "s_c2": options.caster_sink_curve_m_per_N2}


def _inertia_effort(g: BondGraph, element: str, name: str) -> Expr:
    """A detector of the effort on the chassis' storage ``element`` (its momentum's rate)."""
    (bond,) = [b.name for b in g.bonds.values() if b.head == f"{CHASSIS}.{element}"]
    g.detect_effort(name, bond=bond)
    return signal_symbol(name)


def ball_load(g: BondGraph, mass: Expr, moment: Expr, damping: Expr) -> None:
    """The one ball caster's rolling mass following its load (``ReferenceOptions
    .ball_rolling_radius_m``), on a robot graph with the ball's creep (``ball_creep``) and the
    chassis' attitude on that caster.

    The caster carries what the wheels give up, dN = -(q_1 + q_2) (``reference.attitude``), and
    sinks by ds = s' dN + s'' dN^2 more, so the ball rolls on rho = rho_0 - ds/2 and its rolling
    mass is m_r (rho_0 / rho)^2: dm = m_r ((rho_0 / rho)^2 - 1) more than the graph's chassis
    holds. MuJoCo's rows resist the contact point's J qacc, rho times the spin's rate: the
    floor pushes the ball by its current rolling mass times its centre's acceleration a_c less
    the creep's kappa - B s (``ball_creep``), so the chassis feels -dm (a_c - kappa + B s) more
    at the ball's centre, x_c = q_rb / m_rb ahead of the axle. a_c is the inertial centre's
    acceleration, (dp_x/dt / m - omega u_c, dp_y/dt / m + omega v_c) from its storages'
    momentum rates, moved to the ball's centre by the yaw's rate and the centripetal: the graph
    solves the accelerations this makes them depend on.

    The radius' own rate is in the rows' J-dot v, -(drho/dt) v_c / rho at the contact point,
    which J qacc omits but the slip takes up (``ball_creep``: ds/dt = -B s + J-dot v), so the
    ball still rolls on its current radius: its spin v_c / rho slows as rho grows, and the floor
    pushes it by m_r (rho_0 / rho)^2 v_c (drho/dt) / rho more, v_c = (v, u + omega x_c) its
    centre's velocity, drho/dt = -(s' + 2 s'' dN) d(dN)/dt / 2 from the lagged loads' rates
    (the slip's lag 1/B left out: 1% of this push at the turn's pace)."""
    u, v, omega = _chassis("u"), _chassis("v"), _chassis("theta_dot")
    radius, slope, curve = (g.param(name, 0.0) for name in BALL_LOAD_PARAMETERS)
    load = -(symbol("load1", "state") + symbol("load2", "state"))
    rolling = radius - 0.5 * (slope * load + curve * load * load)
    extra = mass * (radius * radius / (rolling * rolling) - 1.0)
    total, yaw_inertia = symbol("m", "param"), symbol("Iz", "param")
    ahead, beside = offsets()
    centre = symbol("d", "param") + ahead  # the inertial centre ahead of the axle
    forward = _inertia_effort(g, "m", "chassis_momentum_rate_x") / total
    lateral = _inertia_effort(g, "m_u", "chassis_momentum_rate_y") / total
    turning = _inertia_effort(g, "Iz", "chassis_yaw_acceleration") / yaw_inertia
    at = moment / mass  # the ball's centre, x_c
    a_x = forward - omega * u - omega * omega * at + turning * beside
    a_y = lateral + omega * v + turning * (at - centre)
    excess_along, excess_across = _creep_excess(damping)
    along, across = -extra * (a_x - excess_along), -extra * (a_y - excess_across)
    load_rate = -(g.integrators["load1"][0] + g.integrators["load2"][0])
    radius_rate = -0.5 * (slope + 2.0 * curve * load) * load_rate
    spin_down = mass * radius * radius / (rolling * rolling) * radius_rate / rolling
    along, across = along + spin_down * v, across + spin_down * (u + omega * at)
    push_chassis(g, "Se_ball_load", along, across, at * across)
