"""``ddxval import-mjcf``: three differential drives unlike each other read into robot files,
every number against the one computed by hand from the XML; models the reference cannot
represent refused in one line; the twin's own export read back to its parameters."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ddxval import PAPER_PARAMETERS
from ddxval.compare.cli import EXIT_INPUT, EXIT_OK, main
from ddxval.compare.inputs.robot_toml import load_robot_file, robot_toml
from ddxval.errors import ModelError
from ddxval.mjcf.build import WHEEL_WIDTH_M, export_xml, mass_properties
from ddxval.mjcf.importer import import_mjcf
from ddxval.mjcf.options import MujocoOptions

ROBOTS = Path(__file__).resolve().parent / "robots"


def _box(mass: float, half: tuple[float, float, float]) -> np.ndarray:
    """A solid box's principal inertia about its centre: m ((2b)^2 + (2c)^2) / 12, ..."""
    a, b, c = half
    return mass / 3.0 * np.array([b * b + c * c, a * a + c * c, a * a + b * b])


def test_velocity_servos_on_cylinder_wheels_with_a_ball_caster() -> None:
    robot = import_mjcf(ROBOTS / "velocity_cylinders.xml").robot
    # chassis: the 1 kg box of half-sizes (0.1, 0.08, 0.02) at (-0.01, 0, 0.03) from the axle
    assert robot.chassis_joint == "free"
    assert robot.chassis_mass_kg == pytest.approx(1.0, rel=1e-12)
    np.testing.assert_allclose(robot.chassis_centre_of_mass_m, [-0.01, 0.0, 0.03], atol=1e-15)
    np.testing.assert_allclose(robot.chassis_inertia_kg_m2, np.diag(_box(1.0, (0.1, 0.08, 0.02))),
                               rtol=1e-12, atol=1e-18)  # fmt: skip
    # wheels: cylinders r = 0.033, half-length 0.009, 0.05 kg: spin m r^2 / 2, across the axle
    # m (3 r^2 + (2 h)^2) / 12; the two centres 0.16 m apart
    w = robot.wheel
    assert (w.shape, w.radius_m, w.width_m) == ("cylinder", 0.033, 0.018)
    assert w.spin_inertia_kg_m2 == pytest.approx(0.05 * 0.033**2 / 2, rel=1e-12)
    assert w.diameter_inertia_kg_m2 == pytest.approx(0.05 * (3 * 0.033**2 + 0.018**2) / 12,
                                                     rel=1e-12)  # fmt: skip
    assert robot.half_track_m == pytest.approx(0.08, rel=1e-12)
    # velocity servo: force = kv (u - w), kv = 2, ctrlrange +-6 rad/s
    a = robot.actuator
    assert (a.kind, a.gain, a.damping_gain_Nm_s_per_rad, a.control_range) == (
        "velocity", 2.0, 2.0, (-6.0, 6.0))
    assert (a.armature_kg_m2, a.damping_Nm_s_per_rad, a.command_unit) == (0.01, 0.0, "rad/s")
    # ball caster: a 5 g sphere of 0.01 m, inertia 2/5 m r^2, centred 0.09 m behind
    (caster,) = robot.casters
    assert caster.kind == "ball"
    np.testing.assert_allclose(caster.position_m, [-0.09, 0.0, -0.023], atol=1e-15)
    assert caster.inertia_kg_m2 == pytest.approx(0.4 * 0.005 * 0.01**2, rel=1e-12)
    # totals: 1 + 2 x 0.05 + 0.005 kg, the centre of mass by moments, Iz by parallel axes (the
    # ball's own inertia not: nothing turns it about the vertical with the chassis)
    assert robot.mass_kg == pytest.approx(1.105, rel=1e-12)
    cm_x = (1.0 * -0.01 + 0.005 * -0.09) / 1.105
    cm_z = (1.0 * 0.03 + 0.005 * -0.023) / 1.105
    np.testing.assert_allclose(robot.centre_of_mass_m, [cm_x, 0.0, cm_z], atol=1e-15)
    iz = (_box(1.0, (0.1, 0.08, 0.02))[2] + 1.0 * (-0.01 - cm_x) ** 2
          + 2 * (w.diameter_inertia_kg_m2 + 0.05 * (0.08**2 + cm_x**2))
          + 0.005 * (-0.09 - cm_x) ** 2)  # fmt: skip
    assert robot.yaw_inertia_kg_m2 == pytest.approx(iz, rel=1e-12)
    # MuJoCo's defaults: pyramidal cone, Euler at 2 ms; both geoms' default friction
    assert robot.mujoco["cone"] == "pyramidal" and robot.mujoco["integrator"] == "euler"
    assert robot.mujoco["timestep_s"] == 0.002
    assert robot.contact.friction == (1.0, 0.005, 0.0001) and robot.contact.condim == 3


def test_geared_torque_motors_on_sphere_wheels_with_a_rolling_front_caster() -> None:
    robot = import_mjcf(ROBOTS / "geared_spheres.xml").robot
    # the chassis' explicit inertial: 9 kg at (0.05, 0, 0.05), diagonal (0.12, 0.2, 0.25); the
    # hull geom does not collide (and an explicit inertial makes its mass irrelevant)
    assert robot.chassis_mass_kg == 9.0
    np.testing.assert_allclose(robot.chassis_inertia_kg_m2, np.diag([0.12, 0.2, 0.25]),
                               atol=1e-15)  # fmt: skip
    # wheels: spheres of 0.0975 m, explicit 0.5 kg, spin 0.0024 (about y), diameter 0.0012
    w = robot.wheel
    assert (w.shape, w.radius_m, w.width_m, w.mass_kg) == ("sphere", 0.0975, 0.0, 0.5)
    assert (w.spin_inertia_kg_m2, w.diameter_inertia_kg_m2) == pytest.approx((0.0024, 0.0012))
    assert robot.half_track_m == pytest.approx(0.165, rel=1e-12)
    # torque motors behind 20:1: force = u (gain 1), u within +-0.5 N m; the joint's
    # armature 0.002 and damping 0.01 (the motor adds none)
    a = robot.actuator
    assert (a.kind, a.gear, a.gain, a.control_range) == ("motor", 20.0, 1.0, (-0.5, 0.5))
    assert (a.armature_kg_m2, a.damping_Nm_s_per_rad) == pytest.approx((0.002, 0.01))
    assert robot.spin_inertia_kg_m2 == pytest.approx(0.0024 + 0.002)
    # the front ball: 0.1 kg, r = 0.03, its bottom on the floor (0.0975 - 0.0675 - 0.03 = 0)
    (caster,) = robot.casters
    assert caster.kind == "ball" and caster.radius_m == 0.03 and caster.mass_kg == 0.1
    assert caster.position_m[2] - caster.radius_m == pytest.approx(-w.radius_m, abs=1e-15)
    # its contact with the floor: equal priority, its default 1 over the floor's 0.8
    assert caster.friction_coefficient == 1.0
    # equal priority: friction by maximum, the tyre's 0.9 over the floor's 0.8
    assert robot.contact.friction == (0.9, 0.005, 0.0001)
    cm_x = (9.0 * 0.05 + 0.1 * 0.19) / 10.1
    assert robot.centre_of_mass_m[0] == pytest.approx(cm_x, rel=1e-12)
    assert robot.mujoco["cone"] == "elliptic" and robot.mujoco["timestep_s"] == 0.001


def test_dc_motors_on_a_planar_base_of_nested_bodies_and_default_classes() -> None:
    robot = import_mjcf(ROBOTS / "planar_dcmotors.xml").robot
    assert robot.chassis_joint == "planar"
    # chassis: 'deck' (2 kg box, half-sizes (0.12, 0.1, 0.01) at (0.03, 0, 0.02)) welded to
    # 'battery' (0.8 kg, (0.03, 0.05, 0.02) at (-0.04, 0, 0.04)): 2.8 kg, its centre of mass by
    # moments, its inertia by parallel axes, the product of inertia -sum m dx dz off diagonal
    centre = np.array([(2.0 * 0.03 + 0.8 * -0.04) / 2.8, 0.0, (2.0 * 0.02 + 0.8 * 0.04) / 2.8])
    inertia = np.zeros((3, 3))
    for mass, half, at in ((2.0, (0.12, 0.1, 0.01), (0.03, 0.0, 0.02)),
                           (0.8, (0.03, 0.05, 0.02), (-0.04, 0.0, 0.04))):  # fmt: skip
        d = np.array(at) - centre
        inertia += np.diag(_box(mass, half)) + mass * (d @ d * np.eye(3) - np.outer(d, d))
    assert robot.chassis_mass_kg == pytest.approx(2.8, rel=1e-12)
    np.testing.assert_allclose(robot.chassis_centre_of_mass_m, centre, atol=1e-15)
    np.testing.assert_allclose(robot.chassis_inertia_kg_m2, inertia, rtol=1e-12, atol=1e-17)
    # wheels: class 'roller' ellipsoids, semi-axes (0.04, 0.01, 0.04), 0.1 kg: radius 0.04,
    # width 0.02, spin m (a^2 + c^2) / 5, across m (b^2 + c^2) / 5
    w = robot.wheel
    assert (w.shape, w.radius_m, w.width_m) == ("ellipsoid", 0.04, 0.02)
    assert w.spin_inertia_kg_m2 == pytest.approx(0.1 * (0.04**2 + 0.04**2) / 5, rel=1e-12)
    assert w.diameter_inertia_kg_m2 == pytest.approx(0.1 * (0.01**2 + 0.04**2) / 5, rel=1e-12)
    assert robot.half_track_m == pytest.approx(0.11, rel=1e-12)
    # class 'drive' DC motors behind 5:1: R 1.2, k 0.05, L 0.003 (MuJoCo keeps L / R);
    # armature 1e-5 x 5^2 at the joint; the class' joint damping 0.02
    a = robot.actuator
    assert (a.kind, a.gear, a.resistance_ohm, a.motor_constant_Nm_per_A) == (
        "dcmotor", 5.0, 1.2, 0.05)
    assert a.inductance_H == pytest.approx(0.003, rel=1e-12)
    assert (a.armature_kg_m2, a.damping_Nm_s_per_rad) == pytest.approx((2.5e-4, 0.02))
    # the right axle's axis is -y: a positive voltage drives that wheel backward
    assert (robot.left_direction, robot.right_direction) == (1, -1)
    # priority 1: the roller's own friction (its zero torsional and rolling coefficients
    # raised to MuJoCo's smallest, mjMINMU = 1e-5, as every contact's are), condim and solref
    assert robot.contact.friction == (0.7, 1e-5, 1e-5) and robot.contact.solref == (0.01, 1.0)
    p = robot.parameters  # the paper's numbers of a DC motor drive: k through the gear
    assert (p.motor_constant_Nm_per_A, p.mass_kg) == pytest.approx((0.25, 3.0))
    assert robot.mujoco["integrator"] == "rk4" and robot.mujoco["iterations"] == 50


WHEEL_GEOMS = {"velocity_cylinders": ("wl", "wr"), "geared_spheres": ("left_tyre", "right_tyre"),
               "planar_dcmotors": ("ra", "rb")}


@pytest.mark.parametrize("name", sorted(WHEEL_GEOMS))
def test_the_combined_contact_is_the_one_mujoco_makes(name: str) -> None:
    """After a few steps at rest the wheels touch the floor: MuJoCo's own contact carries the
    condim, friction, solref and solimp the import combined from the two geoms."""
    path = ROBOTS / f"{name}.xml"
    robot = import_mjcf(path).robot
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=20)
    wheels = {model.geom(geom).id for geom in WHEEL_GEOMS[name]}
    contacts = [c for c in data.contact[:data.ncon] if {c.geom1, c.geom2} & wheels]
    assert contacts
    friction = robot.contact.friction
    for contact in contacts:
        assert contact.dim == robot.contact.condim
        np.testing.assert_allclose(contact.friction, [friction[0], friction[0], friction[1],
                                                      friction[2], friction[2]])  # fmt: skip
        np.testing.assert_allclose(contact.solref, robot.contact.solref)
        np.testing.assert_allclose(contact.solimp, robot.contact.solimp)


@pytest.mark.parametrize("name", ["velocity_cylinders", "geared_spheres", "planar_dcmotors"])
def test_a_robot_file_reads_back_to_the_robot(tmp_path: Path, name: str) -> None:
    path = tmp_path / f"{name}.toml"
    assert main(["import-mjcf", str(ROBOTS / f"{name}.xml"), "--out", str(path)]) == EXIT_OK
    text = path.read_text()
    assert "# body '" in text and "# geom '" in text  # each number says where it was read
    assert load_robot_file(path) == import_mjcf(ROBOTS / f"{name}.xml").robot


def _write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "robot.xml"
    path.write_text(text)
    return path


def _drive(wheels: str, actuators: str, extra: str = "") -> str:
    return f"""<mujoco><worldbody><geom name="floor" type="plane" size="1 1 .1"/>
<body name="base" pos="0 0 0.05"><freejoint/><geom type="box" size=".1 .1 .01" pos="0 0 .03"/>
{wheels}
<geom name="skid" type="sphere" size="0.01" pos="-0.08 0 -0.04" friction="0 0 0" condim="1"/>
{extra}</body></worldbody><actuator>{actuators}</actuator></mujoco>"""


def _wheel(name: str, y: float, x: float = 0.0, geom: str = 'type="sphere" size="0.05"') -> str:
    return (f'<body name="{name}" pos="{x} {y} 0"><joint name="{name}" axis="0 1 0"/>'
            f'<geom name="{name}" {geom}/></body>')


MOTORS = '<motor joint="l"/><motor joint="r"/>'


def _drive_on_a_ball(wheels: str, actuators: str, ball: str) -> str:
    """``_drive`` with its skid frictionless (its settings winning by priority) and a ball."""
    text = _drive(wheels, actuators, ball)
    return text.replace('condim="1"/>', 'condim="1" priority="1"/>', 1)
REFUSED = {
    "skid-steer": (_drive(_wheel("l", 0.1) + _wheel("r", -0.1) + _wheel("l2", 0.1, 0.1)
                          + _wheel("r2", -0.1, 0.1),
                          MOTORS + '<motor joint="l2"/><motor joint="r2"/>'),
                   "more than two driven wheels"),
    "steered wheel": (_drive(_wheel("l", 0.1) + '<body name="fork" pos="0 -0.1 0"><joint '
                             'name="steer" axis="0 0 1"/><geom size="0.01" contype="0" '
                             'conaffinity="0"/>' + _wheel("r", 0.0) + "</body>",
                             MOTORS), "joint 'steer': a steered wheel"),
    "box wheel": (_drive(_wheel("l", 0.1, geom='type="box" size=".05 .01 .05"')
                         + _wheel("r", -0.1), MOTORS), "geom 'l': a wheel that is not round (box)"),
    "missing mesh": (_drive(_wheel("l", 0.1, geom='type="mesh" mesh="tyre"') + _wheel("r", -0.1),
                            MOTORS).replace("<worldbody>", '<asset><mesh name="tyre" '
                                                           'file="no_such_tyre.stl"/></asset>'
                                                           "<worldbody>"),
                     "no_such_tyre.stl"),
    "malformed XML": ("<mujoco><worldbody><body>", "MuJoCo cannot compile it"),
    "no actuators": (_drive(_wheel("l", 0.1) + _wheel("r", -0.1), ""), "has no actuators"),
    "tendon drive": (_drive(_wheel("l", 0.1) + _wheel("r", -0.1), MOTORS).replace(
        "<actuator>", '<tendon><fixed name="couple"><joint joint="l" coef="1"/><joint joint="r" '
        'coef="-1"/></fixed></tendon><actuator>'), "tendon 'couple'"),
    "equality on the drive": (_drive(_wheel("l", 0.1) + _wheel("r", -0.1), MOTORS).replace(
        "<actuator>", '<equality><joint name="lock" joint1="l" joint2="r"/></equality>'
        "<actuator>"), "equality 'lock'"),
    "sliding ball": (_drive_on_a_ball(_wheel("l", 0.1) + _wheel("r", -0.1), MOTORS,
                            '<body pos="0.08 0 -0.04"><joint name="ball" type="ball"/><geom '
                            'name="ball" size="0.01" condim="1" priority="1"/></body>'),
                     "geom 'ball': a ball caster's contact of condim 1"),
    "ball of its own solref": (_drive_on_a_ball(_wheel("l", 0.1) + _wheel("r", -0.1), MOTORS,
                                      '<body pos="0.08 0 -0.04"><joint name="ball" type="ball"/>'
                                      '<geom name="ball" size="0.01" solref="0.05 1"/></body>'),
                               "geom 'ball': a ball caster's contact whose solref or solimp"),
    "position servo": (_drive(_wheel("l", 0.1) + _wheel("r", -0.1),
                              '<position joint="l" kp="1"/><position joint="r" kp="1"/>'),
                       "a position term"),
}


@pytest.mark.parametrize("case", sorted(REFUSED))
def test_models_the_reference_cannot_represent_are_refused_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], case: str) -> None:  # fmt: skip
    text, fragment = REFUSED[case]
    path = _write(tmp_path, text)
    out = tmp_path / "robot.toml"
    assert main(["import-mjcf", str(path), "--out", str(out)]) == EXIT_INPUT
    message = capsys.readouterr().err.strip()
    assert "\n" not in message and fragment in message and str(path) in message
    assert not out.exists() and [p.name for p in tmp_path.iterdir()] == ["robot.xml"]


def test_a_frictional_skid_under_the_chassis_is_refused(tmp_path: Path) -> None:
    text = _drive(_wheel("l", 0.1) + _wheel("r", -0.1), MOTORS).replace(
        'friction="0 0 0" condim="1"', 'friction="0.5 0 0"')
    # equal priority: the contact's friction is the larger of the skid's 0.5 and the floor's 1
    with pytest.raises(ModelError, match="geom 'skid': supports the chassis with friction mu = 1:"):
        import_mjcf(_write(tmp_path, text))


@pytest.mark.parametrize("options", [MujocoOptions(), MujocoOptions(variant="free", casters=1),
                                     MujocoOptions(wheel_geometry="cylinder")],
                         ids=["planar", "free_one_caster", "cylinder"])  # fmt: skip
def test_the_twins_own_export_reads_back_to_its_robot(tmp_path: Path,
                                                      options: MujocoOptions) -> None:  # fmt: skip
    """``export-mjcf`` then ``import-mjcf``: the paper's eleven numbers come back (to the
    round-off of MuJoCo's compiled inertias), and so do the twin's split of them."""
    p = PAPER_PARAMETERS.replace(friction_coefficient=0.45, mass_kg=4.0, yaw_inertia_kg_m2=1.2)
    path = tmp_path / "twin.xml"
    path.write_text(export_xml(p, options))
    robot = import_mjcf(path).robot
    back = robot.parameters
    for name, value in vars(p).items():
        assert getattr(back, name) == pytest.approx(value, rel=1e-12), name
    offset = 0.1 if options.casters == 1 and options.variant == "free" else 0.0
    masses = mass_properties(p, offset)
    assert robot.wheel.mass_kg == pytest.approx(masses.wheel_mass_kg, rel=1e-12)
    assert robot.actuator.armature_kg_m2 == pytest.approx(masses.armature_kg_m2, rel=1e-12)
    assert robot.centre_of_mass_m[0] == pytest.approx(offset, abs=1e-15)
    assert robot.wheel.width_m == (WHEEL_WIDTH_M if options.wheel_geometry == "cylinder" else 0)
    assert len(robot.casters) == (options.casters if options.variant == "free" else 0)
    assert math.isclose(robot.contact.friction[0], 0.45)
    imported = import_mjcf(path)
    text = robot_toml(imported.robot, imported.sources)
    (tmp_path / "twin.toml").write_text(text)
    assert load_robot_file(tmp_path / "twin.toml") == robot
