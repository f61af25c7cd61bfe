"""The twin running a user's own MJCF: its physics untouched (only sensors and names added), its
readout in the robot's own frame and each wheel's forward sense, its steady wheel speeds
against the same closed forms as the reference's, a robot file's twin the same machine as the
file it was imported from, and the twin beside the reference on MuJoCo's own contact law."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ddxval.compare.analysis.user_robot import from_robot
from ddxval.compare.inputs.robot_toml import robot_table
from ddxval.compare.inputs.scenario_file import scenario_from_table
from ddxval.mjcf.importer import import_mjcf
from ddxval.mjcf.robot_build import robot_xml
from ddxval.mjcf.simulate import simulate
from ddxval.mjcf.user_model import user_model
from ddxval.reference.simulator import simulate_reference
from ddxval.scenario import Scenario

ROBOTS = Path(__file__).resolve().parent / "robots"
NAMES = ("geared_spheres", "planar_dcmotors", "velocity_cylinders")


def robot_scenario(robot: str, left: float, right: float, duration_s: float,
                   reference: dict[str, object] | None = None) -> Scenario:  # fmt: skip
    table = {
        "name": "twin", "duration_s": duration_s, "robot": f"{robot}.xml",
        "left_command": {"type": "constant", "value": left},
        "right_command": {"type": "constant", "value": right},
        "reference": reference or {"contact_law": "coulomb"},
    }  # fmt: skip
    return scenario_from_table("test", table, ROBOTS)


@pytest.mark.parametrize("name", NAMES)
def test_the_twin_runs_the_users_file_as_written(name: str) -> None:
    # Adding the readout's sensors (and names) changes nothing the simulation computes: the
    # same state after the same steps as MuJoCo running the file itself.
    scenario = robot_scenario(name, 0.1, 0.2, 0.1)
    model, _ = user_model(scenario.robot, scenario.options["mujoco"])  # type: ignore[arg-type]
    own = mujoco.MjModel.from_xml_path(str(ROBOTS / f"{name}.xml"))
    assert (model.nq, model.nv, model.nu, model.ngeom, model.nbody) == (
        own.nq, own.nv, own.nu, own.ngeom, own.nbody)  # fmt: skip
    assert model.nsensor == own.nsensor + 4
    data, own_data = mujoco.MjData(model), mujoco.MjData(own)
    for d in (data, own_data):
        d.ctrl[:] = [0.1, 0.2]
    mujoco.mj_step(model, data, nstep=200)
    mujoco.mj_step(own, own_data, nstep=200)
    np.testing.assert_array_equal(data.qpos, own_data.qpos)
    np.testing.assert_array_equal(data.qvel, own_data.qvel)


def test_a_scenarios_mujoco_options_override_only_the_keys_it_gives() -> None:
    # velocity_cylinders has MuJoCo's defaults: pyramidal cone, Euler at 2 ms.
    table = {"name": "o", "duration_s": 1.0, "robot": "velocity_cylinders.xml",
             "left_command": {"type": "constant", "value": 1.0},
             "right_command": {"type": "constant", "value": 1.0},
             "mujoco": {"timestep_s": 0.001}}  # fmt: skip
    options = scenario_from_table("test", table, ROBOTS).options["mujoco"]
    assert (options.timestep_s, options.integrator, options.cone) == (0.001, "euler", "pyramidal")
    assert (options.variant, options.wheel_geometry, options.condim) == ("free", "cylinder", 3)
    model, _ = user_model(scenario_from_table("test", table, ROBOTS).robot, options)  # type: ignore[arg-type]
    assert model.opt.timestep == 0.001
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER


STRAIGHT = {
    # robot: (left, right command: both wheels forward, duration, steady w at the wheel)
    # a torque motor: G g u / B = 20 x 0.004 / 0.01 (its approach J_eff / B = 5.24 s: 40 s
    # leave exp(-40 / 5.24) = 4.8e-4 of it, taken into account below)
    "geared_spheres": (0.004, 0.004, 40.0, 8.0),
    # a velocity servo without damping: u
    "velocity_cylinders": (3.0, 3.0, 1.0, 3.0),
    # a DC motor behind 5:1, the right axle mirrored: U k G / (R B + (k G)^2)
    "planar_dcmotors": (6.0, -6.0, 2.0, 6.0 * 0.25 / (1.2 * 0.02 + 0.25**2)),
}


@pytest.mark.parametrize("name", NAMES)
def test_the_twin_drives_straight_to_the_closed_form_wheel_speed(name: str) -> None:
    # Driving straight at a steady speed the ground pushes nothing (condim 3: no rolling
    # resistance), so each wheel settles where its actuator's torque meets its damping, the
    # reference's closed forms (tests/test_robot_drives.py), whatever MuJoCo's contact. The
    # torque motor's run is not yet steady: w = w_ss (1 - exp(-t / tau)), tau = J_eff / B, with
    # J_eff = J + m rho^2 / 2 at the contact's lever rho = r - s/2 (the sink s, 0.2 mm of the
    # wheels' 97.5 mm, moves it by 4e-6 of its part): within 1e-5.
    left, right, duration, steady = STRAIGHT[name]
    scenario = robot_scenario(name, left, right, duration)
    run = simulate(scenario)
    expected = steady
    if name == "geared_spheres":
        p = scenario.parameters
        tau = (p.rotor_inertia_kg_m2 + p.mass_kg * p.wheel_radius_m**2 / 2) / (
            p.viscous_friction_Nm_s_per_rad)
        expected = steady * (1.0 - math.exp(-duration / tau))
    assert run.w1[-1] == pytest.approx(expected, rel=1e-5)
    assert run.w2[-1] == pytest.approx(expected, rel=1e-5)
    # rolling without slip on the lever r - s/2 of MuJoCo's contact point, half-way into the
    # sink (a light robot on cylinders sinks 0.2 mm: 0.3% of its 33 mm radius)
    rolling = run.extras["rolling_radius1_m"][-1]
    assert run.v[-1] == pytest.approx(run.w1[-1] * rolling, rel=1e-6)
    assert rolling < scenario.parameters.wheel_radius_m
    assert abs(run.theta_dot[-1]) < 1e-9


def test_the_mirrored_wheel_reads_forward_and_its_current_too() -> None:
    # planar_dcmotors' right axle is mirrored (axis -y): +6 V on both drives the right wheel
    # backward, the robot spins clockwise about its axle; the readout's w2 < 0 and i2 < 0, as
    # the reference's forward-sense parts give them.
    scenario = robot_scenario("planar_dcmotors", 6.0, 6.0, 1.0)
    twin, reference = simulate(scenario), simulate_reference(scenario)
    for run in (twin, reference):
        assert run.w1[-1] > 0 > run.w2[-1] and run.i1[-1] > 0 > run.i2[-1]
        assert run.theta_dot[-1] < 0
    assert twin.w2[-1] == pytest.approx(reference.w2[-1], rel=0.02)


@pytest.mark.parametrize("name", NAMES)
def test_a_robot_files_twin_is_the_machine_it_was_imported_from(name: str) -> None:
    # import -> robot file -> MJCF (robot_build) -> import again: the same robot to round-off,
    # and the twin built from it runs the original file's trajectory (its bodies and joints
    # the same masses, inertias and axes; the planar chain's 1e-9 kg bodies aside)
    robot = import_mjcf(ROBOTS / f"{name}.xml").robot
    again = import_mjcf("built.xml", text=robot_xml(robot)).robot
    first, second = _flat(robot_table(robot)), _flat(robot_table(again))
    assert first.keys() == second.keys()
    for key, value in first.items():
        if key == "source":
            continue
        if isinstance(value, str):
            assert second[key] == value, key
        else:
            assert second[key] == pytest.approx(value, rel=1e-12, abs=1e-18), key
    scenario = robot_scenario(name, 0.3 if name == "velocity_cylinders" else 0.004, 0.005, 2.0)
    if name == "planar_dcmotors":
        scenario = robot_scenario(name, 6.0, -4.0, 2.0)
    built = scenario.replace(robot=from_robot(scenario.robot.robot, f"{name}.toml"))  # type: ignore[union-attr]
    original, rebuilt = simulate(scenario), simulate(built)
    gap = float(np.hypot(*(original.final_position_m - rebuilt.final_position_m)))
    assert gap < 1e-9 * max(1.0, original.path_length_m)


def _flat(table: dict[str, object], prefix: str = "") -> dict[str, object]:
    """A robot file's table as dotted keys, arrays by index."""
    flat: dict[str, object] = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat |= _flat(value, f"{name}.")
        elif isinstance(value, list):
            flat |= _flat({str(i): v for i, v in enumerate(value)}, f"{name}.")
        else:
            flat[name] = value
    return flat


def test_the_twin_and_the_reference_on_mujocos_contact_law_agree() -> None:
    # planar_dcmotors turning 10 s: the reference on the soft law (MuJoCo's creep, rolling
    # radius, side-slip and contact inertia from the file's own solref 0.01 and the twin's
    # RK4 at 0.5 ms) and the twin differ by what the budget's remaining steps name, MuJoCo's
    # first-order time stepping above all: its error over the 5.7 m path, about dt v / 2 per
    # unit of turn, is below 1 mm a metre here.
    effects = ["rolling_radius", "side_slip", "contact_inertia"]
    scenario = robot_scenario("planar_dcmotors", 6.0, -4.0, 10.0,
                              {"contact_law": "soft", "soft_effects": effects})  # fmt: skip
    twin, reference = simulate(scenario), simulate_reference(scenario)
    gap = float(np.hypot(*(twin.final_position_m - reference.final_position_m)))
    assert gap < 1e-3 * twin.path_length_m
