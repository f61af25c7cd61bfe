"""The normal dynamics built in the robot's bond graph (``reference.robot``'s ``_floor_graph``:
the chassis' vertical motion and each wheel's cone field on (slip, lateral, normal)) against
hand derivations, and against the plain-float cone law (``reference.cone``'s ``ConeModel``) as a
cross-check. Every expected number is derived in the comments."""

import dataclasses

import numpy as np
import pytest
from scipy.optimize import brentq

from bgmodel.codegen import compile_function
from bgmodel.drawing import render
from bgmodel.expr import symbol
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters
from ddxval.reference.cone import (
    AIRBORNE,
    CONTACT,
    FLIGHT,
    FLOOR,
    INSIDE,
    SLIDING,
    STATES,
    ConeLaw,
    ConeModel,
    GraphConeModel,
    run_cone_law,
)
from ddxval.reference.cone_field import impedance
from ddxval.reference.options import SOFT_EFFECTS
from ddxval.reference.robot import GraphStructure, build_robot_graph, robot_layout, robot_model
from ddxval.reference.simulator import reference_options
from ddxval.soft_contact import SoftConstraint
from tests.test_bgmodel_drawing import overlaps_in_figure

CONSTRAINT = SoftConstraint()
VOLTAGES = (-10.0, 15.0)


def _law(p: RobotParameters, constraint: SoftConstraint = CONSTRAINT,
         in_graph: bool = True) -> ConeLaw:  # fmt: skip
    return ConeLaw(p, constraint, normal_dynamics=True, bounce_speed_m_s=1e-4, in_graph=in_graph)


def _models(p: RobotParameters, constraint: SoftConstraint = CONSTRAINT):
    def voltage(k):
        return lambda t: VOLTAGES[k]

    return (GraphConeModel(_law(p, constraint), voltage(0), voltage(1)),
            ConeModel(_law(p, constraint, False), voltage(0), voltage(1)))  # fmt: skip


def _state(**given: float) -> np.ndarray:
    y = np.zeros(len(STATES))
    for name, value in given.items():
        y[STATES.index(name)] = value
    return y


def _hand_impedance(x: float, solimp: tuple) -> float:
    """MuJoCo's getimpedance, written out: h = |x| / width (1 from h >= 1 on)."""
    dmin, dmax, width, mid, power = solimp
    h = min(abs(x) / width, 1.0)
    y = h**power / mid ** (power - 1) if h <= mid else 1 - (1 - h) ** power / (1 - mid) ** (
        power - 1)
    return dmin + y * (dmax - dmin)


@pytest.mark.parametrize("solimp", [(0.9, 0.95, 0.001, 0.5, 2.0), (0.5, 0.99, 0.002, 0.3, 3.0),
                                    (0.8, 0.8, 0.001, 0.5, 2.0)])  # fmt: skip
def test_the_graphs_impedance_is_mujocos(solimp: tuple) -> None:
    # d(x) as the graph writes it, exp(p log h), against x^p by hand: below and above the
    # midpoint, at 0 (d = dmin), beyond the width (dmax) and for negative x (|x|).
    x = symbol("x", "state")
    d = compile_function("d", [impedance(x, solimp)], ["x"], [], [], "scalar")
    for value in (0.0, 1e-5, 2.5e-4, 0.5 * solimp[2], 0.9 * solimp[2], 2 * solimp[2], -3e-4):
        (graph,) = d(0.0, [value], [], [])
        assert graph == pytest.approx(_hand_impedance(value, solimp), rel=1e-14, abs=1e-15)
        assert graph == pytest.approx(SoftConstraint(solimp=solimp).impedance(value), rel=1e-14)


def _hand_sink(p: RobotParameters) -> float:
    """The rest sink s by hand: each wheel's normal force -D_n jar_n with jar_n = K d(s) z =
    -K d(s) s, D_n = d / ((1 - d) A), carries m g / 2; A = 1/m + l^2 / (3 Iz)."""
    a = 1 / p.mass_kg + p.half_axle_m**2 / (3 * p.yaw_inertia_kg_m2)
    k = 1 / (0.95**2 * 0.02**2 * 1.0**2)  # dmax, solref timeconst 0.02 s, dampratio 1

    def excess(s: float) -> float:
        d = _hand_impedance(s, CONSTRAINT.solimp)
        return k * d * d * s / ((1 - d) * a) - p.mass_kg * p.gravity_m_s2 / 2

    return brentq(excess, 1e-12, 1e-2, xtol=1e-18, rtol=1e-15)


def test_at_rest_each_wheel_carries_half_the_weight_at_the_impedance_laws_sink() -> None:
    # At z = -s (the hand sink), everything else at rest: the chassis does not accelerate
    # vertically (2 f_n = m g), each field's normal effort is -m g / 2; 1% deeper it is
    # pushed up, 1% shallower it sinks.
    p = PAPER_PARAMETERS
    graph, _ = _models(p)
    graph.voltages = (lambda t: 0.0, lambda t: 0.0)
    sink = _hand_sink(p)
    rates = graph.derivative(0.0, _state(z=-sink), CONTACT)
    force, share = graph.forces(0.0, _state(z=-sink), CONTACT)
    assert abs(rates[STATES.index("vz")]) < 1e-9 * p.gravity_m_s2
    assert force[:, 0] == pytest.approx([p.mass_kg * p.gravity_m_s2 / 2] * 2, rel=1e-9)
    assert np.all(force[:, 1:] == 0.0) and share == 1.0
    assert graph.derivative(0.0, _state(z=-1.01 * sink), CONTACT)[STATES.index("vz")] > 0
    assert graph.derivative(0.0, _state(z=-0.99 * sink), CONTACT)[STATES.index("vz")] < 0


def test_in_flight_the_chassis_falls_and_the_wheels_spin_freely() -> None:
    # Off the floor: vz' = -g, the motors alone on the wheels, J w' = k i - B w, the chassis'
    # speeds change only by the rotating frame (v' = u omega, u' = -v omega).
    p = PAPER_PARAMETERS
    graph, _ = _models(p)
    y = _state(z=1e-3, vz=0.2, i1=1.0, i2=-2.0, w1=3.0, w2=4.0, v=0.5, u=0.01, omega=0.7)
    rates = dict(zip(STATES, graph.derivative(0.0, y, FLIGHT), strict=True))
    k, b, j = p.motor_constant_Nm_per_A, p.viscous_friction_Nm_s_per_rad, p.rotor_inertia_kg_m2
    assert rates["vz"] == pytest.approx(-p.gravity_m_s2, rel=1e-14)
    assert rates["z"] == 0.2
    assert rates["w1"] == pytest.approx((k * 1.0 - b * 3.0) / j, rel=1e-14)
    assert rates["w2"] == pytest.approx((k * -2.0 - b * 4.0) / j, rel=1e-14)
    assert rates["v"] == pytest.approx(0.01 * 0.7, rel=1e-14)
    assert rates["u"] == pytest.approx(-0.5 * 0.7, rel=1e-14)
    assert rates["omega"] == 0.0


def _random_states(count: int, spread: float, sink: float, seed: int) -> list[np.ndarray]:
    """States of the robot's size times ``spread``, the height about the rest sink."""
    rng = np.random.default_rng(seed)
    scale = np.array([1, 1, 10, 10, 0.3, 0.05, 1, 1, 1, 1, 0, 0.01]) * spread
    rows = rng.normal(size=(count, len(STATES))) * scale
    rows[:, STATES.index("z")] = -sink * (1 + 0.5 * spread * rng.normal(size=count))
    return list(rows)


def _mismatch(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b) / (np.abs(b) + 1.0)))


@pytest.mark.parametrize(("mu", "spread"), [(0.1, 1.0), (1.0, 0.01)])
def test_the_graphs_modes_are_the_cone_laws_right_hand_sides(mu: float, spread: float) -> None:
    # A cross-check, not the physics: both solve MuJoCo's primal stationarity for the same rows
    # (the graph by the engine's Newton on its fields' rates, the cone law by its own Newton
    # on the cost): every rate of every mode agrees to round-off, 1e-12 of (|rate| + 1)
    # (measured: 1e-14), sliding on the cone (mu = 0.1) and inside it (mu = 1, a hundredth).
    p = builtin_scenario("skid_low_mu").parameters.replace(friction_coefficient=mu)
    graph, cone = _models(p)
    for y in _random_states(30, spread, graph.law.rest_sink_m, seed=7):
        for mode in (CONTACT, FLIGHT, SLIDING):
            assert _mismatch(graph.derivative(0.0, y, mode), cone.derivative(0.0, y, mode)) < 1e-12
        force, share = graph.forces(0.0, y, SLIDING)
        cone_force, cone_share = cone.forces(0.0, y, SLIDING)
        assert share == pytest.approx(cone_share, rel=1e-12)
        assert np.max(np.abs(force - cone_force)) < 1e-10 * (1 + np.max(np.abs(cone_force)))


def test_inside_the_cone_the_bottom_zone_graph_is_the_cone_graph_without_newton() -> None:
    # Inside both cones the projection is its bottom zone -D jar, affine in the rates: the
    # engine eliminates it symbolically (no Newton system) and its rates are the cone fields'
    # Newton solution to round-off (mu = 1, states a hundredth of the robot's size).
    assert robot_model(INSIDE).equations.newton == [] and robot_model(FLOOR).equations.newton
    p = builtin_scenario("skid_low_mu").parameters.replace(friction_coefficient=1.0)
    graph, _ = _models(p)
    checked = 0
    for y in _random_states(20, 0.01, graph.law.rest_sink_m, seed=11):
        x = [float(y[k]) for k in graph.to_graph]
        values = graph.inside(0.0, x, list(VOLTAGES))
        forces = np.array(values[len(x):]).reshape(2, 3) * [-1.0, 1.0, -1.0]
        if np.all(np.hypot(forces[:, 1], forces[:, 2]) < forces[:, 0]):
            checked += 1
            cone = np.array(graph.cone(0.0, x, list(VOLTAGES))[: len(x)])
            assert _mismatch(np.array(values[: len(x)]), cone) < 1e-12
    assert checked >= 15


# The prescribed slip (as tests/test_reference_cone_lift.py): wheels of a huge rotor inertia J
# spun at w0 with the chassis at rest on the floor's surface (x = 0: d = dmin, rho = r), so
# the contact point slides at u = r w0 and both wheels' rows are alike. jar_t = B u + kappa
# f_t with kappa = 2/m + r^2/J the contact point's acceleration per unit friction of each
# wheel; on the cone's surface f_n = (mu |jar_t| - a_z) / (R(0) (1 + mu^2)) (impratio 1),
# f_t = -mu f_n, so |jar_t| = B u - kappa mu f_n; and m a_z = 2 f_n - m g. a_z > 0 (the
# wheels lift) iff 2 f_n > m g at a_z = 0, i.e. mu (B u - kappa mu N) > R(0) (1 + mu^2) N,
# N = m g / 2: the slip speed u* = N (R(0) (1 + mu^2) + mu^2 kappa) / (mu B).
MU = 0.05
HEAVY = PAPER_PARAMETERS.replace(friction_coefficient=MU, rotor_inertia_kg_m2=1e4)


def _lift_slip_speed() -> float:
    p = HEAVY
    a = 1 / p.mass_kg + p.half_axle_m**2 / (3 * p.yaw_inertia_kg_m2)
    r0 = (1 - 0.9) / 0.9 * a  # dmin = 0.9
    b = 2 / (0.95 * 0.02)  # solref's B = 2 / (dmax timeconst)
    kappa = 2 / p.mass_kg + p.wheel_radius_m**2 / p.rotor_inertia_kg_m2
    load = p.mass_kg * p.gravity_m_s2 / 2
    return load * (r0 * (1 + MU**2) + MU**2 * kappa) / (MU * b)


@pytest.mark.parametrize("factor", [0.98, 1.02])
def test_the_graph_lifts_above_the_closed_form_slip_only(factor: float) -> None:
    graph, _ = _models(HEAVY)
    graph.voltages = (lambda t: 0.0, lambda t: 0.0)
    w0 = factor * _lift_slip_speed() / HEAVY.wheel_radius_m
    assert (graph.lift(0.0, _state(w1=w0, w2=w0)) > 0) == (factor > 1)


@pytest.mark.parametrize(("factor", "lost"), [(0.7, False), (1.5, True)])
def test_a_prescribed_slip_holds_or_loses_contact_in_the_graph(factor: float, lost: bool) -> None:
    # From rest at the sink, slipping at factor x u* for 0.1 s (the chassis gains about
    # mu g t = 0.05 m/s, the slip stays clear of u*): the contact mode alone below, a loss of
    # contact (a mode change) above.
    w0 = factor * _lift_slip_speed() / HEAVY.wheel_radius_m
    law = _law(HEAVY)
    start = _state(w1=w0, w2=w0, z=-law.rest_sink_m)
    run = run_cone_law(law, lambda t: 0.0, lambda t: 0.0, np.linspace(0.0, 0.1, 11), [], "RK45",
                       1e-8, 1e-10, initial_state=start)  # fmt: skip
    assert (run.mode_changes > 0) == lost


@pytest.mark.parametrize(("name", "bound_m"), [
    ("low_friction_step", 1e-7), ("skid_low_mu", 1e-9), ("spin_low_mu", 1e-9)])  # fmt: skip
def test_the_graphs_modes_run_the_cone_laws_trajectory(name: str, bound_m: float) -> None:
    # The same equations (above) through the same hybrid runner at the scenario's own solver
    # settings (LSODA, rtol 1e-8): the skid and the spin take the same steps and agree to
    # round-off amplified by their 150-180 mode changes (measured 1.3e-12 m, 7e-15 m); the
    # step's 15 s take different steps (1160 and 1273 right-hand sides) and agree to the
    # integrator's error (measured 1.75e-8 m over 4.8 m travelled).
    scenario = builtin_scenario(name)
    options = reference_options(scenario)
    breaks = sorted({*scenario.left_voltage.breakpoints_s, *scenario.right_voltage.breakpoints_s})
    runs = []
    for in_graph in (True, False):
        law = _law(scenario.parameters, options.soft, in_graph)
        runs.append(run_cone_law(law, scenario.left_voltage, scenario.right_voltage,
                                 scenario.sample_times_s, breaks,
                                 options.method, options.rtol, options.atol))  # fmt: skip
    graph, cone = runs
    x, y = STATES.index("x"), STATES.index("y")
    apart = np.hypot(*(graph.states[:, k] - cone.states[:, k] for k in (x, y)))
    assert np.max(apart) < bound_m
    assert graph.mode_changes == cone.mode_changes > 0


def test_a_zone_alone_needs_the_normal_dynamics() -> None:
    with pytest.raises(ValueError, match="a zone alone needs"):
        GraphStructure("soft", SOFT_EFFECTS[:4], cone_field=True, zone="top")
    with pytest.raises(ValueError, match="allowed: cone, bottom, top"):
        GraphStructure("soft", SOFT_EFFECTS, cone_field=True, zone="middle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="normal dynamics"):
        ConeLaw(PAPER_PARAMETERS, CONSTRAINT, False, 1e-4, in_graph=True)
    assert FLOOR.normal_dynamics and AIRBORNE.normal_dynamics and INSIDE.normal_dynamics
    assert not dataclasses.replace(FLOOR, soft_effects=SOFT_EFFECTS[:3]).normal_dynamics


@pytest.mark.parametrize("structure", [FLOOR, INSIDE, AIRBORNE])
def test_the_normal_dynamics_graph_is_drawn_without_overlaps(structure: GraphStructure) -> None:
    graph = build_robot_graph(structure)
    drawing = render(graph, positions=robot_layout("soft", SOFT_EFFECTS, cone_field=True))
    assert overlaps_in_figure(drawing.figure) == ([], [])
    shown = {text for text, _ in drawing.boxes}
    assert {"IR:cone1", "IR:cone2", "I:chassis.m_z", "Se:chassis.weight"} <= shown
    assert {"normal1", "normal2"} <= set(graph.bonds) <= shown
