"""The free chassis' attitude rates (``ddxval.reference.attitude_rates``): the predictions'
pieces against hand derivations on motions made up for them, and the options and graph that
carry them (the step on each drive's robot: ``test_ball_casters``, ``test_robot_free``,
``test_robot_wheel_shapes``)."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.analysis import predict
from ddxval.compare.analysis.budget import budget_stages
from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.actuators import Drive
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.robot import GraphStructure, build_robot_graph
from ddxval.reference.simulator import reference_options
from tests.conftest import ramped_turn

ROBOTS = Path(__file__).resolve().parent / "robots"


@cache
def _stage(robot: str = "geared_spheres") -> tuple[predict.ContactModel, ReferenceOptions]:
    """The contact model and options of the robot's ``attitude rates`` stage."""
    stage = dict(budget_stages(ramped_turn(ROBOTS, robot, 0.004, 0.005, budget="report")))
    options = reference_options(stage["attitude rates"])
    return predict.contact_model(stage["attitude rates"].parameters, options), options


def test_on_two_casters_the_acceleration_pitches_the_chassis_nose_up() -> None:
    # free_dcmotors' casters share the acceleration's moment P = h (F1 + F2) + I_spin (dw1/dt
    # + dw2/dt), the ground forces F1 + F2 = M a_x: the chassis pitches nose up by C_p P,
    # through the sink's lag tau_n. At a constant a_x = 0.3 m/s^2 (the wheels at a constant
    # speed): dphi_c = -C_p h M a_x (1 - exp(-t / tau_n)), its rate -C_p h M a_x
    # exp(-t / tau_n) / tau_n; the wheels alone accelerating at 2 rad/s^2 each (the chassis
    # still): -C_p I_spin 4 (1 - exp(-t / tau_n)).
    model, options = _stage("free_dcmotors")
    compliance = options.caster_pitch_compliance_rad_per_N_m
    mass = ramped_turn(ROBOTS, "free_dcmotors", 2.0, 3.0).parameters.mass_kg
    t = np.linspace(0.0, 0.5, 5001)
    decay = np.exp(-t / model.sink_lag_s)
    nu = np.zeros((t.size, 5))
    nu[:, predict.V] = 0.3 * t
    pitch, rate = predict._caster_pitch(model, nu, t)
    steady = -compliance * options.roll_lever_m * mass * 0.3
    assert pitch == pytest.approx(steady * (1.0 - decay), rel=1e-9, abs=1e-18)
    assert rate == pytest.approx(steady * decay / model.sink_lag_s, rel=1e-9)
    spinning = np.zeros((t.size, 5))
    spinning[:, [predict.W1, predict.W2]] = (2.0 * t)[:, None]
    pitch, _ = predict._caster_pitch(model, spinning, t)
    spin = -compliance * options.wheel_spin_inertia_kg_m2 * 4.0
    assert pitch == pytest.approx(spin * (1.0 - decay), rel=1e-9, abs=1e-18)
    assert compliance > 0.0 and options.caster_arm_m == 0.0


def _shift(model: predict.ContactModel, load: np.ndarray) -> np.ndarray:
    slope, curve, cubic = model.roll[:3]  # type: ignore[index]
    return slope * load + curve * load**2 + cubic * load**3


def _motion(model: predict.ContactModel, loads: np.ndarray,
            rates: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # fmt: skip
    """``_attitude_motion`` at the lagged ``loads`` moving at ``rates`` (the loads they follow
    are then q + tau_n q')."""
    lagged = (loads, _shift(model, loads), loads + model.sink_lag_s * rates)
    return predict._attitude_motion(model, lagged)


def test_the_rates_are_the_pitch_and_roll_of_the_sinks_by_hand() -> None:
    # Wheel j's lever is rho + shift(q_j), shift(q) = rho_N q + rho_NN q^2 + rho_NNN q^3, its
    # sink -2 shift(q_j); the caster takes dN_c = -(q_1 + q_2) and sinks by s' dN_c + s''
    # dN_c^2. Roll (right side down) psi = (shift_1 - shift_2) / l; pitch (nose down)
    # dphi = (shift_1 + shift_2 + ds_c) / a_c.
    model, options = _stage()
    slope, curve, cubic = model.roll[:3]  # type: ignore[index]
    half_axle, arm = model.half_axle_m, options.caster_arm_m
    s1, s2 = options.caster_sink_slope_m_per_N, options.caster_sink_curve_m_per_N2
    t = np.linspace(0.0, 1.0, 11)
    a = 3.0  # N/s
    # both wheels loaded alike, q_j = a t: no roll; the pitch's rate
    # (2 shift'(a t) a + (s' + 2 s'' dN_c) (-2 a)) / a_c, dN_c = -2 a t
    up = np.column_stack([a * t, a * t])
    pitch_rate, roll, roll_rate = _motion(model, up, np.full_like(up, a))
    derivative = slope + 2.0 * curve * a * t + 3.0 * cubic * (a * t) ** 2
    hand = (2.0 * derivative * a + (s1 + 2.0 * s2 * -2.0 * a * t) * -2.0 * a) / arm
    assert pitch_rate == pytest.approx(hand, rel=1e-12)
    assert np.all(roll == 0.0) and np.all(roll_rate == 0.0)
    # load moving from the right wheel to the left, q_1 = a t = -q_2: the roll
    # 2 (rho_N a t + rho_NNN (a t)^3) / l and its rate, the pitch's 4 rho_NN a^2 t / a_c
    across = np.column_stack([a * t, -a * t])
    pitch_rate, roll, roll_rate = _motion(model, across, np.column_stack([np.full_like(t, a),
                                                                          np.full_like(t, -a)]))
    assert roll == pytest.approx(2.0 * (slope * a * t + cubic * (a * t) ** 3) / half_axle,
                                 rel=1e-12)  # fmt: skip
    assert roll_rate == pytest.approx(2.0 * (slope * a + 3.0 * cubic * a**3 * t**2) / half_axle,
                                      rel=1e-12)  # fmt: skip
    assert pitch_rate == pytest.approx(4.0 * curve * a * a * t / arm, rel=1e-12, abs=1e-18)
    assert arm != 0.0 and slope != 0.0 and curve != 0.0


def test_the_centre_moving_over_the_axle_takes_its_momentum_from_the_floor() -> None:
    # A constant pitch rate moves the inertial centre ahead at D' = L dphi': the floor gives
    # its mass M that momentum, so the pushes along the chassis sum to -M D' (the graph's
    # centre takes it through the sink's lag tau_n: -M D' (1 - exp(-T / tau_n)) by T), and
    # none across while the chassis does not turn.
    model, _ = _stage()
    height, *_, mass, _ = model.attitude  # type: ignore[misc]
    lag = model.sink_lag_s
    t = np.linspace(0.0, 1.0, 100001)  # 30 sink lags
    still = np.zeros((t.size, 5))
    rate = 2e-4  # rad/s
    along, across = predict._centre_motion(model, still, t, np.full(t.size, rate),
                                           np.zeros(t.size))  # fmt: skip
    impulse = float(np.sum((along[1:] + along[:-1]) * np.diff(t)) / 2.0)
    hand = -mass * height * rate * (1.0 - math.exp(-t[-1] / lag))
    assert impulse == pytest.approx(hand, rel=1e-5)
    assert np.all(across == 0.0)
    # Turning at omega, a constant roll rate moves the centre sideways at E' = -L psi' over
    # the turning frame: once it has caught up (t >> tau_n) the floor turns that velocity,
    # m omega E' forward more (the push -m (D'' - omega E')), and nothing across (E'' = 0).
    turning = still.copy()
    turning[:, predict.OMEGA] = 0.3
    along, across = predict._centre_motion(model, turning, t, np.zeros(t.size),
                                           np.full(t.size, rate))  # fmt: skip
    assert along[-1] == pytest.approx(mass * 0.3 * -height * rate, rel=1e-3)
    assert abs(across[-1]) < 1e-3 * abs(along[-1])


def test_a_rolled_wheels_spin_momentum_turns_the_chassis() -> None:
    # Rolled by psi, the wheels' axles lean, and their spin momentum I_s w has I_s w psi about
    # the vertical: a growing roll (psi = k t) at constant spins w takes the yaw torque
    # -2 I_s w k; a constant roll with the wheels accelerating at alpha, -2 I_s psi alpha.
    model, options = _stage()
    inertia = options.wheel_spin_inertia_kg_m2
    t = np.linspace(0.0, 1.0, 101)
    nu = np.zeros((t.size, 5))
    nu[:, [predict.W1, predict.W2]] = 7.0
    torque = predict._tilted_spin_torque(model, nu, t, 1e-4 * t)
    assert torque == pytest.approx(np.full(t.size, -2.0 * inertia * 7.0 * 1e-4), rel=1e-12)
    nu[:, [predict.W1, predict.W2]] = (5.0 * t)[:, None]
    torque = predict._tilted_spin_torque(model, nu, t, np.full(t.size, 1e-4))
    assert torque == pytest.approx(np.full(t.size, -2.0 * inertia * 1e-4 * 5.0), rel=1e-12)
    assert inertia == 0.0024  # geared_spheres' wheel body, about its axle


def test_a_rolling_chassis_rolls_its_axle_across() -> None:
    # Each contact point lies rho below its wheel's centre, so rolling at psi' slides it across
    # at u + rho psi': the lateral rows' creep, -c (u + rho psi') on each, is nil once the axle
    # moves across at u = -rho psi' (the wheels roll it there).
    model, _ = _stage()
    roll_rate = np.array([1e-4, -3e-4])
    rows = 2 * len(model.point_offsets_m)
    creep = model.creep_N_s_per_m
    assert creep is not None
    u = -model.lever_m * roll_rate
    assert predict._sideways_push(model, roll_rate) + rows * -creep * u == pytest.approx(
        np.zeros(2), abs=1e-18)  # fmt: skip


def test_the_joints_turn_at_the_wheels_rate_less_the_pitch_rate() -> None:
    # The joint's damping B and a velocity servo kv (s - G (w - dphi')) act on the joint's
    # rate w - dphi': the wheel takes (B + G^2 kv) dphi' more than at w; a DC motor's
    # back-EMF k (w - dphi') is its voltage plus k dphi' (k through the gear).
    p = replace(PAPER_PARAMETERS, viscous_friction_Nm_s_per_rad=0.01)
    pitch_rate = np.array([0.0, 2e-4, -1e-4])
    zeros = np.zeros((3, 2))
    servo = predict.DriveLaw(False, 2.0, 20.0**2 * 0.5)  # G = 20, kv = 0.5
    torque, emf = predict._joint_rates(p, servo, zeros, pitch_rate)
    assert torque == pytest.approx(np.column_stack([pitch_rate, pitch_rate]) * (0.01 + 200.0))
    assert np.all(emf == 0.0)
    torque, emf = predict._joint_rates(p, predict.DC_MOTOR, zeros, pitch_rate)
    k = p.motor_constant_Nm_per_A
    assert emf == pytest.approx(np.column_stack([pitch_rate, pitch_rate]) * k)
    assert torque == pytest.approx(np.column_stack([pitch_rate, pitch_rate]) * 0.01)


def test_the_rates_and_the_casters_pitch_need_the_attitude() -> None:
    with pytest.raises(ParameterError) as caught:
        ReferenceOptions(contact_law="soft", attitude_rates=True)
    assert caught.value.field == "attitude_rates"
    with pytest.raises(ValueError, match="attitude"):
        GraphStructure("soft", attitude_rates=True)
    with pytest.raises(ValueError, match="attitude"):
        GraphStructure("soft", caster_pitch=True)
    with pytest.raises(ParameterError) as caught:  # no attitude
        ReferenceOptions(contact_law="soft", caster_pitch_compliance_rad_per_N_m=1e-4)
    assert caught.value.field == "caster_pitch_compliance_rad_per_N_m"
    _, options = _stage()  # geared_spheres: the attitude pitched on its one caster's arm
    with pytest.raises(ParameterError) as caught:
        replace(options, caster_pitch_compliance_rad_per_N_m=1e-4)
    assert caught.value.field == "caster_pitch_compliance_rad_per_N_m"


@pytest.mark.parametrize(("kind", "response"), [("dcmotor", "Se_emf"), ("velocity", "Sf_set"),
                                                ("motor", None)])  # fmt: skip
def test_each_drive_feels_its_joints_rate(kind: str, response: str | None) -> None:
    # the joint's damping on every drive, and the actuator's own response where it feels the
    # joint's speed; every lateral row's push as the chassis rolls
    _, options = _stage()
    structure = replace(GraphStructure.of(options), drive=Drive(kind))  # type: ignore[arg-type]
    graph = build_robot_graph(structure)
    for side in ("1", "2"):
        assert f"Se_joint{side}" in graph.elements
        assert f"S_roll{side}" in graph.elements
        assert response is None or f"{response}{side}" in graph.elements
    others = tuple({"Se_emf", "Sf_set"} - {response})
    assert not any(name.startswith(others) for name in graph.elements)
