"""The seed paper's differential-drive robot (Joshi et al., Fig. 2) as a bond graph, built
from parts as the figure is drawn: a motor-and-wheel part used twice (``left``, ``right``) and
a chassis part, joined at each wheel's contact junction (left side shown; the right mirrors it
with index 2 and transformer modulus -l)::

    [left:  Se:U -> 1_i -> GY:k -> 1_w -> TF:r] -> 1_v1 -> 0_F1 -> [chassis: 1_v (I:m)]
                  |  \\            |  \\                    |  \\
                I:L  R:R         I:J  R:B            R:S1  TF:l1 <- [chassis: 1_theta (I:Iz)]

    chassis: 1_v -> MTF:cos(theta) -> 1_x (Df -> integrator x)
             1_v -> MTF:sin(theta) -> 1_y (Df -> integrator y);  1_theta (Df -> theta)

Both parts' parameters are bound to the robot's shared ones (L, R, k, J, B, r; m, Iz), so the
two motors are one parameter set, as in the paper. Names inside a part carry its prefix:
``left.U`` is the left motor's voltage input, ``chassis.v`` the forward-speed signal.

At 0_F1 the flows balance as r*w1 + l*theta_dot = slip1 + v, i.e. slip1 = r*w1 - (v - l*theta_dot):
the rim speed minus the ground speed of the wheel centre (the paper's v1 = v - l*theta_dot).

Contact laws for the resistor S (``ReferenceOptions.contact_law``):

- ``paper``: F = S*slip with S = mu*m*g/2 (Eq. 8). S as printed is a force; used as a damper
  coefficient it carries an implied 1 m/s velocity scale (F = mu*N*slip/(1 m/s)).
- ``coulomb``: F = mu*N*tanh(slip/v_s), N = m*g/2 per wheel, v_s = ``slip_scale_m_s``.
- ``rigid``: no slip. The wheel inertias become dependent (derivative causality), which the
  engine eliminates: the independent states are the two currents and the chassis' speeds
  (plus x, y, theta).
- ``soft``: MuJoCo's soft contact (``ddxval.soft_contact`` derives every coefficient from
  MuJoCo's constraint settings). Its base is linear creep, R:S = c = B/R_f on the slip bond;
  ``soft_effects`` adds, in this order:

  - ``rolling_radius``: TF:r becomes TF:rho with rho = r - sink/2, the contact point's lever arm;
  - ``side_slip``: the chassis' lateral velocity u along its left axis, a junction 1_u with its
    own I:m_u (= m), one lateral creep R:S_lat = c per wheel, and the rotating frame: the
    chassis velocity (v, u) is measured in axes that turn at theta_dot, so
    m (dv/dt - u theta_dot) = F1 + F2 and m (du/dt + v theta_dot) = lateral forces, a
    power-conserving MGY of modulus -m theta_dot between 1_v and 1_u. The centre of mass then
    moves by (v cos - u sin, v sin + u cos)(theta), second MTF pair from 1_u;
  - ``contact_inertia``: MuJoCo's friction row also resists the acceleration of the wheel's
    material point at the contact, J qacc, with weight m_c = 1/R_f: f = -(c J v + m_c J qacc).
    In chassis axes J qacc is (d(v_p)/dt - u theta_dot) along the heading (v_p the contact
    point's sliding velocity, -slip) and (du/dt + v theta_dot) sideways: MuJoCo omits the J-dot v
    term, so the turning chassis' centripetal acceleration v theta_dot appears in the lateral row
    although the contact point never has it. In the graph: I:M_c = m_c on a slip junction 1_s and
    I:M_lat = m_c on 1_u (both dependent, derivative causality), and modulated effort sources
    Se:J_c = -m_c u theta_dot on 1_s and Se:J_lat = -m_c v theta_dot on 1_u. In steady turning
    the lateral balance gives u = -v theta_dot (1 + m R_f / 2) / B: the wheels creep outwards.

  With several contact points per wheel (``ReferenceOptions.contact_offsets_m``: a cylinder's or
  a capsule's two ends of its line contact, +-w/2 along the axle), each point is a contact of
  its own: its own 0_F behind its own TF_l of modulus +-(l + offset) (``_point_wheel``), with
  its own creep, contact inertia and lateral rows, the points sharing the wheel's load at one
  sink (each rolls at r - s/2 of that sink and creeps with B/R_f of its impedance). On a free
  chassis the roll psi sinks each point by its own depth, linear across the axle: of a roll
  moment, the wheels' loads carry the share ``roll_share`` (a wheel's own width takes the
  rest), each point's rows follow its own load (``_point_load``) and it rolls on its own lever
  rho_j + (its place from the wheel's centre plane) psi / 2 (``_point_lever``).
  Beside the effects, MuJoCo's torsional and rolling rows of a condim-4 or condim-6 contact
  (``ReferenceOptions.torsional_friction_m``, ``rolling_friction_m``;
  ``ddxval.rotational_friction``): each a sliding row of lever l_j = mu_j / mu, drawn as such,
  TF:l_j from the junction whose flow is the row's J nu to a row junction with the sliding rows'
  own R:c and (with contact inertia) I:m_c, so that its torque is l_j^2 (c J nu + m_c J qacc):
  the torsional row on the chassis' 1_theta (J nu = theta_dot, the wheel turning about the
  floor's normal with the chassis), the rolling row on the wheel's 1_w (J nu = w).
  With ``ReferenceOptions.noslip`` (MuJoCo's converged noslip) the rows are hard, R_f = 0: each
  contact point's sliding is a state of its own lag (``reference.noslip_rows``), imposed by flow
  sources in place of R:S, I:M_c and their sources, and u -> -v theta_dot / B.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cache

from bgmodel.elements import GY, MGY, MTF, TF, I, Input, OneJunction, R, Se, ZeroJunction
from bgmodel.equations import derive_equations
from bgmodel.expr import Expr, Sym, const, cos, sin, symbol, tanh
from bgmodel.graph import BondGraph, signal_symbol
from bgmodel.simulate import Model, compile_model
from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.reference.actuators import DRIVE_PARAMETERS, PAPER_DRIVE, Drive, drive_part
from ddxval.reference.attitude import (
    ATTITUDE_PARAMETERS,
    attitude_values,
    caster_pitch,
    caster_pitch_values,
)
from ddxval.reference.attitude import offsets as attitude_offsets
from ddxval.reference.attitude_rates import (
    attitude_rates,
    detect_wheel_torques,
    sideways_rolling_push,
)
from ddxval.reference.casters import (
    BALL_CREEP_PARAMETERS,
    ball_creep,
    ball_creep_values,
    ball_load,
    ball_load_values,
    chassis_inertia,
    inertial_parameters,
)
from ddxval.reference.cone_field import (
    ZONES,
    NormalRow,
    Zone,
    impedance,
    wheel_cone,
    wheel_cone_on_floor,
)
from ddxval.reference.noslip_rows import hard_friction_rows
from ddxval.reference.options import (
    CONE_EFFECTS,
    CONTACT_LAWS,
    EFFECT_NEEDS,
    SOFT_EFFECTS,
    ContactLaw,
    ReferenceOptions,
    SoftEffect,
)
from ddxval.rotational_friction import row_lever_m
from ddxval.soft_contact import (
    SoftConstraint,
    creep_load_coefficients,
    lever_load_coefficients,
    lever_load_cubic_coefficient,
    soft_contact,
)

# Graph parameter name -> RobotParameters field (one source of truth for the numbers). Both
# motor-and-wheel parts and the chassis part are bound to these shared parameters.
PARAMETER_FIELDS: dict[str, str] = {
    "L": "inductance_H",
    "R": "resistance_ohm",
    "k": "motor_constant_Nm_per_A",
    "J": "rotor_inertia_kg_m2",
    "B": "viscous_friction_Nm_s_per_rad",
    "r": "wheel_radius_m",
    "l": "half_axle_m",
    "m": "mass_kg",
    "Iz": "yaw_inertia_kg_m2",
    "mu": "friction_coefficient",
    "g": "gravity_m_s2",
}
SOFT_PARAMETERS = ("rho", "c", "m_c")
"""The soft law's coefficients: lever arm, creep damping, contact mass (``parameter_values``)."""
ROTATIONAL_ROWS: dict[str, str] = {"spin": "l_s", "roll": "l_r"}
"""A wheel's rotational rows, torsional and rolling: row name -> its lever's parameter."""
SIDES: dict[str, str] = {"1": "left", "2": "right"}
"""Wheel index (the paper's) -> the name of its motor-and-wheel part."""
CHASSIS = "chassis"


def motor_and_wheel(parameters: RobotParameters = PAPER_PARAMETERS) -> BondGraph:
    """One side of the paper's Fig. 2, from terminal voltage to wheel rim, as a part::

        Se:U -> 1_i (I:L, R:R) -> GY:k -> 1_w (I:J, R:B) -> TF_r:r -> port rim

    Detectors ``i`` (current, A) and ``w`` (wheel speed, rad/s); parameters L, R, k, J, B, r.
    """
    p = parameters
    part = BondGraph("motor and wheel")
    lever = part.param("r", p.wheel_radius_m)
    part.add(
        Se("U", Input()),
        OneJunction("1_i"),
        I("L", p.inductance_H),
        R("R", p.resistance_ohm),
        GY("k", p.motor_constant_Nm_per_A),
        OneJunction("1_w"),
        I("J", p.rotor_inertia_kg_m2),
        R("B", p.viscous_friction_Nm_s_per_rad),
        TF("TF_r", lever),
    )
    for tail, head in (("U", "1_i"), ("1_i", "L"), ("1_i", "R"), ("1_i", "k"), ("k", "1_w"),
                       ("1_w", "J"), ("1_w", "B"), ("1_w", "TF_r")):  # fmt: skip
        part.bond(tail, head)
    part.detect_flow("i", "1_i")
    part.detect_flow("w", "1_w")
    part.port("rim", "TF_r")
    return part


def chassis(
    parameters: RobotParameters = PAPER_PARAMETERS,
    side_slip: bool = False,
    cm_offset: bool = False,
    normal: bool = False,
    attitude: bool = False,
) -> BondGraph:
    """The chassis of Fig. 2 as a part: forward speed 1_v (I:m) and yaw rate 1_theta (I:Iz),
    and the inertial-frame kinematics (MTF:cos, MTF:sin, integrators x, y, theta) of the axle
    midpoint.

    Ports ``forward`` (1_v) and ``yaw`` (1_theta); with ``side_slip``, also ``lateral`` (1_u,
    the axle's lateral speed along the chassis' left axis, with its own I:m_u = m) and the
    rotating frame's MGY of modulus -m theta_dot between 1_v and 1_u (module docstring).
    With ``cm_offset``, the centre of mass sits d (parameter ``d``) ahead of the axle: its
    lateral speed is u_c = u + d theta_dot, a junction 1_uc fed through 0_c by 1_u and by TF:d
    from 1_theta (from 1_theta alone without side-slip), which holds I:m_u and the MGY instead of
    1_u: m (dv/dt - u_c theta_dot) = F1 + F2, m (du_c/dt + v theta_dot) = the lateral forces,
    Iz (about the CM) turning under the torques about the CM, the lateral forces' d included.
    With ``normal``, also ``normal`` (1_z, the vertical speed vz, with I:m_z = m and its weight
    Se:weight = -m g, parameter ``g``; integrator z, the height above the wheels' touching the
    floor).
    With ``attitude`` (and ``cm_offset``, side-slip), the centre of mass moves over the axle as
    the chassis pitches and rolls (``reference.attitude``): the parameters ``d`` and ``e`` are
    expressions of states, d ahead and e to the left, MTF:d in place of TF:d, and I:m on the
    centre's own forward junction 1_vc, v_c = v - e theta_dot, fed through 0_f by 1_v and by
    MTF:-e from 1_theta, the MGY between 1_vc and 1_uc.
    Detectors v, theta_dot (and u, vz); integrators theta, x, y (of the axle midpoint).
    """
    p = parameters
    part = BondGraph("chassis")
    part.add(OneJunction("1_v"), I("m", p.mass_kg), OneJunction("1_theta"),
             I("Iz", p.yaw_inertia_kg_m2))  # fmt: skip
    forward = _forward_inertia_junction(part, attitude)
    part.bond(forward, "m")
    part.bond("1_theta", "Iz")
    mass = symbol("m", "param")  # I:m owns the parameter m
    part.detect_flow("v", "1_v")
    theta_dot = part.detect_flow("theta_dot", "1_theta")
    theta, moved = _heading_kinematics(part, theta_dot)
    if side_slip:
        _side_slip(part, theta, moved)
        if not cm_offset:  # the lateral inertia on the axle's own lateral speed
            _lateral_inertia(part, "1_u", mass, theta_dot, forward)
    if cm_offset:
        lateral = _centre_of_mass_junction(part, side_slip, attitude)
        _lateral_inertia(part, lateral, mass, theta_dot, forward)
    for axis in ("x", "y"):
        part.integrate(axis, moved[axis])
    if normal:
        _vertical(part, mass, part.param("g", p.gravity_m_s2))
    part.port("forward", "1_v")
    part.port("yaw", "1_theta")
    return part


def _side_slip(part: BondGraph, theta: Expr, moved: dict[str, Expr]) -> None:
    """1_u, the axle's lateral speed u (port ``lateral``, detector u), resolved on the inertial
    axes (-u sin, u cos) into ``moved``'s x, y rates."""
    part.add(OneJunction("1_u"))
    part.detect_flow("u", "1_u")
    part.add(OneJunction("1_xu"), OneJunction("1_yu"))
    part.add(MTF("MTF_usin", -sin(theta)), MTF("MTF_ucos", cos(theta)))
    for axis, mtf in (("x", "MTF_usin"), ("y", "MTF_ucos")):  # (-u sin, u cos)
        part.bond("1_u", mtf)
        part.bond(mtf, f"1_{axis}u")
        moved[axis] = moved[axis] + part.detect_flow(f"{axis}u_dot", f"1_{axis}u")
    part.port("lateral", "1_u")


def _heading_kinematics(part: BondGraph, theta_dot: Expr) -> tuple[Expr, dict[str, Expr]]:
    """The heading theta (an integrator) and the axle's forward speed resolved on the inertial
    axes (MTF:cos, MTF:sin from 1_v): theta and the detected x, y rates."""
    theta = part.integrate("theta", theta_dot)
    part.add(OneJunction("1_x"), OneJunction("1_y"))
    part.add(MTF("MTF_cos", cos(theta)), MTF("MTF_sin", sin(theta)))
    for axis, mtf in (("x", "MTF_cos"), ("y", "MTF_sin")):
        part.bond("1_v", mtf)
        part.bond(mtf, f"1_{axis}")
    return theta, {axis: part.detect_flow(f"{axis}_dot", f"1_{axis}") for axis in ("x", "y")}


def _vertical(part: BondGraph, mass: Expr, gravity: Expr) -> None:
    """The chassis' vertical motion: 1_z with I:m_z, Se:weight = -m g, the height z."""
    part.add(OneJunction("1_z"), I("m_z", mass), Se("weight", -mass * gravity))
    part.bond("weight", "1_z")
    part.bond("1_z", "m_z")
    part.integrate("z", part.detect_flow("vz", "1_z"))
    part.port("normal", "1_z")


def _lateral_inertia(part: BondGraph, junction: str, mass: Expr, theta_dot: Expr,
                     forward: str) -> None:  # fmt: skip
    """I:m_u on the centre of mass' lateral junction, and the rotating frame's MGY to its
    forward junction (1_v, or 1_vc with the attitude)."""
    part.add(I("m_u", mass), MGY("MGY_rot", -mass * theta_dot))
    part.bond(junction, "m_u")
    part.bond(forward, "MGY_rot")
    part.bond("MGY_rot", junction)


def _forward_inertia_junction(part: BondGraph, attitude: bool) -> str:
    """Where the chassis' forward inertia sits: 1_v, or with the attitude 1_vc, the centre of
    mass' forward speed v_c = v - e theta_dot (``chassis``)."""
    if not attitude:
        return "1_v"
    part.add(ZeroJunction("0_f"), OneJunction("1_vc"), MTF("MTF_e", -part.param("e", 0.0)))
    part.bond("1_v", "0_f")
    part.bond("1_theta", "MTF_e")
    part.bond("MTF_e", "0_f")
    part.bond("0_f", "1_vc")
    return "1_vc"


def _centre_of_mass_junction(part: BondGraph, side_slip: bool, attitude: bool = False) -> str:
    """1_uc, the lateral speed u_c = u + d theta_dot of a centre of mass d ahead of the axle
    (d an expression of states with the attitude: MTF:d)."""
    offset = part.param("d", 0.0)
    part.add(OneJunction("1_uc"), MTF("TF_d", offset) if attitude else TF("TF_d", offset))
    part.bond("1_theta", "TF_d")
    if side_slip:
        part.add(ZeroJunction("0_c"))
        part.bond("1_u", "0_c")
        part.bond("TF_d", "0_c")
        part.bond("0_c", "1_uc")
    else:
        part.bond("TF_d", "1_uc")
    return "1_uc"


def chassis_signal(name: str) -> Sym:
    """A detector signal of the chassis part, as the robot's graph names it."""
    return signal_symbol(f"{CHASSIS}.{name}")


@dataclass(frozen=True)
class GraphStructure:
    """What selects the robot's bond graph, and so its compiled model (``robot_model`` keeps
    one per structure): the contact law and, for the soft law, its effects in the graph and the
    load transfers of its levers. ``of`` reads it from a scenario's options.

    Attributes:
        contact_law: the wheel-ground law (``CONTACT_LAWS``).
        soft_effects: the soft law's effects (the cone law's are left out of the graph:
            ``reference.cone`` simulates them; ``cone_field`` builds the friction cone in it,
            and with ``normal_dynamics`` among them the normal dynamics too).
        roll_transfer: each wheel's TF_r follows its load (``rolling_levers``; the soft law
            with the rolling radius).
        cm_offset: the centre of mass sits ``d`` ahead of the axle (``chassis``).
        sink_lag: the sink lags its load.
        lever_rate: the contact inertia resists the lever's rate, m_c d(rho w)/dt (False:
            rho dw/dt alone).
        load_following_creep: the creep rows follow the load (``_soft_contact``).
        pitch_transfer: the loads carry the pitch transfer.
        roll_lateral_force: the roll transfer takes the lateral force.
        roll_heave: the roll heaves the chassis.
        cone_field: the soft law's friction cone in the graph, the chassis' height held: each
            wheel's creep and contact inertia rows become one IR-field projecting their force
            onto MuJoCo's elliptic cone (``reference.cone_field``; needs the rolling radius,
            side-slip and contact inertia on the planar chassis). With ``normal_dynamics``
            among the soft effects the height is free: the chassis gains its vertical motion and
            each field a third port on it (``reference.cone_field``, ``wheel_cone_on_floor``).
        zone: with the normal dynamics, the fields' law (``reference.cone_field.ZONES``): the
            projection onto the cone ("cone"), its bottom zone alone ("bottom": every row a
            damper, inside the cone) or its top zone ("top": no force, the wheels off the
            floor, the flight mode of ``reference.cone``: free fall, free wheels).
        drive: the wheels' drive part (``reference.actuators``): the paper's DC motor, or a
            user's robot's actuator behind its gear.
        wheel_load: the paper's and coulomb laws' wheel load is the parameter N_w
            (``ReferenceOptions.wheel_load_N``: a robot whose casters carry part of its
            weight), not m g / 2.
        contact_points: how many contact points each wheel of the soft law has
            (``ReferenceOptions.contact_offsets_m``; their offsets are the graph's parameters
            ``dy_a``, ``dy_b``, ...: ``_point_wheel``), 1 the point contact. Not with the cone
            field, whose IR-fields are one point each.
        torsional_rows, rolling_rows: the soft law's torsional and rolling rows (module
            docstring; not with the cone field, whose cone is condim 3's).
        noslip: the soft law's friction rows hard, as MuJoCo's converged noslip makes them
            (``reference.noslip_rows``; needs side-slip and contact inertia on the planar
            chassis).
        ball_creep: the ball casters' contacts creep (``reference.casters.ball_creep``; needs
            the soft law's side-slip).
        ball_load: the one ball caster's rolling mass follows its load
            (``reference.casters.ball_load``; needs its creep and the attitude).
        attitude: the chassis' pitch and roll move its centre of mass (``reference.attitude``;
            needs the sink lag, side-slip and the centre of mass offset's junctions).
        caster_pitch: on two or more casters, the chassis' pitch from the acceleration's
            moment on the casters' sinks (``reference.attitude.caster_pitch``; needs the
            attitude).
        attitude_rates: the pitch and roll rates' forces, torques and commands
            (``reference.attitude_rates``; needs the attitude).
    """

    contact_law: ContactLaw = "paper"
    soft_effects: tuple[SoftEffect, ...] = SOFT_EFFECTS
    roll_transfer: bool = False
    cm_offset: bool = False
    sink_lag: bool = False
    lever_rate: bool = True
    load_following_creep: bool = False
    pitch_transfer: bool = False
    roll_lateral_force: bool = False
    roll_heave: bool = False
    cone_field: bool = False
    zone: Zone = "cone"
    drive: Drive = PAPER_DRIVE
    wheel_load: bool = False
    contact_points: int = 1
    torsional_rows: bool = False
    rolling_rows: bool = False
    noslip: bool = False
    ball_creep: bool = False
    ball_load: bool = False
    attitude: bool = False
    caster_pitch: bool = False
    attitude_rates: bool = False

    def __post_init__(self) -> None:
        if self.contact_law not in CONTACT_LAWS:
            raise ValueError(
                f"contact_law = {self.contact_law!r}; allowed: {', '.join(CONTACT_LAWS)}"
            )
        if (self.torsional_rows or self.rolling_rows) and (
            self.contact_law != "soft" or self.cone_field
        ):
            raise ValueError("torsional and rolling rows need the soft law without the cone field")
        if self.noslip and not (
            {"side_slip", "contact_inertia"} <= set(self.graph_effects)
            and replace(self, noslip=False) == GraphStructure("soft", self.soft_effects)
        ):
            raise ValueError("noslip needs the soft law with side_slip and contact_inertia on "
                             "the planar chassis, without the cone field")  # fmt: skip
        if self.ball_load and not (self.ball_creep and self.attitude):
            raise ValueError("the ball's load-following rolling mass needs its creep and the "
                             "attitude")  # fmt: skip
        if (self.attitude_rates or self.caster_pitch) and not self.attitude:
            raise ValueError("the attitude's rates and the casters' pitch need the attitude")
        if self.zone not in ZONES:
            raise ValueError(f"zone = {self.zone!r}; allowed: {', '.join(ZONES)}")
        if self.zone != "cone" and not self.normal_dynamics:
            raise ValueError("a zone alone needs the cone field with the normal dynamics")
        if self.cone_field and self.drive != PAPER_DRIVE:
            raise ValueError("the cone field's graph drives the paper's DC motors")
        if self.contact_points > 1 and (self.contact_law != "soft" or self.cone_field):
            raise ValueError("several contact points per wheel need the soft law without the "
                             "cone field (its IR-fields are one point each)")  # fmt: skip
        if not self.cone_field:
            return
        needed = set(EFFECT_NEEDS["friction_cone"])
        planar = (replace(self, cone_field=False, zone="cone")
                  == GraphStructure("soft", self.soft_effects))  # fmt: skip
        if not (needed <= set(self.graph_effects) and planar):
            raise ValueError("the cone field needs the soft law with "
                             f"{', '.join(sorted(needed))} on the planar chassis")  # fmt: skip

    @property
    def normal_dynamics(self) -> bool:
        """Whether the cone field has the chassis' height free (``reference.cone_field``)."""
        return self.cone_field and "normal_dynamics" in self.soft_effects

    @property
    def graph_effects(self) -> tuple[SoftEffect, ...]:
        """The soft effects drawn in the graph (none for another law)."""
        if self.contact_law != "soft":
            return ()
        return tuple(e for e in self.soft_effects if e not in CONE_EFFECTS)

    @classmethod
    def of(cls, options: ReferenceOptions, drive: Drive = PAPER_DRIVE) -> GraphStructure:
        """The structure a scenario's reference options (and its robot's ``drive``) select, in
        one canonical form (the soft law's switches only for the soft law), so that equal
        graphs share one model."""
        offset = options.cm_offset
        if options.contact_law != "soft":
            load = options.wheel_support is not None and options.contact_law != "rigid"
            return cls(options.contact_law, (), cm_offset=offset, drive=drive, wheel_load=load)
        return cls(
            "soft",
            tuple(e for e in options.soft_effects if e not in CONE_EFFECTS),
            roll_transfer=options.roll_transfer,
            cm_offset=offset,
            sink_lag=options.sink_lag_s > 0.0,
            lever_rate=options.lever_rate,
            load_following_creep=options.load_following_creep,
            pitch_transfer=options.pitch_arm_m != 0.0,
            roll_lateral_force=options.roll_lateral_force,
            roll_heave=options.roll_heave_1_N != 0.0,
            drive=drive,
            contact_points=options.points_per_wheel,
            torsional_rows=options.torsional_friction_m > 0.0,
            rolling_rows=options.rolling_friction_m > 0.0,
            noslip=options.noslip,
            ball_creep=options.ball_creep,
            ball_load=options.ball_rolling_radius_m != 0.0,
            attitude=options.attitude,
            caster_pitch=options.caster_pitch_compliance_rad_per_N_m > 0.0,
            attitude_rates=options.attitude_rates,
        )


def build_robot_graph(
    structure: GraphStructure = GraphStructure(),
    parameters: RobotParameters = PAPER_PARAMETERS,
    slip_scale_m_s: float = 0.01,
) -> BondGraph:
    """The robot's bond graph (paper Fig. 2) of ``structure``, with ``parameters``' values as
    its defaults: two motor-and-wheel parts and a chassis part, joined at each wheel's 0_F
    (``_join_wheel``). With ``roll_transfer`` each wheel's TF_r follows its load
    (``rolling_levers``); without ``lever_rate`` the contact inertia resists rho dw/dt alone,
    with ``load_following_creep`` the rows follow the load (``_soft_contact``). With
    ``cm_offset`` the centre of mass sits ``d`` ahead of the axle (``chassis``).
    """
    contact_law, effects = structure.contact_law, structure.graph_effects
    p = parameters
    g = BondGraph(_graph_name(contact_law, effects, structure))
    shared = {name: g.param(name, getattr(p, field)) for name, field in PARAMETER_FIELDS.items()}
    if structure.normal_dynamics:
        return _floor_graph(g, structure, shared, p)
    vs = g.param("v_s", slip_scale_m_s)
    lever = shared["r"]
    if contact_law == "soft":
        lever = g.param("rho", p.wheel_radius_m)
        creep = g.param("c", 1.0)
        contact_mass = g.param("m_c", 1.0)
        cone = (contact_mass, creep, g.param("impratio", 1.0), shared["mu"], g.param("a_n", 0.0))
    g.include(chassis(p, side_slip="side_slip" in effects, cm_offset=structure.cm_offset,
                      attitude=structure.attitude), CHASSIS,
              bind=_chassis_binding(g, structure, shared))  # fmt: skip
    levers = {side: WheelLoad(lever, None, const(0.0), None) for side in SIDES}
    creep_coefficients: tuple[Expr, Expr] | tuple[()] = ()
    if contact_law == "soft":
        levers, creep_coefficients = _soft_levers(g, lever, structure)
    load = g.param("N_w", 1.0) if structure.wheel_load else None
    points = structure.contact_points  # their offsets' parameters (none for one point)
    offsets = [g.param(f"dy_{letter}", 0.0) for letter in POINT_LETTERS[:points] if points > 1]
    for side, part in SIDES.items():
        _include_drive(g, structure.drive, part, shared, levers[side].lever, p)
        if points > 1:
            _point_wheel(g, side, part, shared["l"], offsets, (creep, contact_mass, effects),
                         levers, creep_coefficients, structure)  # fmt: skip
            continue
        _join_wheel(g, side, part, shared["l"])
        if structure.cone_field:
            _cone_wheel(g, side, cone)
        elif contact_law == "soft" and not structure.noslip:  # noslip's rows: below
            _soft_wheel(g, side, levers[side], (creep, contact_mass, shared["l"]),
                        creep_coefficients, structure)  # fmt: skip
        elif contact_law not in ("rigid", "soft"):
            max_force = (shared["mu"] * shared["g"] * shared["m"] / 2 if load is None
                         else shared["mu"] * load)  # mu N: N = m g / 2, or the wheel's load
            g.add(_slip_resistor(f"S{side}", contact_law, max_force, vs))
            g.bond(f"0_F{side}", f"S{side}", name=f"slip{side}")
        g.detect_effort(f"F{side}", f"0_F{side}")
    if contact_law == "soft":
        _rotational_rows(g, structure, creep, contact_mass)
    if structure.noslip:  # both wheels' hard rows, and the lateral row they share
        hard_friction_rows(g, tuple(SIDES), g.param("b_f", 1.0))  # their damping B, 1/s
    _chassis_parts(g, structure)
    return g


def _chassis_parts(g: BondGraph, structure: GraphStructure) -> None:
    """The ball casters' creep and the one ball's load-following rolling mass
    (``reference.casters``), and the attitude's rates (``reference.attitude_rates``), where
    the structure has them."""
    if structure.ball_creep:
        ball_creep(g, *(g.param(name, 0.0) for name in BALL_CREEP_PARAMETERS))
    if structure.ball_load:
        ball_load(g, *(symbol(name, "param") for name in BALL_CREEP_PARAMETERS))
    if structure.caster_pitch:
        detect_wheel_torques(g)
    if structure.attitude_rates:
        attitude_rates(g, structure.drive.kind, structure.caster_pitch)


def _chassis_binding(g: BondGraph, structure: GraphStructure,
                     shared: dict[str, Sym]) -> dict[str, Expr]:  # fmt: skip
    """The chassis part's parameters as the robot's graph binds them: its m and Iz, its centre
    of mass' offset d, with the attitude moved by the pitch and roll, and e beside the axle
    (``reference.attitude``)."""
    bind: dict[str, Expr] = {"m": shared["m"], "Iz": shared["Iz"]}
    if structure.cm_offset:
        bind["d"] = g.param("d", 0.0)
    if structure.attitude:
        for name in ATTITUDE_PARAMETERS:
            g.param(name, 0.0)
        if structure.caster_pitch:
            caster_pitch(g)
        ahead, beside = attitude_offsets(structure.caster_pitch)
        bind["d"] = bind["d"] + ahead
        bind["e"] = beside
    return bind


def _include_drive(g: BondGraph, drive: Drive, part: str, shared: dict[str, Sym], lever: Expr,
                   p: RobotParameters) -> None:  # fmt: skip
    """One wheel's drive part (the paper's motor-and-wheel, or ``reference.actuators``'), its
    parameters bound to the robot's shared ones (the drive's own shared by both wheels)."""
    if drive == PAPER_DRIVE:
        bind = {name: shared[name] for name in ("L", "R", "k", "J", "B")}
        g.include(motor_and_wheel(p), part, bind=bind | {"r": lever})
        return
    own = drive_part(drive)
    names = [name for name in ("L", "R", "k", "J", "B") if name in own.parameters]
    for name in DRIVE_PARAMETERS[drive.kind]:
        if name not in g.parameters:
            shared[name] = g.param(name, 1.0)
    bind = {name: shared[name] for name in (*names, *DRIVE_PARAMETERS[drive.kind])}
    g.include(own, part, bind=bind | {"r": lever})


NORMAL_PARAMETERS = ("impratio", "A_n", "b_n", "k_n", "d_min", "d_max", "d_width", "d_mid",
                     "d_power")
"""The normal dynamics' coefficients (``normal_values``)."""


def _floor_graph(g: BondGraph, structure: GraphStructure, shared: dict[str, Sym],
                 p: RobotParameters) -> BondGraph:  # fmt: skip
    """The robot with the cone field and the chassis' height free (``reference.cone_field``):
    the chassis' vertical junction 1_z (I:m_z = m, Se:weight = -m g, integrator z), each
    wheel's lever rho = r - x/2 = r + z/2 and its field on (slip, lateral, normal), its law
    the structure's ``zone``."""
    g.include(chassis(p, side_slip=True, normal=True), CHASSIS,
              bind={name: shared[name] for name in ("m", "Iz", "g")})  # fmt: skip
    height = symbol(f"{CHASSIS}.z", "state")
    defaults = normal_values(p, SoftConstraint())  # MuJoCo's defaults; set per simulation
    impratio, inverse_inertia, damping, stiffness, *solimp = (
        g.param(name, value) for name, value in defaults.items())
    d = impedance(-height, tuple(solimp))  # type: ignore[arg-type]
    motor_bind = {name: shared[name] for name in ("L", "R", "k", "J", "B")}
    for side, part in SIDES.items():
        g.include(motor_and_wheel(p), part, bind=motor_bind | {"r": shared["r"] + 0.5 * height})
        _join_wheel(g, side, part, shared["l"])
        row = NormalRow(height, d, inverse_inertia, damping, stiffness,
                        signal_symbol(f"{part}.w"))  # fmt: skip
        name = f"cone{side}"
        g.add(wheel_cone_on_floor(name, row, (impratio, shared["mu"]), chassis_signal("v"),
                                  chassis_signal("theta_dot"), structure.zone))  # fmt: skip
        g.bond(f"0_F{side}", name, name=f"slip{side}")
        g.bond(f"{CHASSIS}.lateral", name, name=f"lat{side}")
        g.bond(f"{CHASSIS}.normal", name, name=f"normal{side}")
        g.detect_effort(f"F{side}", f"0_F{side}")
    return g


def _cone_wheel(g: BondGraph, side: str, coefficients: tuple[Expr, ...]) -> None:
    """One wheel's friction cone, an IR-field on its 0_F (port ``slip``) and the chassis' 1_u
    (port ``lateral``) in place of its creep and contact inertia rows (``reference.cone_field``;
    ``coefficients`` m_c, c, impratio, mu, a_n)."""
    field = wheel_cone(f"cone{side}", coefficients, chassis_signal("v"),  # type: ignore[arg-type]
                       chassis_signal("theta_dot"))  # fmt: skip
    g.add(field)
    g.bond(f"0_F{side}", field.name, name=f"slip{side}")
    g.bond(f"{CHASSIS}.lateral", field.name, name=f"lat{side}")


def _rotational_rows(g: BondGraph, structure: GraphStructure, creep: Expr,
                     contact_mass: Expr) -> None:  # fmt: skip
    """Each wheel's torsional and rolling rows where the structure has them (module docstring):
    per row, TF:l_j from its junction to 1_<row><side> with R:c and, with the contact inertia,
    I:m_c; the bond into the TF is named <row><side> (its effort the torque the row takes)."""
    wanted = {"spin": structure.torsional_rows, "roll": structure.rolling_rows}
    inertia = "contact_inertia" in structure.graph_effects
    for row, lever in ROTATIONAL_ROWS.items():
        if not wanted[row]:
            continue
        modulus = g.param(lever, 1.0)
        for side, part in SIDES.items():
            name = f"{row}{side}"
            # J nu: the chassis' yaw rate (torsional), the wheel's spin (rolling)
            source = f"{CHASSIS}.1_theta" if row == "spin" else f"{part}.1_w"
            g.add(TF(f"TF_{name}", modulus), OneJunction(f"1_{name}"), R(f"S_{name}", creep))
            g.bond(source, f"TF_{name}", name=name)
            g.bond(f"TF_{name}", f"1_{name}")
            g.bond(f"1_{name}", f"S_{name}")
            if inertia:
                g.add(I(f"M_{name}", contact_mass))
                g.bond(f"1_{name}", f"M_{name}")


def _join_wheel(g: BondGraph, side: str, part: str, half_axle: Expr) -> None:
    """A wheel's rim to the chassis: 1_v (the rim's ground speed) -> 0_F (the ground force),
    which meets the chassis' forward junction and, through TF_l (+-l), its yaw."""
    lever_arm = half_axle if side == "1" else -half_axle
    g.add(OneJunction(f"1_v{side}"), ZeroJunction(f"0_F{side}"), TF(f"TF_l{side}", lever_arm))
    g.bond(f"{part}.rim", f"1_v{side}")
    g.bond(f"1_v{side}", f"0_F{side}")
    g.bond(f"{CHASSIS}.yaw", f"TF_l{side}")
    g.bond(f"TF_l{side}", f"0_F{side}")
    g.bond(f"0_F{side}", f"{CHASSIS}.forward")


POINT_LETTERS = "abcdefghijklmnopqrstuvwxyz"
"""The letters naming a wheel's contact points in the graph (``point_labels``)."""


def point_labels(side: str, points: int) -> list[str]:
    """The graph's names of wheel ``side``'s contact points: its index and a letter ("1a",
    "1b", ...), in the order of ``ReferenceOptions.contact_offsets_m``."""
    if points > len(POINT_LETTERS):
        raise ValueError(f"at most {len(POINT_LETTERS)} contact points per wheel")
    return [f"{side}{letter}" for letter in POINT_LETTERS[:points]]


def _point_wheel(g: BondGraph, side: str, part: str, half_axle: Expr, offsets: list[Sym],
                 rows: tuple[Expr, Expr, tuple[str, ...]], wheels: dict[str, WheelLoad],
                 root: tuple[Expr, Expr] | tuple[()],
                 structure: GraphStructure) -> None:  # fmt: skip
    """A wheel on several contact points (``GraphStructure.contact_points``; ``rows`` each
    point's creep, contact mass and the soft effects): the rim's ground speed 1_v (its bond
    ``rim``) feeds each point's own 0_F (``point_labels``: 0_F1a, 0_F1b, ...), which meets the
    chassis' forward junction and, through its own TF_l of modulus +-(l + offset) (mirrored on
    the right wheel), the chassis' yaw, and carries the point's own creep, contact inertia and
    lateral rows (``_soft_contact``). At 0_F the flows balance as rho w + (l + offset) omega =
    slip + v: each point's slip is the rim speed minus its ground speed v - (l + offset) omega,
    so a turning wheel's points slide against each other by their offsets' difference times
    omega (the scrub). F (the wheel's ground force) is the rim bond's effort, the points'
    forces summed at 1_v; each point's own force is F1a, F1b, ...

    On a free chassis (``wheels``: both wheels' levers and loads, ``rolling_levers``; ``root``
    the load-following creep's coefficients) the roll sinks each point by its own depth: each
    point's rows follow its own load (``_point_load``), it rolls on its own lever
    (``_point_lever``), and its lateral force is its own (``lateral_force1a``, ...)."""
    creep, contact_mass, effects = rows
    g.add(OneJunction(f"1_v{side}"))
    g.bond(f"{part}.rim", f"1_v{side}", name=f"rim{side}")
    sign = 1.0 if side == "1" else -1.0
    for label, offset in zip(point_labels(side, len(offsets)), offsets, strict=True):
        g.add(ZeroJunction(f"0_F{label}"), TF(f"TF_l{label}", sign * (half_axle + offset)))
        g.bond(f"1_v{side}", f"0_F{label}")
        g.bond(f"{CHASSIS}.yaw", f"TF_l{label}")
        g.bond(f"TF_l{label}", f"0_F{label}")
        g.bond(f"0_F{label}", f"{CHASSIS}.forward")
        wheel = _point_load(wheels, side, half_axle, offset, offsets)
        rate = None if structure.lever_rate else wheel.lever_rate
        following = _creep_root(side, wheel, root, half_axle + offset) if root else None
        _soft_contact(g, label, creep, contact_mass, effects, rate, following, wheel_side=side,
                      sideways=structure.attitude_rates)  # fmt: skip
        g.detect_effort(f"F{label}", f"0_F{label}")
        if structure.roll_transfer:
            _point_lever(g, label, part, sign * offset, wheels, half_axle)
        if structure.roll_lateral_force:
            g.detect_effort(f"lateral_force{label}",
                            bond=_lateral_bond(label, effects, following))  # fmt: skip
    g.detect_effort(f"F{side}", bond=f"rim{side}")
    if structure.pitch_transfer:
        g.detect_effort(f"wheel_torque{side}", f"{SIDES[side]}.J")


def _point_lever(g: BondGraph, label: str, part: str, lateral: Expr,
                 wheels: dict[str, WheelLoad], half_axle: Expr) -> None:  # fmt: skip
    """A contact point's own lever on the rolled chassis: the roll psi = (rho_1 - rho_2) / l
    (the wheels' levers r - s_j/2, ``rolling_levers``; s_2 - s_1 = 2 l psi) sinks the point
    at ``lateral`` (+-o: its offset, mirrored on the right wheel) from its wheel's centre
    plane by -lateral psi more, so it rolls on rho_j + lateral psi / 2: MTF:lateral psi / 2
    from the wheel's spin 1_w adds that to its 0_F's rim speed (and takes its torque)."""
    roll = (wheels["1"].lever - wheels["2"].lever) / half_axle
    g.add(MTF(f"MTF_r{label}", 0.5 * lateral * roll))
    g.bond(f"{part}.1_w", f"MTF_r{label}")
    g.bond(f"MTF_r{label}", f"0_F{label}")


def _point_load(wheels: dict[str, WheelLoad], side: str, half_axle: Expr, offset: Expr,
                offsets: list[Sym]) -> WheelLoad:  # fmt: skip
    """A contact point's load change, as its wheel's would be were the wheel all such points
    (the load-following creep's coefficients are the wheel's, ``creep_load_coefficients``):
    the rigid chassis' roll loads each point by its distance l + o from the centre line
    (``roll_share``), so of the roll's part of its wheel's change, (q_j - q_k) / 2, the point
    takes n (l + o) / sum (l + o) of its even share; the part both wheels carry alike (pitch,
    heave) it shares evenly: q_j + (n (l + o) / sum (l + o) - 1) (q_j - q_k) / 2. Its lever
    and the lever's rate are its wheel's (the point's own lever adds at its junction:
    ``_point_lever``)."""
    own, other = wheels[side], wheels["2" if side == "1" else "1"]
    weight = len(offsets) * (half_axle + offset) / sum((half_axle + o for o in offsets[1:]),
                                                       half_axle + offsets[0]) - 1.0  # fmt: skip
    load = own.load + 0.5 * weight * (own.load - other.load)
    rate = None
    if own.load_rate is not None and other.load_rate is not None:
        rate = own.load_rate + 0.5 * weight * (own.load_rate - other.load_rate)
    return WheelLoad(own.lever, own.lever_rate, load, rate)


def _soft_levers(
    g: BondGraph, lever: Expr, structure: GraphStructure
) -> tuple[dict[str, WheelLoad], tuple[Expr, Expr] | tuple[()]]:
    """The soft law's levers (``rolling_levers`` with a roll transfer and the rolling radius,
    else ``lever`` on both wheels) and the load-following creep's coefficients (or none)."""
    effects = structure.graph_effects
    levers = {side: WheelLoad(lever, None, const(0.0), None) for side in SIDES}
    if structure.roll_transfer and "rolling_radius" in effects:
        levers = rolling_levers(g, lever, "side_slip" in effects, structure.sink_lag,
                                pitch=structure.pitch_transfer,
                                lateral_force=structure.roll_lateral_force,
                                heave=structure.roll_heave,
                                points=structure.contact_points)  # fmt: skip
    following = structure.load_following_creep
    root = (g.param("f_N", 0.0), g.param("f_NN", 0.0)) if following else ()
    return levers, root


def _soft_wheel(
    g: BondGraph,
    side: str,
    wheel: WheelLoad,
    coefficients: tuple[Expr, Expr, Expr],
    root: tuple[Expr, Expr] | tuple[()],
    structure: GraphStructure,
) -> None:
    """One wheel's soft contact (``_soft_contact``; ``coefficients`` its creep, contact mass and
    half axle, ``root`` the load-following creep's f_N, f_NN or none) and the signals its loads
    read (``rolling_levers``)."""
    creep, contact_mass, half_axle = coefficients
    effects = structure.graph_effects
    rate = None if structure.lever_rate else wheel.lever_rate
    following = _creep_root(side, wheel, root, half_axle) if root else None
    _soft_contact(g, side, creep, contact_mass, effects, rate, following,
                  sideways=structure.attitude_rates)
    if structure.pitch_transfer:
        g.detect_effort(f"wheel_torque{side}", f"{SIDES[side]}.J")
    if structure.roll_lateral_force:
        g.detect_effort(f"lateral_force{side}", bond=_lateral_bond(side, effects, following))


def _lateral_bond(side: str, effects: tuple[str, ...], following: CreepRoot | None) -> str:
    """The bond whose effort is minus a wheel's whole lateral ground force: its rows'
    transformer's (load-following creep) or, with its creep alone, the creep's."""
    if "side_slip" not in effects or ("contact_inertia" in effects and following is None):
        raise ValueError("the lateral force as one bond needs side-slip, and with contact "
                         "inertia the load-following creep's transformer")  # fmt: skip
    return f"lat{side}" if following is not None else f"lat_c{side}"


ROLL_PARAMETERS = ("rho_N", "rho_NN", "rho_NNN", "k_v", "k_u", "k_w")
PITCH_PARAMETERS = ("k_f", "k_p", "k_pw")
"""The roll transfer's lateral force and the pitch transfer's coefficients (``pitch_values``)."""
"""The roll load transfer's coefficients (``rolling_levers``, ``parameter_values``)."""


@dataclass(frozen=True)
class WheelLoad:
    """One wheel's lever under the roll load transfer (``rolling_levers``).

    Attributes:
        lever: its lever arm r - s(N)/2, m.
        lever_rate: its rate of change, m/s (None without a sink lag).
        load: its load change dN_j from rest as the sink follows it (the lag's state), N.
        load_rate: d(load)/dt, N/s (None without a sink lag).
    """

    lever: Expr
    lever_rate: Expr | None
    load: Expr
    load_rate: Expr | None


def rolling_levers(
    g: BondGraph,
    rho: Expr,
    side_slip: bool,
    lagged: bool,
    pitch: bool = False,
    lateral_force: bool = False,
    heave: bool = False,
    points: int = 1,
) -> dict[str, WheelLoad]:
    """Each wheel's lever arm under the turn's roll load transfer, its load change, and with
    ``lagged`` their rates of change (else None), by wheel index.

    The load moves from the inner wheel to the outer, dN = (h F_lat + I_spin (w1 + w2)
    theta_dot) / l between them: the lateral ground force F_lat at the contact points, h below
    the centre of mass, and the spinning wheels' gyroscopic torque. F_lat = m (du/dt + v
    theta_dot) is k_v v theta_dot + k_u u, as ``roll_values`` sets them: with side-slip and
    contact inertia (each wheel's lateral force -c u - m_c (du/dt + v theta_dot)),
    F_lat = -2 c u m / (m + 2 m_c) exactly (the centre of mass on the axle), transients
    included; else m v theta_dot, the steady turn's. Wheel 1 (left, inner in a left turn)
    carries -dN/2 more, wheel 2 +dN/2. Its lever arm r - s(N)/2 follows its load, to third
    order about the rest load: rho + rho_N dN_j + rho_NN dN_j^2 + rho_NNN dN_j^3 (the odd
    terms add in the levers' difference, ``ddxval.soft_contact.lever_load_cubic_coefficient``).
    With ``lagged`` the sink follows the load through a first-order lag
    (``ReferenceOptions.sink_lag_s``): dN_j is then the state q_j, tau_n dq_j/dt = (its load's
    share) - q_j, and the lever's rate (rho_N + 2 rho_NN q_j + 3 rho_NNN q_j^2) dq_j/dt a
    function of the state.

    With a lag, a load may carry accelerations (the state's rate holds them; the engine
    eliminates them with the dependent storage): ``lateral_force`` takes F_lat as the wheels'
    lateral ground forces themselves (signals ``lateral_force1``, ``lateral_force2``, which
    ``build_robot_graph`` detects; on ``points`` contact points per wheel each point's,
    ``lateral_force1a``, ...), exact whatever the centre of mass' offset, in place of k_u u;
    ``pitch`` adds to each wheel the pitch balance's share k_p (F1 + F2) + k_pw
    (J dw1/dt + J dw2/dt) (``pitch_values``; the torques on the wheels' rotor inertias are
    the signals ``wheel_torque1``, ``wheel_torque2``). With ``heave`` each wheel also carries
    k_h dN^2 (``ReferenceOptions.roll_heave_1_N``).
    """
    if (pitch or lateral_force) and not lagged:
        raise ValueError("a load with accelerations needs the sink lag (a state's rate)")
    slope, curve = g.param("rho_N", 0.0), g.param("rho_NN", 0.0)
    cubic = g.param("rho_NNN", 0.0)
    transfer, common = _load_terms(g, side_slip, pitch, lateral_force, heave, points)
    lag = g.param("tau_n", 1.0) if lagged else None
    levers: dict[str, WheelLoad] = {}
    for side, share in (("1", -0.5), ("2", 0.5)):
        load, rate, load_rate = share * transfer + common, None, None
        if lag is not None:
            state = symbol(f"load{side}", "state")
            load_rate = (load - state) / lag
            g.integrate(f"load{side}", load_rate)
            load, rate = state, (slope + 2.0 * curve * state
                                 + 3.0 * cubic * state * state) * load_rate  # fmt: skip
        arm = rho + slope * load + curve * load * load + cubic * load * load * load
        levers[side] = WheelLoad(arm, rate, load, load_rate)
    return levers


def _load_terms(g: BondGraph, side_slip: bool, pitch: bool, lateral_force: bool,
                heave: bool, points: int = 1) -> tuple[Expr, Expr]:  # fmt: skip
    """(the roll transfer dN, the load both wheels carry more), N (``rolling_levers``)."""
    k_v, k_u, k_w = g.param("k_v", 0.0), g.param("k_u", 0.0), g.param("k_w", 0.0)
    spin = signal_symbol(f"{SIDES['1']}.w") + signal_symbol(f"{SIDES['2']}.w")
    transfer = (k_v * chassis_signal("v") + k_w * spin) * chassis_signal("theta_dot")
    if lateral_force:
        labels = [label for side in SIDES for label in point_labels(side, points)] if (
            points > 1) else list(SIDES)  # fmt: skip
        forces = sum((signal_symbol(f"lateral_force{label}") for label in labels[1:]),
                     signal_symbol(f"lateral_force{labels[0]}"))  # fmt: skip
        transfer = transfer + g.param("k_f", 0.0) * forces
    elif side_slip:
        transfer = transfer + k_u * chassis_signal("u")
    common: Expr = const(0.0)
    if pitch:
        k_p, k_pw = g.param("k_p", 0.0), g.param("k_pw", 0.0)
        torques = signal_symbol("wheel_torque1") + signal_symbol("wheel_torque2")
        common = k_p * (signal_symbol("F1") + signal_symbol("F2")) + k_pw * torques
    if heave:
        common = common + g.param("k_h", 0.0) * transfer * transfer
    return transfer, common


def _graph_name(contact_law: str, effects: tuple[str, ...], structure: GraphStructure) -> str:
    extra = f": creep + {', '.join(effects)}" if effects else ""
    if structure.normal_dynamics:
        extra += {"cone": ", friction cone, normal dynamics",
                  "bottom": ", normal dynamics inside the friction cone",
                  "top": ", wheels off the floor"}[structure.zone]
    elif structure.cone_field:
        extra += ", friction cone (height held)"
    if structure.contact_points > 1:
        extra += f", {structure.contact_points} points per wheel"
    rows = [name for name, wanted in (("torsional", structure.torsional_rows),
                                      ("rolling", structure.rolling_rows)) if wanted]  # fmt: skip
    extra += f", {' and '.join(rows)} rows" if rows else ""
    if structure.noslip:
        extra += ", hard friction rows (noslip)"
    if structure.ball_creep:
        extra += ", ball casters' creep"
    if structure.ball_load:
        extra += ", the ball's load-following rolling mass"
    if structure.attitude:
        extra += ", the chassis' attitude"
    return f"differential-drive robot ({contact_law} contact{extra})"


def _slip_resistor(name: str, law: ContactLaw, max_force: Expr, slip_scale: Expr) -> R:
    if law == "paper":  # F = S * slip, S = mu m g / 2 (N s/m by the implied 1 m/s scale)
        return R(name, max_force)
    return R(name, effort_of_flow=lambda slip: max_force * tanh(slip / slip_scale))


@dataclass(frozen=True)
class CreepRoot:
    """A wheel's load-following creep (``_creep_root``): its friction rows scale by root^2.

    Attributes:
        root: 1 + f_N q + f_NN q^2, q the wheel's lagged load change (``WheelLoad.load``).
        rate: d(root)/dt, a function of the state (through the sink lag's rate).
        slip: the wheel's longitudinal slip, rho w - (its centre's forward speed), m/s.
    """

    root: Expr
    rate: Expr
    slip: Expr


def _creep_root(side: str, wheel: WheelLoad, coefficients: tuple[Expr, Expr],
                half_axle: Expr) -> CreepRoot:  # fmt: skip
    """The root of a wheel's creep factor R(s_0) / R(s) at its lagged load (``rolling_levers``;
    ``coefficients`` the graph's f_N, f_NN of ``ddxval.soft_contact.creep_load_coefficients``)."""
    if wheel.load_rate is None:
        raise ValueError("load-following creep needs a sink lag (its load's rate)")
    slope, curve = coefficients
    q = wheel.load
    arm = half_axle if side == "1" else -half_axle  # the wheel centre moves at v - (+-l) omega
    centre = chassis_signal("v") - arm * chassis_signal("theta_dot")
    return CreepRoot(root=1.0 + slope * q + curve * q * q,
                     rate=(slope + 2.0 * curve * q) * wheel.load_rate,
                     slip=wheel.lever * signal_symbol(f"{SIDES[side]}.w") - centre)  # fmt: skip


def _soft_contact(g: BondGraph, side: str, creep: Expr, contact_mass: Expr,
                  effects: tuple[str, ...], lever_rate: Expr | None = None,
                  following: CreepRoot | None = None, wheel_side: str | None = None,
                  sideways: bool = False) -> None:  # fmt: skip
    """One wheel's soft contact: longitudinal creep, and the effects chosen (module docstring).

    Given the wheel's ``lever_rate`` (with contact inertia), Se:J_r = m_c (d rho/dt) w on 1_s
    takes back the part of m_c d(slip)/dt that the lever's rate contributes: MuJoCo's J qacc
    is m_c rho dw/dt, the J-dot v term (the contact point moving on the wheel) left out.

    Given ``following`` (load-following creep), the wheel's rows hang from its contact through
    a modulated transformer MTF:root (MTF_f on the longitudinal bond, MTF_lat on the lateral),
    so that every row's force, as the contact feels it, is root^2 times the rest law's: the
    rows see root times the flow and return root times their effort. The row sources (J_c,
    J_r, J_lat) carry root once, so that they arrive as root^2; the contact inertia's
    d(root flow)/dt = root flow' + root' flow has its root' part taken back by Se:J_f
    (= m_c root' slip) and Se:J_flat (= m_c root' u), as MuJoCo's (aref - J qacc) / R has no
    rate of R.
    """
    theta_dot = chassis_signal("theta_dot")
    scale: Expr = const(1.0) if following is None else following.root
    contact = f"0_F{side}"
    if following is not None:
        g.add(MTF(f"MTF_f{side}", following.root))
        g.bond(contact, f"MTF_f{side}", name=f"slip{side}")
    g.add(R(f"S{side}", creep))
    if "contact_inertia" not in effects:
        if following is None:
            g.bond(contact, f"S{side}", name=f"slip{side}")
        else:
            g.bond(f"MTF_f{side}", f"S{side}", name=f"slip_f{side}")
    else:
        g.add(
            OneJunction(f"1_s{side}"),
            I(f"M_c{side}", contact_mass),
            Se(f"J_c{side}", -scale * contact_mass * chassis_signal("u") * theta_dot),
        )
        if following is None:
            g.bond(contact, f"1_s{side}", name=f"slip{side}")
        else:
            g.bond(f"MTF_f{side}", f"1_s{side}", name=f"slip_f{side}")
            g.add(Se(f"J_f{side}", contact_mass * following.rate * following.slip))
            g.bond(f"J_f{side}", f"1_s{side}")
        g.bond(f"1_s{side}", f"S{side}")
        g.bond(f"1_s{side}", f"M_c{side}")
        g.bond(f"J_c{side}", f"1_s{side}")
        if lever_rate is not None:
            wheel = signal_symbol(f"{SIDES[wheel_side or side]}.w")
            g.add(Se(f"J_r{side}", scale * contact_mass * lever_rate * wheel))
            g.bond(f"J_r{side}", f"1_s{side}")
    if "side_slip" in effects:
        _lateral_rows(g, side, creep, contact_mass, "contact_inertia" in effects, following,
                      sideways)  # fmt: skip


def _lateral_rows(g: BondGraph, side: str, creep: Expr, contact_mass: Expr, inertia: bool,
                  following: CreepRoot | None, sideways: bool = False) -> None:  # fmt: skip
    """A wheel's lateral creep (and with ``inertia`` its contact inertia and J-dot source) on
    the chassis' lateral junction, behind MTF_lat with ``following`` (``_soft_contact``), and
    with ``sideways`` the creep's push as the rolling chassis slides the contact point across
    (``reference.attitude_rates``)."""
    lateral = f"{CHASSIS}.lateral"
    scale: Expr = const(1.0) if following is None else following.root
    if following is not None:
        g.add(MTF(f"MTF_lat{side}", following.root), OneJunction(f"1_lat{side}"))
        g.bond(lateral, f"MTF_lat{side}", name=f"lat{side}")
        g.bond(f"MTF_lat{side}", f"1_lat{side}")
        lateral = f"1_lat{side}"
    g.add(R(f"S_lat{side}", creep))
    g.bond(lateral, f"S_lat{side}", name=f"lat_c{side}")
    if sideways:
        g.add(Se(f"S_roll{side}", sideways_rolling_push(g, creep, scale)))
        g.bond(f"S_roll{side}", lateral)
    if inertia:
        theta_dot = chassis_signal("theta_dot")
        jdot = Se(f"J_lat{side}", -scale * contact_mass * chassis_signal("v") * theta_dot)
        g.add(I(f"M_lat{side}", contact_mass), jdot)
        g.bond(lateral, f"M_lat{side}", name=f"lat_m{side}")
        g.bond(f"J_lat{side}", lateral, name=f"lat_j{side}")
        if following is not None:
            g.add(Se(f"J_flat{side}", contact_mass * following.rate * chassis_signal("u")))
            g.bond(f"J_flat{side}", lateral)


def uses_cone_law(options: ReferenceOptions) -> bool:
    """Whether the scenario runs on the numerical cone law (``reference.cone``)."""
    return options.contact_law == "soft" and "friction_cone" in options.soft_effects


@cache
def robot_model(structure: GraphStructure) -> Model:
    """The compiled reference model of a graph structure (parameters are set per simulation).

    Its states are co-energy variables, the currents and speeds (i, w, v, theta_dot, u) rather
    than the momenta: the same equations, better scaled for the solvers (LSODA takes 883
    right-hand sides for the paper's 20 s turn instead of 1097, and stays non-stiff).
    """
    graph = build_robot_graph(structure)
    return compile_model(derive_equations(graph, variables="co-energy"))


def parameter_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """Graph parameter values from the shared parameter record and the reference's options."""
    inertial = inertial_parameters(parameters, options)  # the ball casters' rolling inertia
    values = {name: getattr(inertial, field) for name, field in PARAMETER_FIELDS.items()}
    values["v_s"] = options.slip_scale_m_s
    if options.wheel_support is not None and options.contact_law in ("paper", "coulomb"):
        values["N_w"] = options.wheel_load_N
    if options.cm_offset:
        values["d"] = chassis_inertia(parameters, options).ahead_of_axle_m
    if options.ball_creep:
        values |= ball_creep_values(options)
    if options.ball_rolling_radius_m:
        values |= ball_load_values(options)
    if options.attitude:
        values |= attitude_values(parameters, options)
    if options.caster_pitch_compliance_rad_per_N_m > 0.0:
        values |= caster_pitch_values(inertial, options)
    if options.attitude_rates:
        values["I_s"] = options.wheel_spin_inertia_kg_m2
    if options.contact_law == "soft":
        points = options.points_per_wheel
        contact = soft_contact(parameters, options.soft, options.wheel_support, points)
        radius = parameters.wheel_radius_m
        if points > 1:
            values |= point_values(parameters, options)
        values["rho"] = (
            contact.rolling_radius_m if "rolling_radius" in options.soft_effects else radius
        )
        values["c"] = contact.creep_damping_N_s_per_m
        values["m_c"] = contact.contact_mass_kg
        if options.noslip:  # the hard rows' reference damping B (``noslip_rows``)
            values["b_f"] = contact.damping_1_s
        if "friction_cone" in options.soft_effects:  # the cone field's (``cone_field``)
            values["impratio"] = options.soft.impratio
            values["a_n"] = options.soft.stiffness_1_s2 * contact.impedance * contact.sink_m
        if "normal_dynamics" in options.soft_effects:
            values |= normal_values(parameters, options.soft)
        if options.roll_transfer:
            values |= roll_values(inertial, options)
        if options.sink_lag_s > 0.0:
            values["tau_n"] = options.sink_lag_s
        if options.pitch_arm_m != 0.0 or options.roll_lateral_force:
            values |= pitch_values(parameters, options)
        if options.roll_heave_1_N != 0.0:
            values["k_h"] = options.roll_heave_1_N
        mu = parameters.friction_coefficient
        for lever, friction in (("l_s", options.torsional_friction_m),
                                ("l_r", options.rolling_friction_m)):  # fmt: skip
            if friction > 0.0:
                values[lever] = row_lever_m(friction, mu)
        if options.load_following_creep and options.wheel_support is not None:
            values["f_N"], values["f_NN"] = creep_load_coefficients(
                options.soft, options.wheel_support, radius, mu, points)
    return values


def check_point_offsets(parameters: RobotParameters, offsets: tuple[float, ...]) -> None:
    """Each contact point inside the half axle (``ReferenceOptions.contact_offsets_m``; one
    beyond the axle's midpoint would sit on the other wheel's side), else ParameterError."""
    if any(abs(offset) >= parameters.half_axle_m for offset in offsets):
        raise ParameterError("contact_offsets_m", offsets,
                             f"|offset| < the half axle {parameters.half_axle_m} m",
                             "reference options")  # fmt: skip


def point_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """The contact points' offsets dy_a, dy_b, ... (``_point_wheel``), each inside the half
    axle (``check_point_offsets``)."""
    offsets = options.contact_offsets_m
    check_point_offsets(parameters, offsets)
    letters = POINT_LETTERS[: len(offsets)]
    return {f"dy_{letter}": offset for letter, offset in zip(letters, offsets, strict=True)}


def normal_values(parameters: RobotParameters, constraint: SoftConstraint) -> dict[str, float]:
    """The normal dynamics' coefficients (``_floor_graph``): impratio, A (``soft_contact``'s
    inverse inertia), solref's B and K after refsafe, and solimp, all MuJoCo's settings'."""
    inverse_inertia = soft_contact(parameters, constraint).inverse_inertia_1_kg
    own = (constraint.impratio, inverse_inertia, constraint.damping_1_s,
           constraint.stiffness_1_s2, *constraint.solimp)  # fmt: skip
    return dict(zip(NORMAL_PARAMETERS, own, strict=True))


def roll_share(parameters: RobotParameters, options: ReferenceOptions) -> float:
    """The share of a roll moment M that moves load between the wheels, as dN = share M / l:
    1 on one point per wheel; on points at offsets o_j of each wheel's centre plane
    (``ReferenceOptions.contact_offsets_m``), each as stiff (one depth, one load), the rigid
    chassis rolled by psi sinks the point at y by y psi more, so its load changes k y psi,
    and the moment 2 k psi sum_j (l + o_j)^2 = M moves 2 k psi sum_j (l + o_j) between the
    wheels: share = l sum_j (l + o_j) / sum_j (l + o_j)^2 (4 l^2 / (4 l^2 + w^2) for a
    cylinder's two ends, +-w/2: each wheel's own width resists some of the roll)."""
    half, offsets = parameters.half_axle_m, options.contact_offsets_m
    return half * sum(half + o for o in offsets) / sum((half + o) ** 2 for o in offsets)


def roll_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """``rolling_levers``' coefficients: rho_N, rho_NN, rho_NNN of the lever's load dependence
    (``lever_load_coefficients``, ``lever_load_cubic_coefficient``), k_v = m h / l or
    k_u = -2 c m h / ((m + 2 m_c) l) (``rolling_levers``), and k_w = I_spin / l (all 0 without
    a roll lever)."""
    support = options.wheel_support
    if support is None or not options.roll_transfer:
        return dict.fromkeys(ROLL_PARAMETERS, 0.0)
    p, points = parameters, options.points_per_wheel
    slope, curve = lever_load_coefficients(options.soft, support, p.wheel_radius_m,
                                           p.friction_coefficient, points)  # fmt: skip
    half_axle, lever = p.half_axle_m, options.roll_lever_m
    # The roll itself, phi = (s2 - s1) / (2 l), does not move the weight over the wheels'
    # contact points: the centre of mass is on the axle, and a sphere touches the floor right
    # below its centre, so the contact points roll with the axle.
    cubic = lever_load_cubic_coefficient(options.soft, support, p.wheel_radius_m,
                                         p.friction_coefficient, points)  # fmt: skip
    share = roll_share(p, options)
    values = {"rho_N": slope, "rho_NN": curve, "rho_NNN": cubic,
              "k_v": share * p.mass_kg * lever / half_axle, "k_u": 0.0,
              "k_w": share * options.wheel_spin_inertia_kg_m2 / half_axle}  # fmt: skip
    if {"side_slip", "contact_inertia"} <= set(options.soft_effects):
        contact = soft_contact(p, options.soft, support, points)  # a wheel's rows: its points'
        m, m_c = p.mass_kg, points * contact.contact_mass_kg
        values["k_v"] = 0.0
        values["k_u"] = (-2.0 * points * contact.creep_damping_N_s_per_m * m / (m + 2.0 * m_c)
                         * share * lever / half_axle)  # fmt: skip
    return values


def pitch_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """``rolling_levers``' coefficients of the accelerations' load terms: k_f = -h / l (the
    lateral rows' efforts resist, so F_lat = -(e_1 + e_2); with ``roll_lateral_force``, else
    0), k_p = h / (2 x_k) and k_pw = I_spin / (2 x_k J) (the rotor inertia J's torque is
    J dw/dt, of which the wheel body's spin I_spin carries angular momentum; with a pitch
    arm), each only where the graph has it."""
    p, arm = parameters, options.pitch_arm_m
    h, spin = options.roll_lever_m, options.wheel_spin_inertia_kg_m2
    values: dict[str, float] = {}
    if options.roll_lateral_force:
        values["k_f"] = -roll_share(p, options) * h / p.half_axle_m
    if arm != 0.0:
        values["k_p"] = h / (2.0 * arm)
        values["k_pw"] = spin / (2.0 * arm * p.rotor_inertia_kg_m2)
    return values


CONE_PLACES = ((11.8, -5.4), (12.6, -4.0))
"""Where ``robot_layout`` draws the wheels' cone fields."""
VERTICAL_PLACES = {"chassis.1_z": (14.4, -6.0), "chassis.m_z": (16.0, -6.0),
                   "chassis.weight": (14.4, -7.3), "chassis.vz": (15.8, -5.0)}  # fmt: skip
"""Where ``robot_layout`` draws the chassis' vertical motion, 1_z beneath both cones (the normal
dynamics)."""


def robot_layout(contact_law: ContactLaw = "paper", soft_effects: tuple[SoftEffect, ...] = (),
                 cone_field: bool = False) -> dict[str, tuple[float, float]]:  # fmt: skip
    """Drawing positions echoing the paper's Fig. 2: left motor-wheel chain on top, right
    below; between them the chassis, 1_theta on the left (reached from both contacts through
    TF:l) and 1_v on the right, so that no bond crosses another; inertial-frame outputs to
    the right of 1_v; the soft law's lateral junction 1_u below them, its six contact
    elements on an arc beneath it; with ``cone_field`` each wheel's cone in their place, beneath
    1_u (wheel 1's reached past the chassis' left; ``VERTICAL_PLACES`` its normal dynamics)."""
    inertia = contact_law == "soft" and "contact_inertia" in soft_effects and not cone_field
    where: dict[str, tuple[float, float]] = {}
    for (side, part), y in zip(SIDES.items(), (3.0, -3.0), strict=True):
        up = 1.0 if y > 0 else -1.0
        own = [f"{part}.{name}" for name in ("U", "1_i", "k", "1_w", "TF_r")]
        chain = (*own, f"1_v{side}", f"0_F{side}")
        for i, name in enumerate(chain):
            where[name] = (1.6 * i, y)
        where[f"{part}.L"] = (1.6 - 0.5, y + 1.1 * up)
        where[f"{part}.R"] = (1.6 + 0.5, y + 1.1 * up)
        where[f"{part}.i"] = (1.6, y - 1.0 * up)
        where[f"{part}.J"] = (4.8 - 0.5, y + 1.1 * up)
        where[f"{part}.B"] = (4.8 + 0.5, y + 1.1 * up)
        where[f"{part}.w"] = (4.8, y - 1.0 * up)
        where[f"F{side}"] = (10.6, y + 0.6 * up)
        where[f"TF_l{side}"] = (8.6, 1.5 * up)
        if inertia:
            where[f"1_s{side}"] = (9.6, y + 1.2 * up)
            where[f"S{side}"] = (8.6, y + 2.2 * up)
            where[f"M_c{side}"] = (9.6, y + 2.4 * up)
            where[f"J_c{side}"] = (10.6, y + 2.2 * up)
        else:
            where[f"S{side}"] = (9.6, y + 1.2 * up)
    where["chassis.1_theta"] = (8.0, 0.0)
    where["chassis.Iz"] = (6.4, 0.0)
    where["chassis.theta_dot"] = (6.6, -1.0)
    where["chassis.1_v"] = (12.0, 0.0)
    where["chassis.m"] = (12.0, 1.2)
    where["chassis.v"] = (12.0, -1.2)
    for axis, y in (("x", 1.0), ("y", -0.2)):
        where[f"chassis.MTF_{'cos' if axis == 'x' else 'sin'}"] = (14.0, y)
        where[f"chassis.1_{axis}"] = (15.8, y)
        where[f"chassis.{axis}_dot"] = (17.3, y)
    # the soft law's lateral junction: 1_u below the outputs, reached through MGY:rot, its
    # six contact elements on an arc beneath it, its own share of x, y to the right
    centre = (15.4, -3.0)
    where["chassis.MGY_rot"] = (13.4, -1.9)
    where["chassis.1_u"] = centre
    where["chassis.m_u"] = (15.4, -1.8)
    where["chassis.u"] = (16.7, -2.0)
    arc = zip(("S_lat1", "M_lat1", "J_lat1", "S_lat2", "M_lat2", "J_lat2"),
              (200, 224, 248, 272, 296, 320), strict=True)  # fmt: skip
    for name, degrees in arc:
        angle = math.radians(degrees)
        where[name] = (centre[0] + 2.0 * math.cos(angle), centre[1] + 1.7 * math.sin(angle))
    where |= dict(zip(("cone1", "cone2"), CONE_PLACES, strict=True)) if cone_field else {}
    where |= VERTICAL_PLACES if cone_field and "normal_dynamics" in soft_effects else {}
    for axis, y in (("x", -2.7), ("y", -3.7)):
        where[f"chassis.MTF_u{'sin' if axis == 'x' else 'cos'}"] = (17.6, y)
        where[f"chassis.1_{axis}u"] = (19.2, y)
        where[f"chassis.{axis}u_dot"] = (20.6, y)
    return where
