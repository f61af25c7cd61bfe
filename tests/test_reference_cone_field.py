"""The friction cone built in the robot's bond graph (``reference.cone_field``: one IR-field per
wheel, the chassis' height held) against the numerical cone law outside it
(``reference.cone``, MuJoCo's primal problem solved by its own Newton), and against the soft
graph's linear rows inside the cone."""

import dataclasses

import numpy as np
import pytest

from bgmodel import simulate
from bgmodel.drawing import render
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.parameters import RobotParameters
from ddxval.reference.cone import ConeLaw, ConeModel
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions
from ddxval.reference.robot import (
    GraphStructure,
    build_robot_graph,
    parameter_values,
    robot_layout,
    robot_model,
)
from ddxval.reference.simulator import simulate_reference
from tests.test_bgmodel_drawing import overlaps_in_figure

HELD = SOFT_EFFECTS[:4]  # the friction cone without the normal dynamics
CONE = GraphStructure("soft", SOFT_EFFECTS[:3], cone_field=True)
VOLTAGES = (-10.0, 15.0)
# The cone law's states (reference.cone.STATES) by the graph's co-energy state names.
GRAPH_STATES = {"f_left.L": "i1", "f_right.L": "i2", "f_left.J": "w1", "f_right.J": "w2",
                "f_chassis.m": "v", "f_chassis.m_u": "u", "f_chassis.Iz": "omega",
                "chassis.theta": "theta", "chassis.x": "x", "chassis.y": "y"}  # fmt: skip
CONE_STATES = ("i1", "i2", "w1", "w2", "v", "u", "omega", "theta", "x", "y")


def _options(method: str = "RK45", rtol: float = 1e-8) -> ReferenceOptions:
    return ReferenceOptions(contact_law="soft", soft_effects=HELD, method=method, rtol=rtol,
                            atol=rtol * 1e-2)  # fmt: skip


def _graph_rates(structure: GraphStructure, p: RobotParameters, state: dict[str, float]) -> dict:
    """dx/dt of a robot graph at ``state`` (cone-law names), by cone-law name."""
    model = robot_model(structure)
    values = parameter_values(p, _options())
    rhs = model.right_hand_side(False, "scalar")
    c = rhs.prepare([values.get(n, model.equations.parameters[n]) for n in model.parameter_names])
    x = [state[GRAPH_STATES[name]] for name in model.state_names]
    rates = rhs.evaluate(0.0, x, c, list(VOLTAGES))
    return {GRAPH_STATES[name]: rate for name, rate in zip(model.state_names, rates, strict=True)}


def _cone_rates(p: RobotParameters, state: dict[str, float]) -> tuple[dict, bool]:
    """dx/dt of the cone law at ``state``, and whether both wheels are inside the cone."""
    law = ConeLaw(p, ReferenceOptions().soft, normal_dynamics=False, bounce_speed_m_s=1e-4)
    model = ConeModel(law, lambda t: VOLTAGES[0], lambda t: VOLTAGES[1])
    y = np.array([*(state[n] for n in CONE_STATES), -law.rest_sink_m, 0.0])
    _, forces, _ = model.accelerations(y.tolist(), "contact")
    inside = all(np.hypot(f[1], f[2]) < p.friction_coefficient * f[0] for f in forces)
    rates = model.derivative(0.0, y, "contact")
    return dict(zip(CONE_STATES, rates[:10].tolist(), strict=True)), inside


def _states(count: int, spread: float, seed: int) -> list[dict[str, float]]:
    """Random states (A, rad/s, m/s, rad/s, rad, m) of the robot's size times ``spread``."""
    scale = np.array([1.0, 1.0, 10.0, 10.0, 0.3, 0.05, 1.0, 1.0, 1.0, 1.0]) * spread
    draws = np.random.default_rng(seed).normal(size=(count, 10)) * scale
    return [dict(zip(CONE_STATES, row.tolist(), strict=True)) for row in draws]


def _mismatch(a: dict[str, float], b: dict[str, float]) -> float:
    return max(abs(a[n] - b[n]) / (abs(b[n]) + 1.0) for n in CONE_STATES)


@pytest.mark.parametrize(("mu", "spread", "inside"), [(0.1, 1.0, False), (1.0, 0.01, True)])
def test_the_graphs_cone_is_the_cone_laws_right_hand_side(mu: float, spread: float,
                                                          inside: bool) -> None:  # fmt: skip
    # Both solve MuJoCo's primal stationarity M (a - a0) = J^T f(J a - aref) for the same rows,
    # the cone law by its own Newton on the cost (gradient to 1e-14 of its forces), the graph
    # by the engine's on the accelerations of its fields (residuals to 64 eps of their terms):
    # every rate agrees to round-off, here 1e-12 of (|rate| + 1) (measured: 5e-14) on states
    # sliding on the cone (mu = 0.1, the robot's speeds) and inside it (mu = 1, a hundredth).
    p = builtin_scenario("skid_low_mu").parameters.replace(friction_coefficient=mu)
    zones = []
    for state in _states(40, spread, seed=3):
        cone, within = _cone_rates(p, state)
        zones.append(within)
        assert _mismatch(_graph_rates(CONE, p, state), cone) < 1e-12
    assert zones.count(inside) >= 30  # mostly the zone asked for


def test_inside_the_cone_the_field_is_the_soft_graphs_pair_of_rows() -> None:
    # Inside the cone each row's force is -D jar = -m_c J qacc - c J v: the soft graph's
    # I:M_c + R:c (and its J-dot source) on each wheel's slip and lateral junction, the same
    # right-hand side to round-off (the Newton solution against the engine's affine one).
    p = builtin_scenario("skid_low_mu").parameters.replace(friction_coefficient=1.0)
    soft = GraphStructure("soft", SOFT_EFFECTS[:3])
    for state in _states(20, 0.01, seed=5):
        assert _mismatch(_graph_rates(CONE, p, state), _graph_rates(soft, p, state)) < 1e-12


@pytest.mark.parametrize(("name", "duration_s"), [("skid_low_mu", 4.0), ("spin_low_mu", 4.0),
                                                  ("low_friction_step", 3.0)])  # fmt: skip
def test_the_graphs_cone_runs_the_cone_laws_trajectory(name: str, duration_s: float) -> None:
    # The same equations (above) integrated by RK45 at rtol 1e-10: the cone law carries the
    # held height and its speed as two more (constant) states, which enter solve_ivp's RMS
    # error norm, so the two take different steps and agree to their integrators' error, not
    # to round-off. Measured, at most along the runs: 5.8 pm (skid), 12.6 pm (spin), 72 pm
    # (the step's first 3 s, 1.05 m travelled), and about 100 times that at rtol 1e-8 (0.92 nm,
    # 0.41 nm, 11 nm: the integrators' error scaling with rtol, which a difference of the
    # equations would not have). Bound: 3e-10 m, a few times rtol times the metre travelled.
    scenario = dataclasses.replace(builtin_scenario(name), duration_s=duration_s)
    options = _options(rtol=1e-10)
    reference = simulate_reference(scenario.with_options("reference", options))
    breaks = sorted({*scenario.left_voltage.breakpoints_s, *scenario.right_voltage.breakpoints_s})
    run = simulate(robot_model(CONE), (0.0, duration_s),
                   parameters=parameter_values(scenario.parameters, options),
                   inputs={"left.U": scenario.left_voltage, "right.U": scenario.right_voltage},
                   t_eval=scenario.sample_times_s, method="RK45", rtol=1e-10, atol=1e-12,
                   breakpoints=[b for b in breaks if 0.0 < b < duration_s])  # fmt: skip
    apart = np.hypot(run.state("chassis.x") - reference.x, run.state("chassis.y") - reference.y)
    assert np.max(apart) < 3e-10
    travelled = np.hypot(reference.x[-1], reference.y[-1])
    assert travelled > 5e-3  # a run that moves: the skid drifts 41 mm, the spin 9.6 mm


def test_the_cone_field_needs_the_soft_rows_on_the_planar_chassis() -> None:
    with pytest.raises(ValueError, match="cone field needs the soft law"):
        GraphStructure("soft", ("rolling_radius", "side_slip"), cone_field=True)
    with pytest.raises(ValueError, match="planar chassis"):
        GraphStructure("soft", SOFT_EFFECTS[:3], cm_offset=True, cone_field=True)


def test_the_cone_graph_is_drawn_without_overlaps() -> None:
    graph = build_robot_graph(CONE)
    drawing = render(graph, positions=robot_layout("soft", SOFT_EFFECTS[:3], cone_field=True))
    assert overlaps_in_figure(drawing.figure) == ([], [])
    shown = {text for text, _ in drawing.boxes}
    assert {"IR:cone1", "IR:cone2"} <= shown
    assert set(graph.bonds) <= shown
