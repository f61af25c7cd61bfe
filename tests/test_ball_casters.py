"""A ball caster and the free chassis' attitude, against hand derivations and MuJoCo's own model:
the rolling ball's mass in the chassis' inertia, where MuJoCo puts its contact point, its
contact's creep in a turn, the chassis' pitch and roll moving its centre of mass, a torque-driven
robot starting at rest, the push of a ball rolling on a growing radius, and the budget of
geared_spheres with these steps.

geared_spheres.xml: chassis 9 kg, its centre of mass (0.05, 0, 0.05) m; sphere wheels r = 0.0975
m, 0.5 kg, at y = +-0.165 m behind 20:1 torque motors; one ball caster, a 0.03 m sphere of 0.1 kg
(inertia 2/5 m r^2 = 3.6e-5 kg m^2) on a ball joint centred at (0.19, 0, -0.0675) m; Newton,
elliptic cone, 1 ms.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ddxval.compare.analysis import predict
from ddxval.compare.analysis.budget import budget_stages
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import registered
from ddxval.errors import ParameterError
from ddxval.mjcf.importer import import_mjcf
from ddxval.mjcf.robot_support import (
    attitude,
    ball_casters,
    ball_rolling_radius_m,
    caster_normal_factor,
    robot_rest,
)
from ddxval.mjcf.simulate import prepare_robot
from ddxval.mjcf.user_model import robot_options
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.casters import chassis_inertia, inertial_parameters
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import reference_options
from ddxval.robot_file import Caster
from tests.conftest import closed_budget, heading_frame, ramped_turn

ROBOTS = Path(__file__).resolve().parent / "robots"
FILE = ROBOTS / "geared_spheres.xml"
BALL_INERTIA = 0.4 * 0.1 * 0.03**2
"""I_b of the ball, 2/5 m r^2."""


def _turn(budget: str = "report", duration_s: float = 10.0) -> object:
    """geared_spheres' 10 s turn, its torques ramped over 2 s."""
    return ramped_turn(ROBOTS, "geared_spheres", 0.004, 0.005, duration_s, budget)


def test_the_chassis_inertia_composes_a_rolling_mass_by_hand() -> None:
    # m = 10 kg at d = 0.05 m, Iz = 0.3 kg m^2, balls of 0.04 kg at 0.19 m and 0.01 kg at -0.1 m:
    # M = 10.05 kg, d_i = (0.5 + 0.0076 - 0.001) / 10.05 = 0.0503980 m, and about it
    # Iz + 10 (0.05 - d_i)^2 + 0.04 (0.19 - d_i)^2 + 0.01 (-0.1 - d_i)^2
    options = ReferenceOptions(contact_law="coulomb", wheel_load_N=30.0,
                               wheel_inverse_inertia_1_kg=0.2, cm_ahead_of_axle_m=0.05,
                               caster_rolling_masses_kg=(0.04, 0.01),
                               caster_centres_ahead_m=(0.19, -0.1))  # fmt: skip
    p = PAPER_PARAMETERS.replace(mass_kg=10.0, yaw_inertia_kg_m2=0.3)
    inertia = chassis_inertia(p, options)
    ahead = 0.5066 / 10.05
    assert inertia.mass_kg == pytest.approx(10.05, rel=1e-14)
    assert inertia.ahead_of_axle_m == pytest.approx(ahead, rel=1e-13)
    iz = 0.3 + 10 * (0.05 - ahead) ** 2 + 0.04 * (0.19 - ahead) ** 2 + 0.01 * (-0.1 - ahead) ** 2
    assert inertia.yaw_inertia_kg_m2 == pytest.approx(iz, rel=1e-13)
    # the robot's own Iz given in the options (a pitched chassis'), 0.29 in place of the
    # parameters' 0.3, composes the same way; without balls it is the chassis' Iz as given
    pitched = chassis_inertia(p, replace(options, yaw_inertia_kg_m2=0.29))
    assert pitched.yaw_inertia_kg_m2 == pytest.approx(iz - 0.01, rel=1e-13)
    alone = replace(options, yaw_inertia_kg_m2=0.29, caster_rolling_masses_kg=(),
                    caster_centres_ahead_m=())  # fmt: skip
    assert inertial_parameters(p, alone).yaw_inertia_kg_m2 == 0.29
    assert inertial_parameters(p, replace(alone, yaw_inertia_kg_m2=0.0)) is p


@given(mass=st.floats(0.5, 50.0), yaw=st.floats(0.01, 5.0), ahead=st.floats(-0.2, 0.2),
       balls=st.lists(st.tuples(st.floats(1e-4, 0.5), st.floats(-0.5, 0.5)), max_size=3))
def test_the_composed_chassis_keeps_its_inertia_about_the_axle(
        mass: float, yaw: float, ahead: float, balls: list[tuple[float, float]]) -> None:
    # parallel axes: Iz_i + M d_i^2 = Iz + m d^2 + sum m_k x_k^2 (the inertia about the axle
    # midpoint is the sum of its parts'), and M d_i = m d + sum m_k x_k (the moments)
    options = ReferenceOptions(contact_law="coulomb", wheel_load_N=30.0,
                               wheel_inverse_inertia_1_kg=0.2, cm_ahead_of_axle_m=ahead,
                               caster_rolling_masses_kg=tuple(m for m, _ in balls),
                               caster_centres_ahead_m=tuple(x for _, x in balls))  # fmt: skip
    inertia = chassis_inertia(PAPER_PARAMETERS.replace(mass_kg=mass, yaw_inertia_kg_m2=yaw),
                              options)  # fmt: skip
    about_axle = yaw + mass * ahead**2 + sum(m * x * x for m, x in balls)
    total = inertia.mass_kg
    assert inertia.yaw_inertia_kg_m2 + total * inertia.ahead_of_axle_m**2 == pytest.approx(
        about_axle, rel=1e-9, abs=1e-12)  # fmt: skip
    assert total * inertia.ahead_of_axle_m == pytest.approx(
        mass * ahead + sum(m * x for m, x in balls), rel=1e-9, abs=1e-12)  # fmt: skip


def test_a_rolling_ball_is_its_rolling_mass_in_mujocos_mass_matrix() -> None:
    # The kinetic energy of MuJoCo's robot (its mass matrix M, the model's own) for two motions
    # with the ball rolling and the wheels' joints held: turning about the vertical through the
    # axle midpoint at 1 rad/s (the ball's centre, x_b = 0.19 m ahead, moves sideways at x_b and
    # rolls at omega_b = -x_b / r_b about the chassis' x, its spin about the vertical unchanged:
    # its joint turns at -1 about z) and driving forward at 1 m/s (omega_b = 1 / r_b about y).
    # qv' M qv is the reference's inertia for each: Iz_i + M d_i^2 about the axle and M, with
    # the ball's own inertia out of Iz and its rolling mass I_b / r_b^2 at its centre in.
    model = mujoco.MjModel.from_xml_path(str(FILE))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass_matrix = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, mass_matrix)
    ball = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "front_ball")]
    r_b, x_b = 0.03, 0.19
    turning, forward = np.zeros(model.nv), np.zeros(model.nv)
    turning[5] = 1.0
    turning[ball:ball + 3] = (-x_b / r_b, 0.0, -1.0)
    forward[0] = 1.0
    forward[ball:ball + 3] = (0.0, 1.0 / r_b, 0.0)
    scenario = _turn()
    inertia = chassis_inertia(scenario.parameters, reference_options(scenario))
    assert inertia.mass_kg == pytest.approx(10.1 + BALL_INERTIA / r_b**2, rel=1e-12)
    assert forward @ mass_matrix @ forward == pytest.approx(inertia.mass_kg, rel=1e-12)
    about_axle = inertia.yaw_inertia_kg_m2 + inertia.mass_kg * inertia.ahead_of_axle_m**2
    assert turning @ mass_matrix @ turning == pytest.approx(about_axle, rel=1e-12)


def test_mujocos_ball_rolls_on_its_contact_point_half_way_into_its_sink() -> None:
    # Settled, MuJoCo's ball-floor contact sits -dist / 2 below the floor's surface: its
    # distance from the ball's centre is r_b - s_b / 2 (s_b = -dist), so the ball rolls on that
    # radius and its rolling mass is I_b / (r_b - s_b / 2)^2; the rest balance's sink of the
    # ball is MuJoCo's to 1e-3
    model = mujoco.MjModel.from_xml_path(str(FILE))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=1000)
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "front_ball")
    (contact,) = [c for c in data.contact[:data.ncon] if geom in (c.geom1, c.geom2)]
    sink = -contact.dist
    centre = data.geom_xpos[geom]
    assert np.linalg.norm(contact.pos - centre) == pytest.approx(0.03 - sink / 2, rel=1e-9)
    robot = import_mjcf(FILE).robot
    constraint = robot_options(robot, {}).soft_constraint
    assert robot_rest(robot, constraint).caster_sinks_m[0] == pytest.approx(sink, rel=1e-3)
    (mass,), (ahead,) = ball_casters(robot, constraint)
    rest_sink = robot_rest(robot, constraint).caster_sinks_m[0]
    assert mass == pytest.approx(BALL_INERTIA / (0.03 - rest_sink / 2) ** 2, rel=1e-12)
    assert ahead == pytest.approx(0.19, abs=1e-4)  # pitched at rest by half a milliradian
    # the step that lets it follow its load starts from that radius; a support caster or two
    # casters have none
    assert ball_rolling_radius_m(robot, constraint) == pytest.approx(0.03 - sink / 2, rel=1e-6)
    for other in ("free_one_skid", "free_dcmotors"):
        other_robot = import_mjcf(ROBOTS / f"{other}.xml").robot
        assert ball_rolling_radius_m(other_robot,
                                     robot_options(other_robot, {}).soft_constraint) == 0.0


def _ball_contact(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
    """(normal force, N; distance from the ball's centre to its contact point, m)."""
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "front_ball")
    (index,) = [k for k in range(data.ncon) if geom in (data.contact[k].geom1,
                                                         data.contact[k].geom2)]  # fmt: skip
    force = np.zeros(6)
    mujoco.mj_contactForce(model, data, index, force)
    return float(force[0]), float(np.linalg.norm(data.contact[index].pos - data.geom_xpos[geom]))


def test_an_unloaded_ball_rolls_on_a_larger_radius() -> None:
    # Accelerating, the pitch load transfer takes load off the ball ahead (dN < 0), its sink
    # shrinks by s' dN + s'' dN^2 (the attitude's caster coefficients: the rest force law's
    # inverse, its slope and half curvature at the rest sink) and its contact point, half-way
    # into the sink, moves out by half that: its rolling mass I_b / rho^2 falls. MuJoCo after
    # 1 s of its held commands: rho - rho_0 = -(s' dN + s'' dN^2) / 2 within 1% of the change,
    # the rolling mass 1e-4 lighter or more (what the ball load step follows).
    robot = import_mjcf(FILE).robot
    geometry = attitude(robot, robot_options(robot, {}).soft_constraint)
    start = _ball_contact(*_run_twin(0.0, 0.0, 0.0))
    load, rho = _ball_contact(*_run_twin(0.004, 0.005, 1.0))
    change = load - start[0]
    sink = (geometry.caster_sink_slope_m_per_N * change
            + geometry.caster_sink_curve_m_per_N2 * change**2)  # fmt: skip
    assert change < -0.5  # the ball unloads by half a newton or more
    assert rho - start[1] == pytest.approx(-0.5 * sink, rel=0.01)
    assert (start[1] / rho) ** 2 - 1.0 < -1e-4


def _run_twin(left: float, right: float, seconds: float) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """geared_spheres' twin from its settled start, its motors' commands held."""
    scenario = _turn()
    model, state, _ = prepare_robot(scenario.robot, scenario.options["mujoco"])
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data.ctrl[:] = (left, right)
    mujoco.mj_step(model, data, nstep=round(seconds / model.opt.timestep))
    mujoco.mj_forward(model, data)
    return model, data


def test_a_turning_ball_caster_creeps_at_omega_v_over_b() -> None:
    # Turning at omega, the ball's friction rows hold J qacc = -B s (R f is 1e-4 of it here),
    # without J-dot v = kappa = -omega z x v_O (v_O the chassis joint's origin, the axle
    # midpoint): the slip s of the ball's contact point follows ds/dt = -B s + kappa, so it
    # stands at kappa / B = omega (u, -v) / B in chassis axes, to 1 / B (the turn's rates are
    # below 1 / s, B = 2 / (0.95 0.02 s) = 105 / s). MuJoCo's own contact point velocity, the
    # ball's at its contact: its sideways slip -omega v / B, within 3%.
    model, data = _run_twin(0.004, 0.005, 4.0)
    frame, chassis = heading_frame(model, data, "chassis")
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "front")
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "front_ball")
    (contact,) = [c for c in data.contact[:data.ncon] if geom in (c.geom1, c.geom2)]
    velocity = np.zeros(6)  # (angular, linear) at the ball's centre, world axes
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, ball, velocity, 0)
    slip = velocity[3:] + np.cross(velocity[:3], contact.pos - data.xpos[ball])
    axle = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, chassis, axle, 0)
    v, u = (frame @ axle[3:])[:2]
    omega = axle[2]
    damping = robot_options(import_mjcf(FILE).robot, {}).soft_constraint.damping_1_s
    assert damping == pytest.approx(2.0 / (0.95 * 0.02), rel=1e-12)
    along, across = (frame @ slip)[:2]
    assert omega > 0.05 and v > 0.1  # a turn under way
    assert across == pytest.approx(-omega * v / damping, rel=0.01)
    assert along == pytest.approx(omega * u / damping, abs=0.02 * abs(across))  # u: tiny


def test_the_chassis_attitude_moves_the_centre_of_mass_as_mujocos_does() -> None:
    # Turning and accelerating, MuJoCo's wheels sink by s_1, s_2 and its caster by s_c: the
    # chassis rolls by psi = (s_2 - s_1) / (2 l) (right side down) and pitches by
    # dphi = (ds_c - mean ds_j) / a_c against its rest (``ddxval.reference.attitude``). Its
    # whole centre of mass (subtree_com) then stands -h psi beside and h dphi ahead of where it
    # rested over the axle, h = z cos(phi) - x sin(phi) its height above the axle: within 0.5%
    # (5e-4 and 1e-5 here).
    # The reference's inertial centre takes the ball's rolling mass m_r = 0.04 kg at the ball's
    # centre too: L = (10.1 z + m_r z_b) / (10.1 + m_r), (x likewise), pitched the same.
    robot = import_mjcf(FILE).robot
    constraint = robot_options(robot, {}).soft_constraint
    geometry = attitude(robot, constraint)
    rest = robot_rest(robot, constraint)
    phi = rest.pitch_rad
    x, _, z = robot.centre_of_mass_m  # (9 x 0.05 + 0.1 x 0.19, 0, 9 x 0.05 - 0.1 x 0.0675) / 10.1
    assert (x, z) == pytest.approx(((0.45 + 0.019) / 10.1, (0.45 - 0.00675) / 10.1), rel=1e-12)
    (rolling,), _ = ball_casters(robot, constraint)
    x_i, z_i = ((10.1 * x + rolling * 0.19) / (10.1 + rolling),
                (10.1 * z - rolling * 0.0675) / (10.1 + rolling))  # fmt: skip
    hand = z_i * math.cos(phi) - x_i * math.sin(phi)
    assert geometry.cm_height_m == pytest.approx(hand, rel=1e-4)  # (the ball pitched at rest)
    height = z * math.cos(phi) - x * math.sin(phi)
    model, data = _run_twin(0.004, 0.005, 3.0)
    frame, chassis = heading_frame(model, data, "chassis")
    sinks = {}
    for contact in data.contact[:data.ncon]:
        names = {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
                 for g in (contact.geom1, contact.geom2)}  # fmt: skip
        sinks[(names - {"floor"}).pop()] = -contact.dist
    psi = (sinks["right_tyre"] - sinks["left_tyre"]) / (2 * robot.half_track_m)
    wheel = 0.5 * (sinks["left_tyre"] + sinks["right_tyre"]) - rest.wheel_sink_m
    pitch = (sinks["front_ball"] - rest.caster_sinks_m[0] - wheel) / geometry.caster_arm_m
    centre = frame @ (data.subtree_com[chassis] - data.xpos[chassis])
    ahead_at_rest = x * math.cos(phi) + z * math.sin(phi)
    assert abs(psi) > 1e-6 and abs(pitch) > 1e-5  # rolled and pitched
    assert centre[1] == pytest.approx(-height * psi, rel=0.005)
    assert centre[0] - ahead_at_rest == pytest.approx(height * pitch, rel=0.005)


def test_a_robot_whose_wheels_nothing_holds_starts_at_rest() -> None:
    # Torque motors at zero command do not hold the wheels: settling, the chassis pitches and
    # sets the robot rolling, a mode its joints' damping stops only over M r^2 / B = 10 s. The
    # twin starts from the settled pose at rest: with zero commands nothing moves (the
    # chassis' joint origin by under a nanometre in 2 s; rolling on, it moved 11 um/s).
    model, data = _run_twin(0.0, 0.0, 0.0)
    start = data.qpos[:3].copy()
    mujoco.mj_step(model, data, nstep=2000)
    assert np.linalg.norm(data.qpos[:3] - start) < 1e-9


def test_a_ball_casters_budget_explains_its_ball_and_attitude() -> None:
    # geared_spheres' 10 s turn: its ball steps (the rolling mass on MuJoCo's rolling radius,
    # the contact's creep, the rolling mass following the ball's load), the chassis' attitude
    # and its rates are each predicted in closed form within 5%, and the budget explains the
    # 2.9 mm divergence to its 1 um tolerance (the attitude's rates move the reference by
    # 3.6 um, which without them is left open)
    scenario = _turn()
    names = ("ball rolling radius", "ball creep", "chassis attitude", "ball load",
             "attitude rates")  # fmt: skip
    assert tuple(name for name, _ in budget_stages(scenario))[-5:] == names
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None
    steps = {step.name: step for step in budget.steps}
    for name in names:
        assert steps[name].modelled_m > 1e-6
        assert steps[name].prediction_error <= 0.05, name
    assert np.hypot(*budget.divergence_m) > 1e-3
    assert steps["attitude rates"].modelled_m > 2.0 * budget.tolerance_m
    assert budget.residual_m <= budget.tolerance_m
    # its torque motors do not hold the wheels while it settles: no closed form of its start
    assert steps["settled start"].predicted_shift_m is None
    assert "torque motors" in (steps["settled start"].unpredicted_because or "")
    # (its shift is the twin's own start, which leaves nothing in the residual: the budget
    # closes without its prediction)
    assert budget.closed and budget.largest_open_cause == ""


@pytest.mark.parametrize(("changes", "field"), [
    ({"caster_rolling_masses_kg": (0.04,), "caster_centres_ahead_m": (0.19,)},
     "caster_rolling_masses_kg"),  # no wheel support: the load would be the inertial mass'
    ({"wheel_load_N": 30.0, "wheel_inverse_inertia_1_kg": 0.2,
      "caster_rolling_masses_kg": (0.04,), "caster_centres_ahead_m": ()},
     "caster_centres_ahead_m"),
    ({"wheel_load_N": 30.0, "wheel_inverse_inertia_1_kg": 0.2,
      "caster_rolling_masses_kg": (-0.04,), "caster_centres_ahead_m": (0.19,)},
     "caster_rolling_masses_kg"),
    ({"contact_law": "soft", "ball_creep": True}, "ball_creep"),  # no balls
    ({"contact_law": "soft", "attitude": True}, "attitude"),  # no sink lag
    ({"cm_height_m": 0.04}, "cm_height_m"),  # without the attitude
    ({"ball_rolling_radius_m": -0.03}, "ball_rolling_radius_m"),
    ({"ball_rolling_radius_m": 0.03}, "ball_rolling_radius_m"),  # no creeping ball, no arm
    ({"yaw_inertia_kg_m2": -0.2}, "yaw_inertia_kg_m2"),
    ({"yaw_inertia_kg_m2": float("inf")}, "yaw_inertia_kg_m2"),
])  # fmt: skip
def test_the_ball_and_attitude_options_are_checked(changes: dict[str, object], field: str) -> None:
    with pytest.raises(ParameterError) as caught:
        ReferenceOptions(**changes)  # type: ignore[arg-type]
    assert caught.value.field == field


def _spheres_on_the_pyramid(tmp_path: Path) -> Path:
    """velocity_cylinders (MuJoCo's default pyramidal cone) on sphere wheels of its radius,
    every geom's friction 0.7 (a default class): ``velocity_spheres.xml`` in ``tmp_path``."""
    text = (ROBOTS / "velocity_cylinders.xml").read_text()
    for old, new in (('type="cylinder" size="0.033 0.009"', 'type="sphere" size="0.033"'),
                     ("<worldbody>", '<default><geom friction="0.7 0.005 0.0001"/></default>'
                                     "<worldbody>")):  # fmt: skip
        assert old in text
        text = text.replace(old, new)
    (tmp_path / "velocity_spheres.xml").write_text(text)
    return tmp_path / "velocity_spheres.xml"


def test_a_ball_caster_sinks_on_the_pyramid_by_its_own_friction(tmp_path: Path) -> None:
    # On the pyramidal cone the ball's normal force is its contact's four edges' (J_n +- mu
    # J_t), each of regulariser R_e = 2 mu^2 (1 + mu^2) (1 - d)/d A at impratio 1: its normal
    # regulariser R_e / 4 = 0.49 x 1.49 / 2 = 0.365 (1 - d)/d A at mu = 0.7, so at rest it
    # pushes G(s) / (0.365 A) and sinks less than on the elliptic cone's (1 - d)/d A. At
    # mu = 1 the factor is 2 x 2 / 4 = 1 exactly: the ball with friction 1 sinks as on the
    # elliptic cone. MuJoCo's settled sinks agree within 2e-4 (1.5e-4 here).
    path = _spheres_on_the_pyramid(tmp_path)
    robot = import_mjcf(path).robot
    (ball,) = robot.casters
    assert ball.friction_coefficient == pytest.approx(0.7)
    constraint = robot_options(robot, {}).soft_constraint
    assert constraint.cone == "pyramidal"
    rest = robot_rest(robot, constraint)
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=5000)
    sinks = {model.geom(c.geom2).name: -c.dist for c in data.contact[:data.ncon]}
    assert sinks["caster"] == pytest.approx(rest.caster_sinks_m[0], rel=2e-4)
    assert sinks["wl"] == pytest.approx(rest.wheel_sink_m, rel=2e-4)
    assert caster_normal_factor(ball, constraint) == pytest.approx(0.49 * 1.49 / 2, rel=1e-12)
    unit = replace(ball, friction_coefficient=1.0)
    assert caster_normal_factor(unit, constraint) == pytest.approx(1.0, rel=1e-12)
    # at the elliptic cone's factor the ball would sink 2.7 times as deep as MuJoCo's does
    as_elliptic = robot_rest(replace(robot, casters=(unit,)), constraint).caster_sinks_m[0]
    assert as_elliptic > 2.0 * sinks["caster"]


def test_a_robot_on_ball_casters_and_the_pyramid_closes(tmp_path: Path) -> None:
    # velocity_spheres at MuJoCo's defaults (pyramidal cone, Euler at 2 ms): its free steps
    # and its ball's take the pyramid's coefficients (the ball's rest on its own edges'
    # normal), and its turn closes (over 4 s here; the 10 s turn's 4.05 mm to 0.088 um)
    path = _spheres_on_the_pyramid(tmp_path)
    budget = closed_budget(ramped_turn(tmp_path, path.stem, 3.0, 4.0, duration_s=4.0))
    assert np.hypot(*budget.divergence_m) > 1e-3
    assert "ball rolling radius" in [step.name for step in budget.steps]


@pytest.mark.parametrize(("kind", "mu"), [("support", 0.5), ("ball", 0.0), ("ball", -1.0)])
def test_a_casters_friction_is_checked(kind: str, mu: float) -> None:
    # a support caster is a frictionless contact; a ball rolls on its friction
    with pytest.raises(ParameterError) as caught:
        Caster(kind, (0.1, 0.0, -0.02), 0.01, friction_coefficient=mu)  # type: ignore[arg-type]
    assert caught.value.field == "friction_coefficient"


def test_a_ball_rolling_on_a_growing_radius_pushes_the_chassis_forward() -> None:
    # A ball rolling without sliding, its centre at speed v, on the radius rho spins at v / rho;
    # only the floor's force f at its contact point, rho below its centre, turns it (a forward
    # f spins a forward-rolling ball down): I_b d(v / rho)/dt = -rho f. At a constant v with
    # rho growing, f = I_b v (drho/dt) / rho^3 forward, pushed on through the ball's joint to
    # the chassis. The ball load step's prediction on a run at v = 0.5 m/s held, no turn,
    # the wheels' lagged loads each rising at 2 N/s (the caster's falling at 4 N/s: its sink
    # shrinks by s' dN + s'' dN^2, the rolling radius rho_0 - (s' dN + s'' dN^2) / 2 grows):
    # its push on the chassis (its rows' forces, both wheels') is that f, within 1e-6.
    stage = dict(budget_stages(_turn()))["ball load"]
    model = predict.contact_model(stage.parameters, reference_options(stage))
    assert model.ball_load is not None
    rolling_mass, _, radius, slope, curve = model.ball_load
    t = np.linspace(0.0, 1.0, 1001)
    nu = np.zeros((t.size, 5))
    nu[:, predict.V] = 0.5
    loads = np.column_stack([2.0 * t, 2.0 * t])
    zeros = np.zeros((t.size, 2))
    force, _, _ = predict._with_ball_load(model, nu, t, loads, (zeros, zeros, np.zeros(t.size)))
    load = -4.0 * t
    rho = radius - 0.5 * (slope * load + curve * load**2)
    rho_rate = -0.5 * (slope + 2.0 * curve * load) * -4.0  # d(dN)/dt = -4 N/s
    ball_inertia = rolling_mass * radius**2  # m_r = I_b / rho_0^2
    hand = ball_inertia * 0.5 * rho_rate / rho**3
    assert np.all(rho_rate > 0.0)  # the unloading ball's radius grows
    assert force.sum(axis=1)[1:-1] == pytest.approx(hand[1:-1], rel=1e-6)
