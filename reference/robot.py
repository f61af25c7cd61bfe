"""The seed paper's differential-drive robot (Joshi et al., Fig. 2) as a bond graph.

Structure, junction names as in the paper (left side shown; the right mirrors it with
index 2 and transformer modulus -l)::

    Se:U1 -> 1_i1 -> GY:k1 -> 1_w1 -> TF:r1 -> 1_v1 -> 0_F1 -> 1_v        (I:m)
             |  \\            |  \\                     |  \\
           I:L1 R:R1       I:J1 R:B1              R:S1  TF:l <- 1_theta (I:Iz)

    1_v -> MTF:cos(theta) -> 1_x (Df -> integrator x)
    1_v -> MTF:sin(theta) -> 1_y (Df -> integrator y);  1_theta (Df -> integrator theta)

At 0_F1 the flows balance as r*w1 + l*theta_dot = slip1 + v, i.e. slip1 = r*w1 - (v - l*theta_dot):
the rim speed minus the ground speed of the wheel centre (the paper's v1 = v - l*theta_dot).

Contact laws for the resistor S (``ReferenceOptions.contact_law``):

- ``paper``: F = S*slip with S = mu*m*g/2 (Eq. 8). S as printed is a force; used as a damper
  coefficient it carries an implied 1 m/s velocity scale (F = mu*N*slip/(1 m/s)).
- ``coulomb``: F = mu*N*tanh(slip/v_s), N = m*g/2 per wheel, v_s = ``slip_scale_m_s``.
- ``rigid``: no slip. The wheel and chassis inertias become dependent (derivative causality),
  which the engine eliminates: the independent states are the two currents and two wheel
  momenta (plus x, y, theta).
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
"""

from __future__ import annotations

import math
from functools import cache

from bgmodel.elements import GY, MGY, MTF, TF, I, Input, OneJunction, R, Se, ZeroJunction
from bgmodel.equations import derive_equations
from bgmodel.expr import Expr, cos, sin, symbol, tanh
from bgmodel.graph import BondGraph
from bgmodel.simulate import Model, compile_model
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.soft_contact import soft_contact
from reference.options import CONTACT_LAWS, SOFT_EFFECTS, ContactLaw, ReferenceOptions, SoftEffect

# Graph parameter name -> RobotParameters field (one source of truth for the numbers).
PARAMETER_FIELDS: dict[str, str] = {
    "L1": "inductance_H",
    "L2": "inductance_H",
    "R1": "resistance_ohm",
    "R2": "resistance_ohm",
    "k1": "motor_constant_Nm_per_A",
    "k2": "motor_constant_Nm_per_A",
    "J1": "rotor_inertia_kg_m2",
    "J2": "rotor_inertia_kg_m2",
    "B1": "viscous_friction_Nm_s_per_rad",
    "B2": "viscous_friction_Nm_s_per_rad",
    "r": "wheel_radius_m",
    "l": "half_axle_m",
    "m": "mass_kg",
    "Iz": "yaw_inertia_kg_m2",
    "mu": "friction_coefficient",
    "g": "gravity_m_s2",
}
SOFT_PARAMETERS = ("rho", "c", "m_c")
"""The soft law's coefficients: lever arm, creep damping, contact mass (``parameter_values``)."""
SIDES = ("1", "2")


def build_robot_graph(
    parameters: RobotParameters = PAPER_PARAMETERS,
    contact_law: ContactLaw = "paper",
    slip_scale_m_s: float = 0.01,
    soft_effects: tuple[SoftEffect, ...] = SOFT_EFFECTS,
) -> BondGraph:
    """The robot's bond graph (paper Fig. 2) with the chosen wheel-ground contact law."""
    if contact_law not in CONTACT_LAWS:
        raise ValueError(f"contact_law = {contact_law!r}; allowed: {', '.join(CONTACT_LAWS)}")
    effects = soft_effects if contact_law == "soft" else ()
    p = parameters
    g = BondGraph(_graph_name(contact_law, effects))
    l_ = g.param("l", p.half_axle_m)
    mu = g.param("mu", p.friction_coefficient)
    grav = g.param("g", p.gravity_m_s2)
    vs = g.param("v_s", slip_scale_m_s)
    if contact_law == "soft":
        lever = g.param("rho", p.wheel_radius_m)
        creep = g.param("c", 1.0)
        contact_mass = g.param("m_c", 1.0)
        g.param("r", p.wheel_radius_m)
    else:
        lever = g.param("r", p.wheel_radius_m)
    g.add(
        OneJunction("1_v"), I("m", p.mass_kg), OneJunction("1_theta"), I("Iz", p.yaw_inertia_kg_m2)
    )
    g.bond("1_v", "m")
    g.bond("1_theta", "Iz")
    mass = symbol("m", "param")  # I:m owns the parameter m
    v = g.detect_flow("v", "1_v")
    theta_dot = g.detect_flow("theta_dot", "1_theta")
    theta = g.integrate("theta", theta_dot)
    u = None
    if "side_slip" in effects:
        g.add(OneJunction("1_u"), I("m_u", mass), MGY("MGY_rot", -mass * theta_dot))
        g.bond("1_u", "m_u")
        g.bond("1_v", "MGY_rot")
        g.bond("MGY_rot", "1_u")
        u = g.detect_flow("u", "1_u")

    for side in SIDES:
        modulus = l_ if side == "1" else -l_
        _motor_and_wheel(g, side, p, lever)
        g.add(ZeroJunction(f"0_F{side}"), TF(f"TF_l{side}", modulus))
        g.bond(f"1_v{side}", f"0_F{side}")
        g.bond("1_theta", f"TF_l{side}")
        g.bond(f"TF_l{side}", f"0_F{side}")
        g.bond(f"0_F{side}", "1_v")
        if contact_law == "soft":
            _soft_contact(g, side, creep, contact_mass, effects, v, u, theta_dot)
        elif contact_law != "rigid":
            max_force = mu * grav * mass / 2  # mu N with N = m g / 2 per wheel
            g.add(_slip_resistor(f"S{side}", contact_law, max_force, vs))
            g.bond(f"0_F{side}", f"S{side}", name=f"slip{side}")
        g.detect_effort(f"F{side}", f"0_F{side}")

    g.add(OneJunction("1_x"), OneJunction("1_y"))
    g.add(MTF("MTF_cos", cos(theta)), MTF("MTF_sin", sin(theta)))
    for axis, mtf in (("x", "MTF_cos"), ("y", "MTF_sin")):
        g.bond("1_v", mtf)
        g.bond(mtf, f"1_{axis}")
    forward = {axis: g.detect_flow(f"{axis}_dot", f"1_{axis}") for axis in ("x", "y")}
    if u is not None:  # the lateral velocity's share: (-u sin, u cos)
        g.add(OneJunction("1_xu"), OneJunction("1_yu"))
        g.add(MTF("MTF_usin", -sin(theta)), MTF("MTF_ucos", cos(theta)))
        for axis, mtf in (("x", "MTF_usin"), ("y", "MTF_ucos")):
            g.bond("1_u", mtf)
            g.bond(mtf, f"1_{axis}u")
            forward[axis] = forward[axis] + g.detect_flow(f"{axis}u_dot", f"1_{axis}u")
    for axis in ("x", "y"):
        g.integrate(axis, forward[axis])
    return g


def _graph_name(contact_law: str, effects: tuple[str, ...]) -> str:
    extra = f": creep + {', '.join(effects)}" if effects else ""
    return f"differential-drive robot ({contact_law} contact{extra})"


def _motor_and_wheel(g: BondGraph, side: str, p: RobotParameters, lever: Expr) -> None:
    """Se:U -> 1_i (I:L, R:R) -> GY:k -> 1_w (I:J, R:B) -> TF:lever -> 1_v<side>."""
    g.add(
        Se(f"U{side}", Input()),
        OneJunction(f"1_i{side}"),
        I(f"L{side}", p.inductance_H),
        R(f"R{side}", p.resistance_ohm),
        GY(f"k{side}", p.motor_constant_Nm_per_A),
        OneJunction(f"1_w{side}"),
        I(f"J{side}", p.rotor_inertia_kg_m2),
        R(f"B{side}", p.viscous_friction_Nm_s_per_rad),
        TF(f"TF_r{side}", lever),
        OneJunction(f"1_v{side}"),
    )
    for tail, head in (
        (f"U{side}", f"1_i{side}"),
        (f"1_i{side}", f"L{side}"),
        (f"1_i{side}", f"R{side}"),
        (f"1_i{side}", f"k{side}"),
        (f"k{side}", f"1_w{side}"),
        (f"1_w{side}", f"J{side}"),
        (f"1_w{side}", f"B{side}"),
        (f"1_w{side}", f"TF_r{side}"),
        (f"TF_r{side}", f"1_v{side}"),
    ):
        g.bond(tail, head)
    g.detect_flow(f"i{side}", f"1_i{side}")
    g.detect_flow(f"w{side}", f"1_w{side}")


def _slip_resistor(name: str, law: ContactLaw, max_force: Expr, slip_scale: Expr) -> R:
    if law == "paper":  # F = S * slip, S = mu m g / 2 (N s/m by the implied 1 m/s scale)
        return R(name, max_force)
    return R(name, effort_of_flow=lambda slip: max_force * tanh(slip / slip_scale))


def _soft_contact(
    g: BondGraph,
    side: str,
    creep: Expr,
    contact_mass: Expr,
    effects: tuple[str, ...],
    v: Expr,
    u: Expr | None,
    theta_dot: Expr,
) -> None:
    """One wheel's soft contact: longitudinal creep, and the effects chosen (module docstring)."""
    g.add(R(f"S{side}", creep))
    if "contact_inertia" not in effects:
        g.bond(f"0_F{side}", f"S{side}", name=f"slip{side}")
    else:
        assert u is not None  # contact_inertia needs side_slip (ReferenceOptions checks)
        g.add(
            OneJunction(f"1_s{side}"),
            I(f"M_c{side}", contact_mass),
            Se(f"J_c{side}", -contact_mass * u * theta_dot),
        )
        g.bond(f"0_F{side}", f"1_s{side}", name=f"slip{side}")
        g.bond(f"1_s{side}", f"S{side}")
        g.bond(f"1_s{side}", f"M_c{side}")
        g.bond(f"J_c{side}", f"1_s{side}")
    if "side_slip" in effects:
        g.add(R(f"S_lat{side}", creep))
        g.bond("1_u", f"S_lat{side}", name=f"lat_c{side}")
        if "contact_inertia" in effects:
            jdot = Se(f"J_lat{side}", -contact_mass * v * theta_dot)
            g.add(I(f"M_lat{side}", contact_mass), jdot)
            g.bond("1_u", f"M_lat{side}", name=f"lat_m{side}")
            g.bond(f"J_lat{side}", "1_u", name=f"lat_j{side}")


def model_key(options: ReferenceOptions) -> tuple[ContactLaw, tuple[SoftEffect, ...]]:
    """What selects the compiled model: the law, and the soft effects for the soft law."""
    law = options.contact_law
    return law, options.soft_effects if law == "soft" else ()


@cache
def robot_model(
    contact_law: ContactLaw, soft_effects: tuple[SoftEffect, ...] = SOFT_EFFECTS
) -> Model:
    """The compiled reference model for a contact law (parameters are set per simulation)."""
    graph = build_robot_graph(contact_law=contact_law, soft_effects=soft_effects)
    return compile_model(derive_equations(graph))


def parameter_values(parameters: RobotParameters, options: ReferenceOptions) -> dict[str, float]:
    """Graph parameter values from the shared parameter record and the reference's options."""
    values = {name: getattr(parameters, field) for name, field in PARAMETER_FIELDS.items()}
    values["v_s"] = options.slip_scale_m_s
    if options.contact_law == "soft":
        contact = soft_contact(parameters, options.soft)
        radius = parameters.wheel_radius_m
        values["rho"] = (
            contact.rolling_radius_m if "rolling_radius" in options.soft_effects else radius
        )
        values["c"] = contact.creep_damping_N_s_per_m
        values["m_c"] = contact.contact_mass_kg
    return values


def robot_layout(
    contact_law: ContactLaw = "paper", soft_effects: tuple[SoftEffect, ...] = ()
) -> dict[str, tuple[float, float]]:
    """Drawing positions echoing the paper's Fig. 2: left motor-wheel chain on top, right
    below, the chassis (1_v, 1_theta) between them, inertial-frame outputs on the right; the
    soft law's lateral junction 1_u between the chassis and the outputs."""
    inertia = contact_law == "soft" and "contact_inertia" in soft_effects
    where: dict[str, tuple[float, float]] = {}
    for side, y in (("1", 3.0), ("2", -3.0)):
        up = 1.0 if y > 0 else -1.0
        chain = (f"U{side}", f"1_i{side}", f"k{side}", f"1_w{side}", f"TF_r{side}", f"1_v{side}",
                 f"0_F{side}")  # fmt: skip
        for i, name in enumerate(chain):
            where[name] = (1.6 * i, y)
        where[f"L{side}"] = (1.6 - 0.5, y + 1.1 * up)
        where[f"R{side}"] = (1.6 + 0.5, y + 1.1 * up)
        where[f"i{side}"] = (1.6, y - 1.0 * up)
        where[f"J{side}"] = (4.8 - 0.5, y + 1.1 * up)
        where[f"B{side}"] = (4.8 + 0.5, y + 1.1 * up)
        where[f"w{side}"] = (4.8, y - 1.0 * up)
        where[f"F{side}"] = (10.6, y + 0.6 * up)
        where[f"TF_l{side}"] = (9.6, 1.4 * up)
        if inertia:
            where[f"1_s{side}"] = (9.6, y + 1.2 * up)
            where[f"S{side}"] = (8.6, y + 2.2 * up)
            where[f"M_c{side}"] = (9.6, y + 2.4 * up)
            where[f"J_c{side}"] = (10.6, y + 2.2 * up)
        else:
            where[f"S{side}"] = (9.6, y + 1.2 * up)
    where["1_v"] = (12.0, 1.4)
    where["1_theta"] = (12.0, -1.4)
    where["m"] = (12.0, 2.6)
    where["Iz"] = (12.0, -2.6)
    where["v"] = (12.0, 0.4)
    where["theta_dot"] = (13.4, -1.4)
    where["MTF_cos"] = (13.6, 2.6)
    where["MTF_sin"] = (13.6, 1.4)
    where["1_x"] = (15.2, 2.6)
    where["1_y"] = (15.2, 1.4)
    where["x_dot"] = (16.6, 2.6)
    where["y_dot"] = (16.6, 1.4)
    # the soft law's lateral junction: 1_u below the outputs, its six contact elements on an
    # arc beneath it (wheel 1 left, wheel 2 right), its own share of x, y to the right
    centre = (17.0, -2.2)
    where["MGY_rot"] = (14.6, -0.6)
    where["1_u"] = centre
    where["m_u"] = (17.0, -0.8)
    where["u"] = (18.4, -1.2)
    arc = zip(("S_lat1", "M_lat1", "J_lat1", "S_lat2", "M_lat2", "J_lat2"),
              (190, 222, 254, 286, 318, 350), strict=True)  # fmt: skip
    for name, degrees in arc:
        angle = math.radians(degrees)
        where[name] = (centre[0] + 2.2 * math.cos(angle), centre[1] + 1.8 * math.sin(angle))
    for axis, y in (("x", -1.0), ("y", -2.2)):
        where[f"MTF_u{'sin' if axis == 'x' else 'cos'}"] = (20.6, y)
        where[f"1_{axis}u"] = (22.0, y)
        where[f"{axis}u_dot"] = (23.2, y)
    return where
