"""Scenario files naming a user's robot: ``robot = "my_robot.xml"`` and ``robot = "robot.toml"``
read, run and reported (commands with their unit), refused in one line where a key cannot
apply, stored in bundles that read back without the file, and hashed by the robot's content."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import mujoco
import pytest

from ddxval.compare.cli import EXIT_OK, main
from ddxval.compare.inputs.scenario_file import (
    load_scenario_file,
    scenario_content,
    scenario_from_table,
    scenario_table,
)
from ddxval.compare.pipeline.bundle import read_bundle
from ddxval.errors import ParameterError
from ddxval.voltage import Constant, PiecewiseLinear

ROBOTS = Path(__file__).resolve().parent / "robots"

SCENARIOS = """
[[scenario]]
name = "dc_turn"
duration_s = 1.0
robot = "planar_dcmotors.xml"
left_voltage = { type = "constant", voltage_V = 6.0 }
right_voltage = { type = "constant", voltage_V = -4.0 }
reference = { contact_law = "coulomb" }

[[scenario]]
name = "servo_turn"
duration_s = 1.0
robot = "servo.toml"
left_command = { type = "constant", value = 3.0 }
right_command = { type = "ramp", start = 0.0, end = 4.0, start_s = 0.2, end_s = 0.6 }
reference = { contact_law = "coulomb" }
mujoco = { timestep_s = 0.001 }
"""


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """A user's folder: two MJCFs, a robot file imported from one, a scenario file."""
    for name in ("planar_dcmotors", "velocity_cylinders"):
        shutil.copy(ROBOTS / f"{name}.xml", tmp_path)
    assert main(["import-mjcf", str(tmp_path / "velocity_cylinders.xml"), "--out",
                 str(tmp_path / "servo.toml")]) == EXIT_OK  # fmt: skip
    (tmp_path / "robots.toml").write_text(SCENARIOS, encoding="utf-8")
    return tmp_path


def test_both_kinds_of_robot_are_read_relative_to_the_scenario_file(folder: Path) -> None:
    dc, servo = load_scenario_file(folder / "robots.toml")
    assert dc.robot is not None and servo.robot is not None
    assert (dc.robot.source, dc.robot.robot_file, dc.command_unit) == ("planar_dcmotors.xml",
                                                                       False, "V")  # fmt: skip
    assert dc.robot.mjcf_xml == (folder / "planar_dcmotors.xml").read_text(encoding="utf-8")
    assert (servo.robot.source, servo.robot.robot_file, servo.command_unit) == (
        "servo.toml", True, "rad/s")  # fmt: skip
    assert servo.left_voltage == Constant(3.0)
    assert servo.right_voltage == PiecewiseLinear((0.2, 0.6), (0.0, 4.0))
    # the scenario's parameters are the robot's; its centre of mass is the reference's
    assert dc.parameters.wheel_radius_m == 0.04 and dc.friction_coefficient == 0.7
    assert dc.options["reference"].cm_ahead_of_axle_m == pytest.approx(
        dc.robot.robot.centre_of_mass_m[0])  # fmt: skip
    assert servo.options["mujoco"].timestep_s == 0.001  # the scenario's key over the file's


def test_a_run_reports_the_robot_and_its_commands_with_their_units(folder: Path) -> None:
    out = folder / "out"
    assert main(["run", "--file", str(folder / "robots.toml"), "--tolerances", "none", "--out",
                 str(out), "--no-screenshot"]) == EXIT_OK  # fmt: skip
    report = (out / "report" / "report.md").read_text(encoding="utf-8")
    assert "planar_dcmotors.xml (planar chassis, ellipsoid wheels, dcmotor actuators)" in report
    assert "left 6 V, right -4 V" in report
    assert "left 3 rad/s, right ramp 0 -> 4 rad/s over 0.2-0.6 s" in report
    # the bundle holds the robots: with the files gone, it reads back to the same scenarios,
    # and check and report work from it alone
    moved = folder.parent / f"{folder.name}-bundle"
    shutil.copytree(out / "bundle", moved)
    for name in ("planar_dcmotors.xml", "velocity_cylinders.xml", "servo.toml"):
        (folder / name).unlink()
    result = read_bundle(moved)
    scenarios = {item.scenario.name: item.scenario for item in result.scenarios}
    assert scenarios["servo_turn"].robot.robot.actuator.kind == "velocity"  # type: ignore[union-attr]
    assert scenarios["dc_turn"].robot.source == "planar_dcmotors.xml"  # type: ignore[union-attr]
    assert main(["check", str(moved)]) == EXIT_OK
    assert main(["report", str(moved), "--out", str(folder / "again")]) == EXIT_OK


def test_the_content_hash_follows_the_robots_content(folder: Path) -> None:
    first = {s.name: scenario_content(s) for s in load_scenario_file(folder / "robots.toml")}
    # a comment in the MJCF: the twin runs the text, so its results may differ
    mjcf = folder / "planar_dcmotors.xml"
    mjcf.write_text(mjcf.read_text(encoding="utf-8") + "<!-- edited -->\n", encoding="utf-8")
    # a number of the robot file
    robot_file = folder / "servo.toml"
    text = robot_file.read_text(encoding="utf-8")
    robot_file.write_text(text.replace("mass_kg = 1.0", "mass_kg = 1.1", 1), encoding="utf-8")
    second = {s.name: scenario_content(s) for s in load_scenario_file(folder / "robots.toml")}
    assert first["dc_turn"] != second["dc_turn"]
    assert first["servo_turn"] != second["servo_turn"]
    # and a scenario read back from its own table hashes alike
    for scenario in load_scenario_file(folder / "robots.toml"):
        again = scenario_from_table("bundle", json.loads(json.dumps(scenario_table(scenario))))
        assert again == scenario and scenario_content(again) == scenario_content(scenario)


def test_a_robot_files_mu_and_parameters_apply_to_the_robot(folder: Path) -> None:
    table = {"name": "p", "duration_s": 1.0, "robot": "servo.toml", "mu": 0.4,
             "parameters": {"wheel_radius_m": 0.03, "viscous_friction_Nm_s_per_rad": 0.001},
             "left_command": {"type": "constant", "value": 1.0},
             "right_command": {"type": "constant", "value": 1.0}}  # fmt: skip
    scenario = scenario_from_table("test", table, folder)
    robot = scenario.robot.robot  # type: ignore[union-attr]
    assert robot.contact.friction[0] == 0.4 and scenario.friction_coefficient == 0.4
    assert robot.wheel.radius_m == 0.03 and scenario.parameters.wheel_radius_m == 0.03
    assert robot.actuator.damping_Nm_s_per_rad == 0.001


REFUSED = [
    # (the scenario's changes, the field the one-line error names, words it says)
    ({"mu": 0.3}, "mu", "runs the file as written"),
    ({"parameters": {"wheel_radius_m": 0.03}}, "parameters.wheel_radius_m", "as written"),
    ({"mujoco": {"condim": 6}}, "mujoco.condim", "its own file sets it"),
    ({"mujoco": {"variant": "free"}}, "mujoco.variant", "its own file sets it"),
    ({"reference": {"cm_ahead_of_axle_m": 0.0}}, "reference.cm_ahead_of_axle_m", "robot's"),
    ({"reference": {"contact_law": "soft"}}, "reference.soft_effects", "mm ahead of the axle"),
    ({"robot": "planar_dcmotors.urdf"}, "robot", ".xml (an MJCF)"),
    ({"left_command": {"type": "constant", "value": 1.0}}, "left_voltage", "exactly one"),
    ({"left_voltage": {"type": "constant"}}, "left_voltage.voltage_V", "required"),
]


@pytest.mark.parametrize(("changes", "field", "words"), REFUSED)
def test_what_a_robot_scenario_cannot_set_is_refused_naming_it(
    changes: dict[str, object], field: str, words: str
) -> None:
    table = {"name": "r", "duration_s": 1.0, "robot": "planar_dcmotors.xml",
             "left_voltage": {"type": "constant", "voltage_V": 6.0},
             "right_voltage": {"type": "constant", "voltage_V": 6.0}, **changes}  # fmt: skip
    with pytest.raises(ParameterError) as caught:
        scenario_from_table("my.toml: scenario 'r'", table, ROBOTS)
    assert caught.value.field == field
    assert words in str(caught.value)
    assert str(caught.value).startswith("my.toml: scenario 'r'")


def test_commands_in_volts_need_a_dc_motor_and_their_keys_are_named_unit_free() -> None:
    table = {"name": "r", "duration_s": 1.0, "robot": "velocity_cylinders.xml",
             "left_voltage": {"type": "constant", "voltage_V": 3.0},
             "right_command": {"type": "constant", "value": 3.0}}  # fmt: skip
    with pytest.raises(ParameterError, match="commanded in rad/s, not V"):
        scenario_from_table("test", table, ROBOTS)
    table = {**table, "left_command": {"type": "step", "before": 0.0, "time_s": 1.0}}
    del table["left_voltage"]
    with pytest.raises(ParameterError) as caught:
        scenario_from_table("test", table, ROBOTS)
    assert caught.value.field == "left_command.after"


def test_an_mjcf_the_reference_cannot_represent_is_refused_by_the_importer(
        tmp_path: Path) -> None:  # fmt: skip
    text = (ROBOTS / "velocity_cylinders.xml").read_text(encoding="utf-8")
    boxes = text.replace('type="cylinder" size="0.033 0.009"',
                         'type="box" size="0.033 0.009 0.033"')  # fmt: skip
    (tmp_path / "skid.xml").write_text(boxes, encoding="utf-8")
    table = {"name": "r", "duration_s": 1.0, "robot": "skid.xml",
             "left_command": {"type": "constant", "value": 1.0},
             "right_command": {"type": "constant", "value": 1.0}}  # fmt: skip
    with pytest.raises(ParameterError, match="not round"):
        scenario_from_table("test", table, tmp_path)


def test_export_mjcf_writes_the_robots_twin(folder: Path, tmp_path: Path) -> None:
    # the user's own file, every class written out, with the readout's four contact sensors
    # and the scenario's time step
    out = tmp_path / "servo_twin.xml"
    assert main(["export-mjcf", "servo_turn", "--file", str(folder / "robots.toml"), "--out",
                 str(out)]) == EXIT_OK  # fmt: skip
    model = mujoco.MjModel.from_xml_path(str(out))
    own = mujoco.MjModel.from_xml_path(str(ROBOTS / "velocity_cylinders.xml"))
    assert (model.nbody, model.nu, model.nsensor) == (own.nbody, own.nu, own.nsensor + 4)
    assert model.opt.timestep == 0.001 and own.opt.timestep == 0.002
