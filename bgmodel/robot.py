"""The seed paper's differential-drive robot (Joshi et al., Fig. 2) built with the engine:
the reference simulator.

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
"""

from __future__ import annotations

from functools import cache

import numpy as np

from bgmodel.elements import GY, MTF, TF, I, Input, OneJunction, R, Se, ZeroJunction
from bgmodel.equations import derive_equations
from bgmodel.errors import SimulationFailedError
from bgmodel.expr import Expr, cos, sin, symbol, tanh
from bgmodel.graph import BondGraph
from bgmodel.simulate import Model, compile_model, simulate
from ddxval.errors import SimulationError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.scenario import CONTACT_LAWS, ContactLaw, Scenario
from ddxval.trajectory import Trajectory

SIMULATOR = "bgmodel"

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


def build_robot_graph(
    parameters: RobotParameters = PAPER_PARAMETERS,
    contact_law: ContactLaw = "paper",
    slip_scale_m_s: float = 0.01,
) -> BondGraph:
    """The robot's bond graph (paper Fig. 2) with the chosen wheel-ground contact law."""
    if contact_law not in CONTACT_LAWS:
        raise ValueError(f"contact_law = {contact_law!r}; allowed: {', '.join(CONTACT_LAWS)}")
    p = parameters
    g = BondGraph(f"differential-drive robot ({contact_law} contact)")
    r = g.param("r", p.wheel_radius_m)
    l_ = g.param("l", p.half_axle_m)
    mu = g.param("mu", p.friction_coefficient)
    grav = g.param("g", p.gravity_m_s2)
    vs = g.param("v_s", slip_scale_m_s)
    g.add(
        OneJunction("1_v"), I("m", p.mass_kg), OneJunction("1_theta"), I("Iz", p.yaw_inertia_kg_m2)
    )
    g.bond("1_v", "m")
    g.bond("1_theta", "Iz")
    normal_load = grav * symbol("m", "param") / 2  # N = m g / 2 per wheel (I:m owns m)

    for side, lever, modulus in (("1", "TF_l", l_), ("2", "TF_nl", -l_)):
        g.add(
            Se(f"U{side}", Input()),
            OneJunction(f"1_i{side}"),
            I(f"L{side}", p.inductance_H),
            R(f"R{side}", p.resistance_ohm),
            GY(f"k{side}", p.motor_constant_Nm_per_A),
            OneJunction(f"1_w{side}"),
            I(f"J{side}", p.rotor_inertia_kg_m2),
            R(f"B{side}", p.viscous_friction_Nm_s_per_rad),
            TF(f"TF_r{side}", r),
            OneJunction(f"1_v{side}"),
            ZeroJunction(f"0_F{side}"),
            TF(lever, modulus),
        )
        g.bond(f"U{side}", f"1_i{side}")
        g.bond(f"1_i{side}", f"L{side}")
        g.bond(f"1_i{side}", f"R{side}")
        g.bond(f"1_i{side}", f"k{side}")
        g.bond(f"k{side}", f"1_w{side}")
        g.bond(f"1_w{side}", f"J{side}")
        g.bond(f"1_w{side}", f"B{side}")
        g.bond(f"1_w{side}", f"TF_r{side}")
        g.bond(f"TF_r{side}", f"1_v{side}")
        g.bond(f"1_v{side}", f"0_F{side}")
        g.bond("1_theta", lever)
        g.bond(lever, f"0_F{side}")
        g.bond(f"0_F{side}", "1_v")
        if contact_law != "rigid":
            g.add(_contact(f"S{side}", contact_law, mu * normal_load, vs))
            g.bond(f"0_F{side}", f"S{side}", name=f"slip{side}")
        for junction, quantity in ((f"1_i{side}", "i"), (f"1_w{side}", "w")):
            g.detect_flow(f"{quantity}{side}", junction)
        g.detect_effort(f"F{side}", f"0_F{side}")

    g.detect_flow("v", "1_v")
    theta_dot = g.detect_flow("theta_dot", "1_theta")
    theta = g.integrate("theta", theta_dot)
    g.add(
        OneJunction("1_x"),
        OneJunction("1_y"),
        MTF("MTF_cos", cos(theta)),
        MTF("MTF_sin", sin(theta)),
    )
    for axis in ("x", "y"):
        g.bond("1_v", f"MTF_{'cos' if axis == 'x' else 'sin'}")
        g.bond(f"MTF_{'cos' if axis == 'x' else 'sin'}", f"1_{axis}")
        g.integrate(axis, g.detect_flow(f"{axis}_dot", f"1_{axis}"))
    return g


def _contact(name: str, law: ContactLaw, max_force: Expr, slip_scale: Expr) -> R:
    if law == "paper":  # F = S * slip, S = mu m g / 2 (N s/m by the implied 1 m/s scale)
        return R(name, max_force)
    return R(name, effort_of_flow=lambda slip: max_force * tanh(slip / slip_scale))


@cache
def robot_model(contact_law: ContactLaw) -> Model:
    """The compiled reference model for a contact law (parameters are set per simulation)."""
    return compile_model(derive_equations(build_robot_graph(contact_law=contact_law)))


def parameter_values(parameters: RobotParameters, slip_scale_m_s: float) -> dict[str, float]:
    """Graph parameter values from the shared parameter record."""
    values = {name: getattr(parameters, field) for name, field in PARAMETER_FIELDS.items()}
    values["v_s"] = slip_scale_m_s
    return values


TRAJECTORY_SIGNALS = ("v", "theta_dot", "w1", "w2", "i1", "i2", "F1", "F2")


def simulate_reference(scenario: Scenario) -> Trajectory:
    """Simulate a scenario with the bond-graph reference; raises SimulationError on failure."""
    options = scenario.reference
    model = robot_model(options.contact_law)
    eq = model.equations
    breakpoints = sorted(
        {*scenario.left_voltage.breakpoints_s, *scenario.right_voltage.breakpoints_s}
    )
    t = scenario.sample_times_s
    result = simulate(
        model,
        (0.0, scenario.duration_s),
        parameters=parameter_values(scenario.parameters, options.slip_scale_m_s),
        inputs={"U1": scenario.left_voltage, "U2": scenario.right_voltage},
        t_eval=t,
        method=options.method,
        rtol=options.rtol,
        atol=options.atol,
        breakpoints=breakpoints,
    )
    try:
        result.raise_for_status()
    except SimulationFailedError as exc:
        raise SimulationError(SIMULATOR, exc.time_s, exc.reason) from exc
    exprs = [eq.signals[name] for name in TRAJECTORY_SIGNALS]
    has_slip = options.contact_law != "rigid"
    if has_slip:
        exprs += [eq.flows["slip1"], eq.flows["slip2"]]
    values = dict(zip(TRAJECTORY_SIGNALS + (("slip1", "slip2") if has_slip else ()),
                      result.evaluate(exprs), strict=True))  # fmt: skip
    zeros = np.zeros_like(t)
    normal = scenario.parameters.wheel_normal_load_N * np.ones_like(t)
    return Trajectory(
        simulator=SIMULATOR,
        scenario=scenario.name,
        t=t,
        x=result.state("x"),
        y=result.state("y"),
        theta=result.state("theta"),
        v=values["v"],
        theta_dot=values["theta_dot"],
        w1=values["w1"],
        w2=values["w2"],
        i1=values["i1"],
        i2=values["i2"],
        F1=values["F1"],
        F2=values["F2"],
        slip1=values.get("slip1", zeros),
        slip2=values.get("slip2", zeros),
        N1=normal,
        N2=normal.copy(),
        info={
            "contact_law": options.contact_law,
            "method": options.method,
            "rtol": options.rtol,
            "nfev": result.nfev,
        },
    )


def robot_layout() -> dict[str, tuple[float, float]]:
    """Drawing positions echoing the paper's Fig. 2: left motor-wheel chain on top, right
    below, the chassis (1_v, 1_theta) between them, inertial-frame outputs on the right."""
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
        where[f"S{side}"] = (9.6, y + 1.2 * up)
        where[f"F{side}"] = (10.6, y + 0.6 * up)
    where["TF_l"] = (9.6, 1.4)
    where["TF_nl"] = (9.6, -1.4)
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
    return where
