"""A user's robot at rest in its twin and its error budget: each contact's weight A against
MuJoCo's own body_invweight0, each wheel's load against the hand balance and MuJoCo's settled
contacts, a planar DC-motor robot's budget closing, and what no step models yet named."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from ddxval.compare.analysis.budget import unexplained_settings
from ddxval.compare.inputs.scenario_file import scenario_from_table
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import registered
from ddxval.errors import ParameterError
from ddxval.mjcf.importer import import_mjcf
from ddxval.mjcf.robot_support import inverse_weights, robot_rest
from ddxval.mjcf.user_model import robot_options
from tests.conftest import closed_budget, ramped_turn

ROBOTS = Path(__file__).resolve().parent / "robots"
NAMES = ("free_dcmotors", "geared_spheres", "planar_dcmotors", "velocity_cylinders")


@pytest.mark.parametrize("name", NAMES)
def test_each_contacts_weight_is_mujocos_body_invweight0(name: str) -> None:
    # A = mean diagonal of J M^-1 J^T for the translation of the body's centre of mass, M
    # assembled from the robot file's numbers alone; MuJoCo computes it from its own model
    # (planar_dcmotors' too, but for its planar chain's three bodies of 1e-9 kg, which the
    # robot file leaves out: 1e-9 of the robot's 3 kg)
    imported = import_mjcf(ROBOTS / f"{name}.xml")
    wheel, chassis, casters = inverse_weights(imported.robot)
    model = mujoco.MjModel.from_xml_path(str(ROBOTS / f"{name}.xml"))
    rel = 1e-8 if name == "planar_dcmotors" else 1e-12
    for geom in imported.parts.wheel_geoms:
        assert wheel == pytest.approx(model.body_invweight0[model.geom_bodyid[geom], 0],
                                      rel=rel)  # fmt: skip
    if name != "planar_dcmotors":  # its chassis is two welded bodies: MuJoCo weighs each
        assert chassis == pytest.approx(model.body_invweight0[imported.parts.chassis_body, 0],
                                        rel=rel)  # at its own centre of mass  # fmt: skip
    balls = [b for b in range(model.nbody) if model.body_jntnum[b] == 1
             and model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_BALL]  # fmt: skip
    own = tuple(a for a, c in zip(casters, imported.robot.casters, strict=True) if c.kind == "ball")
    assert own == pytest.approx(tuple(model.body_invweight0[b, 0] for b in balls), rel=1e-12)


@pytest.mark.parametrize("name", ("geared_spheres", "velocity_cylinders"))
def test_a_free_chassis_on_one_caster_rests_by_the_moments_about_its_axle(name: str) -> None:
    robot = import_mjcf(ROBOTS / f"{name}.xml").robot
    rest = robot_rest(robot, robot_options(robot, {}).soft_constraint)
    # One caster, the wheels on the axle: the moments about the axle give the caster
    # m g x_cm / x_k and each wheel m g (1 - x_cm / x_k) / 2, the caster's contact point at
    # x_k (below its centre) and the centre of mass at x_cm; the chassis' rest pitch moves
    # both by its cosine and the heights' sine, a milliradian here (1e-3 of the arms).
    (caster,) = robot.casters
    weight = robot.mass_kg * robot.gravity_m_s2
    share = robot.centre_of_mass_m[0] / caster.position_m[0]
    assert abs(rest.pitch_rad) < 5e-3
    assert rest.wheel_load_N == pytest.approx(weight * (1.0 - share) / 2.0, rel=2e-3)
    assert rest.caster_loads_N[0] == pytest.approx(weight * share, rel=1e-2)
    assert 2.0 * rest.wheel_load_N + rest.caster_loads_N[0] == pytest.approx(weight, rel=1e-12)
    # MuJoCo settled for 2 s (its state at rest to 1e-5 of its loads: the rows' J v, MuJoCo's
    # contact points for a pitched chassis) carries the same loads
    model = mujoco.MjModel.from_xml_path(str(ROBOTS / f"{name}.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=round(2.0 / model.opt.timestep))
    wheels = set(import_mjcf(ROBOTS / f"{name}.xml").parts.wheel_geoms)
    force, load = np.zeros(6), 0.0
    for index in range(data.ncon):
        contact = data.contact[index]
        if {contact.geom1, contact.geom2} & wheels:
            mujoco.mj_contactForce(model, data, index, force)
            load += force[0]
    assert load / 2.0 == pytest.approx(rest.wheel_load_N, rel=1e-4)


def test_a_planar_chassis_carries_half_the_weight_on_each_wheel() -> None:
    robot = import_mjcf(ROBOTS / "planar_dcmotors.xml").robot
    rest = robot_rest(robot, robot_options(robot, {}).soft_constraint)
    assert rest.wheel_load_N == pytest.approx(robot.mass_kg * robot.gravity_m_s2 / 2.0)
    assert rest.pitch_rad == 0.0


def _scenario(robot: str, budget: str = "check", **changes: object) -> dict[str, object]:
    return {"name": "budget", "duration_s": 4.0, "robot": f"{robot}.xml", "budget": budget,
            "left_command": {"type": "ramp", "start": 0.0, "end": 6.0, "start_s": 0.0,
                             "end_s": 2.0},
            "right_command": {"type": "ramp", "start": 0.0, "end": -4.0, "start_s": 0.0,
                              "end_s": 2.0},
            "reference": {"contact_law": "coulomb"}, **changes}  # fmt: skip


def test_a_planar_dc_motor_robots_budget_closes() -> None:
    # planar_dcmotors turning (its voltages ramped over 2 s, so that its wheels stay inside
    # the friction cone): its reference starts with the robot's geometry (its centre of mass
    # 10 mm ahead of the axle, its wheels' contact weight A of that chassis), and the planar
    # steps explain what is left, derived from the file's own solref 0.01 and RK4 at 0.5 ms
    # (and its Newton capped at 50 iterations, so that the solver's stopping is a step).
    scenario = scenario_from_table("test", _scenario("planar_dcmotors"), ROBOTS)
    assert unexplained_settings(scenario) == ()
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None and budget.closed, budget.largest_open_cause
    names = [step.name for step in budget.steps]
    assert names == ["reference solver", "linear creep", "rolling radius", "side-slip",
                     "contact inertia", "MuJoCo solver stopping", "MuJoCo dt -> 0"]  # fmt: skip
    assert all(step.prediction_holds for step in budget.steps)
    assert np.hypot(*budget.divergence_m) > 1e-3 > 1e3 * budget.residual_m


def _rotational_rows(folder: Path) -> Path:
    """planar_dcmotors with condim 4 on its wheels (their default class): each wheel
    contact's torsional row, which no step models on a robot, in ``folder``."""
    text = (ROBOTS / "planar_dcmotors.xml").read_text()
    assert text.count('condim="3"') == 1
    text = text.replace('condim="3"', 'condim="4"')
    (folder / "torsional.xml").write_text(text)
    return folder


def test_a_check_is_refused_naming_what_no_step_models_on_the_robot(tmp_path: Path) -> None:
    folder = _rotational_rows(tmp_path)
    with pytest.raises(ParameterError) as caught:
        scenario_from_table("my.toml", _scenario("torsional"), folder)
    assert caught.value.field == "budget"
    assert "mujoco.condim = 4" in str(caught.value)
    report = scenario_from_table("my.toml", _scenario("torsional", budget="report"), folder)
    assert unexplained_settings(report) == ("mujoco.condim = 4",)


def test_a_report_budget_runs_on_a_robot_whose_settings_no_step_models(tmp_path: Path) -> None:
    # condim 4 on a robot: its budget takes the steps it has and names the setting it leaves
    # out (the torsional rows' steps are derived for the paper's planar twin)
    table = _scenario("torsional", budget="report", duration_s=2.0)
    scenario = scenario_from_table("my.toml", table, _rotational_rows(tmp_path))
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None
    names = [step.name for step in budget.steps]
    assert "torsional friction" not in names and "contact inertia" in names
    assert "mujoco.condim = 4" in budget.unexplained


def test_a_robots_skid_names_the_cone_it_leaves_out() -> None:
    # 6 V at once: the stalled geared motor's torque k G U / R = 1.25 N m pushes 31 N at the
    # wheel's 40 mm, three times its mu N = 10.3 N: the wheels skid at the start, where the
    # cone law (the paper's chassis) cannot follow this one.
    table = _scenario("planar_dcmotors", budget="report", duration_s=0.5,
                      left_voltage={"type": "constant", "voltage_V": 6.0},
                      right_voltage={"type": "constant", "voltage_V": -4.0})
    del table["left_command"], table["right_command"]
    scenario = scenario_from_table("test", table, ROBOTS)
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None
    assert any("the friction cone on robot" in line for line in budget.unexplained)
    assert "friction cone" not in [step.name for step in budget.steps]


def test_a_torque_driven_robots_skid_names_the_cone_it_leaves_out() -> None:
    # planar_torque (its centre of mass on the axle) at its torque limit, 0.5 N m through the
    # gear on its left wheel: pushing up to 0.5 / 0.05 = 10 N with the turn's lateral force
    # beside it, the wheel's friction reaches the cone (mu N = 0.8 x 2.8 x 9.81 / 2 = 11 N),
    # and the cone law drives DC motors alone: the budget leaves the cone's steps out and names
    # them (the cone law used to be run, and stop the suite)
    scenario = ramped_turn(ROBOTS, "planar_torque", 0.05, 0.02, duration_s=3.0, budget="report")
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None
    (line,) = [line for line in budget.unexplained if "the friction cone on robot" in line]
    assert "the cone law drives DC motors, not a motor" in line
    assert "friction cone" not in [step.name for step in budget.steps]


def test_a_planar_robot_on_mujocos_pyramidal_cone_closes(tmp_path: Path) -> None:
    # planar_torque's file with MuJoCo's default cone: inside the cone every edge of each
    # wheel's pyramid is active and the soft law is linear on the pyramid's coefficients
    # (``ddxval.soft_contact``: R_e = 2 mu^2 (1 + mu^2) (1 - d)/d A per edge, R_f = R_e /
    # (2 mu^2), R_n = R_e / 4), so the planar steps explain its turn as on the elliptic cone
    text = (ROBOTS / "planar_torque.xml").read_text()
    assert 'cone="elliptic"' in text
    (tmp_path / "pyramid.xml").write_text(text.replace('cone="elliptic"', 'cone="pyramidal"'))
    table = _scenario("pyramid", duration_s=4.0,
                      left_command={"type": "ramp", "start": 0.0, "end": 0.012, "start_s": 0.0,
                                    "end_s": 2.0},
                      right_command={"type": "ramp", "start": 0.0, "end": 0.008, "start_s": 0.0,
                                     "end_s": 2.0})  # fmt: skip
    scenario = scenario_from_table("test", table, tmp_path)
    assert scenario.options["mujoco"].cone == "pyramidal"
    assert np.hypot(*closed_budget(scenario).divergence_m) > 1e-3
