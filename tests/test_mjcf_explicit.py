"""``ddxval export-mjcf`` writes MJCF without default classes that plain XML readers understand.

Two readers check the file: ``xml.etree`` alone (no MuJoCo), which must find every physical
number written on the element it belongs to, each equal to a value derived by hand below from
the scenario's parameters; and MuJoCo, which must load it to the very model the twin builds
(every array of ``mjModel`` equal).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ddxval.compare.cli import EXIT_OK, main
from ddxval.mjcf.build import (
    CASTER_RADIUS_M,
    CM_OFFSET_M,
    WHEEL_MASS_FRACTION,
    WHEEL_WIDTH_M,
    build_model,
    export_xml,
    robot_xml_path,
)
from ddxval.mjcf.explicit import explicit_xml
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import RobotParameters

# Parameters away from the paper's (and from robot.xml's written defaults), so that no value
# can come out right by being left at the file's or MuJoCo's default.
PARAMETERS = {
    "inductance_H": 0.08,
    "resistance_ohm": 0.7,
    "motor_constant_Nm_per_A": 0.12,
    "rotor_inertia_kg_m2": 0.25,
    "viscous_friction_Nm_s_per_rad": 0.07,
    "wheel_radius_m": 0.06,
    "mass_kg": 6.0,
    "half_axle_m": 0.2,
    "yaw_inertia_kg_m2": 2.0,
    "gravity_m_s2": 9.8,
}
MU = 0.35
SOLREF = (0.01, 0.9)
SOLIMP = (0.85, 0.97, 0.002, 0.4, 3.0)
TIMESTEP_S = 0.0005
IMPRATIO = 2.0
SCENARIO_FILE = f"""
[[scenario]]
name = "odd_robot"
duration_s = 1.0
sample_period_s = 0.01
mu = {MU}
left_voltage = {{ type = "constant", voltage_V = 10.0 }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}

[scenario.parameters]
{chr(10).join(f"{key} = {value}" for key, value in PARAMETERS.items())}

[scenario.mujoco]
variant = "free"
casters = 1
wheel_geometry = "cylinder"
timestep_s = {TIMESTEP_S}
solref = {list(SOLREF)}
solimp = {list(SOLIMP)}
impratio = {IMPRATIO}
"""


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> ET.Element:
    """The CLI's export of the odd robot, parsed by plain XML."""
    folder = tmp_path_factory.mktemp("export")
    scenarios = folder / "odd.toml"
    scenarios.write_text(SCENARIO_FILE)
    out = folder / "odd.xml"
    argv = ["export-mjcf", "odd_robot", "--file", str(scenarios), "--out", str(out)]
    assert main(argv) == EXIT_OK
    return ET.parse(out).getroot()


def numbers(element: ET.Element, attribute: str) -> list[float]:
    assert attribute in element.attrib, (element.tag, element.get("name"), attribute)
    return [float(token) for token in element.attrib[attribute].split()]


def named(root: ET.Element, tag: str, name: str) -> ET.Element:
    (element,) = [e for e in root.iter(tag) if e.get("name") == name]
    return element


def test_no_default_class_is_left(exported: ET.Element) -> None:
    assert exported.find("default") is None
    for element in exported.iter():
        assert "class" not in element.attrib and "childclass" not in element.attrib, element.tag


def test_masses_and_inertias_are_explicit_and_make_the_papers_robot(exported: ET.Element) -> None:
    """Body by body, the inertials add up to m, J and Iz about the robot's centre of mass.

    The wheels carry WHEEL_MASS_FRACTION of m each, as thin discs of radius r and width w: spin
    inertia m_w r^2 / 2, diameter inertia m_w (3 r^2 + w^2) / 12. The one-caster chassis puts
    the robot's CM a distance d = CM_OFFSET_M[1] ahead of the axle. Summing the bodies (the
    parallel-axis theorem about the vertical through the robot CM) must give Iz; the rotor
    armature plus the wheel's own spin inertia must give J.
    """
    p = RobotParameters(friction_coefficient=MU, **PARAMETERS)
    m_w = WHEEL_MASS_FRACTION * p.mass_kg
    r, w, d = p.wheel_radius_m, WHEEL_WIDTH_M, CM_OFFSET_M[1]
    bodies = {b.get("name"): b for b in exported.iter("body")}
    assert set(bodies) == {"chassis", "wheel_left", "wheel_right"}
    total_mass = 0.0
    moment_x = 0.0
    yaw_about_cm = 0.0
    for name, body in bodies.items():
        inertial = body.find("inertial")
        assert inertial is not None, name
        (mass,) = numbers(inertial, "mass")
        x_body, y_body, _ = numbers(body, "pos") if name != "chassis" else (0.0, 0.0, 0.0)
        x_cm = x_body + numbers(inertial, "pos")[0]
        y_cm = y_body + numbers(inertial, "pos")[1]
        total_mass += mass
        moment_x += mass * x_cm
        yaw_about_cm += numbers(inertial, "diaginertia")[2] + mass * ((x_cm - d) ** 2 + y_cm**2)
    for side, y in (("left", p.half_axle_m), ("right", -p.half_axle_m)):
        wheel = bodies[f"wheel_{side}"]
        assert numbers(wheel, "pos") == pytest.approx([0.0, y, 0.0], abs=1e-15)
        inertial = wheel.find("inertial")
        assert inertial is not None
        assert numbers(inertial, "mass") == pytest.approx([m_w], rel=1e-15)
        diameter = m_w * (3 * r * r + w * w) / 12
        assert numbers(inertial, "diaginertia") == pytest.approx(
            [diameter, m_w * r * r / 2, diameter], rel=1e-14
        )
    assert total_mass == pytest.approx(p.mass_kg, rel=1e-15)
    assert moment_x / total_mass == pytest.approx(d, rel=1e-14)
    assert yaw_about_cm == pytest.approx(p.yaw_inertia_kg_m2, rel=1e-14)
    for side in ("left", "right"):
        motor = named(exported, "general", f"motor_{side}")
        (armature,) = numbers(motor, "armature")
        assert armature + m_w * r * r / 2 == pytest.approx(p.rotor_inertia_kg_m2, rel=1e-14)


def test_joint_and_geom_types_friction_and_contact_are_explicit(exported: ET.Element) -> None:
    """Free chassis, wheel hinges about +y; cylinder wheels of radius r and half-width w/2 with
    friction mu and the scenario's solref/solimp; a frictionless caster whose bottom touches the
    floor (centre CASTER_RADIUS_M above it, the chassis frame at wheel-centre height r);
    visual geoms that neither collide nor weigh."""
    r = PARAMETERS["wheel_radius_m"]
    joints = {j.get("name"): j for j in exported.iter("joint")}
    assert set(joints) == {"free", "wheel_left", "wheel_right"}
    assert joints["free"].get("type") == "free"
    for side in ("left", "right"):
        joint = joints[f"wheel_{side}"]
        assert joint.get("type") == "hinge" and numbers(joint, "axis") == [0.0, 1.0, 0.0]
        assert joint.get("limited") == "false"
        geom = named(exported, "geom", f"wheel_{side}")
        assert geom.get("type") == "cylinder"
        assert numbers(geom, "size")[:2] == pytest.approx([r, WHEEL_WIDTH_M / 2], rel=1e-15)
        half = math.sqrt(0.5)  # a quarter turn about x takes the cylinder's axis z to y
        assert numbers(geom, "quat") == pytest.approx([half, half, 0.0, 0.0], rel=1e-15)
        # sliding mu; torsional and rolling at the options' defaults, MuJoCo's 0.005 and 1e-4
        # (they act only with condim 4 or 6)
        assert numbers(geom, "friction") == [MU, 0.005, 0.0001]
        assert geom.get("condim") == "3" and geom.get("priority") == "1"
        assert numbers(geom, "solref") == list(SOLREF)
        assert numbers(geom, "solimp") == list(SOLIMP)
        assert geom.get("contype") == "1" and geom.get("conaffinity") == "1"
    caster = named(exported, "geom", "caster1")
    assert caster.get("type") == "sphere" and numbers(caster, "size")[0] == CASTER_RADIUS_M
    assert numbers(caster, "friction") == [0.0, 0.0, 0.0] and caster.get("condim") == "1"
    assert numbers(caster, "pos")[2] == pytest.approx(CASTER_RADIUS_M - r, rel=1e-15)
    for name in ("body_shape", "nose"):
        geom = named(exported, "geom", name)
        assert geom.get("type") == "box" and numbers(geom, "mass") == [0.0]
        assert geom.get("contype") == "0" and geom.get("conaffinity") == "0"
    floor = named(exported, "geom", "floor")
    assert floor.get("type") == "plane" and numbers(floor, "friction")[0] == MU


def test_motors_and_options_are_explicit(exported: ET.Element) -> None:
    """MuJoCo's dcmotor keeps (R, k) as its gains and the winding's electrical time constant
    L / R as its dynamics; B is the actuator's damping; the control (volts) is unlimited."""
    p = PARAMETERS
    for side in ("left", "right"):
        motor = named(exported, "general", f"motor_{side}")
        assert motor.get("joint") == f"wheel_{side}"
        for kind in ("dyntype", "gaintype", "biastype"):
            assert motor.get(kind) == "dcmotor", kind
        assert numbers(motor, "gainprm")[:2] == [p["resistance_ohm"], p["motor_constant_Nm_per_A"]]
        assert numbers(motor, "dynprm")[0] == pytest.approx(
            p["inductance_H"] / p["resistance_ohm"], rel=1e-15
        )
        assert numbers(motor, "damping")[0] == p["viscous_friction_Nm_s_per_rad"]
        assert numbers(motor, "gear")[0] == 1.0
        assert motor.get("ctrllimited") == "false" and motor.get("forcelimited") == "false"
    option = exported.find("option")
    assert option is not None
    assert numbers(option, "timestep") == [TIMESTEP_S]
    assert numbers(option, "gravity") == [0.0, 0.0, -p["gravity_m_s2"]]
    assert numbers(option, "impratio") == [IMPRATIO]
    assert option.get("cone") == "elliptic" and option.get("integrator") == "implicitfast"


# fmt: off
OPTION_SETS = [
    MujocoOptions(),
    MujocoOptions(variant="free", casters=2),
    MujocoOptions(variant="free", casters=1, wheel_geometry="cylinder", solref=SOLREF,
                  solimp=SOLIMP, timestep_s=TIMESTEP_S, impratio=IMPRATIO, integrator="rk4",
                  noslip_iterations=3, noslip_tolerance=1e-9),
    MujocoOptions(cone="pyramidal", wheel_geometry="capsule", condim=6,
                  torsional_friction_m=0.02, rolling_friction_m=0.003, solver="pgs",
                  iterations=7, ls_iterations=3, integrator="euler", timestep_s=0.002),
    MujocoOptions(variant="free", wheel_geometry="ellipsoid", condim=4, solver="cg"),
]
# fmt: on


@pytest.mark.parametrize("options", OPTION_SETS,
                         ids=["planar", "free2", "free1_cylinder", "pyramidal_capsule_condim6",
                              "free2_ellipsoid_condim4_cg"])  # fmt: skip
def test_mujoco_loads_the_export_to_the_twins_model(options: MujocoOptions) -> None:
    """Every array of the compiled model (masses, inertias, friction, solref/solimp, dof
    armature and damping, actuator parameters, names...) and every option is the same."""
    parameters = RobotParameters(friction_coefficient=MU, **PARAMETERS)
    twin = build_model(parameters, options)
    loaded = mujoco.MjModel.from_xml_string(export_xml(parameters, options))
    arrays = [n for n in dir(twin) if isinstance(getattr(twin, n), np.ndarray)]
    for required in ("body_mass", "body_inertia", "geom_friction", "geom_solref", "geom_solimp",
                     "geom_type", "jnt_type", "dof_armature", "dof_damping", "actuator_gainprm",
                     "actuator_dynprm", "actuator_biasprm", "actuator_damping",
                     "actuator_armature"):  # fmt: skip
        assert required in arrays, required
    for name in arrays:
        ours, theirs = getattr(twin, name), getattr(loaded, name)
        assert ours.shape == theirs.shape, name
        assert np.array_equal(ours, theirs, equal_nan=ours.dtype.kind == "f"), name
    for name in ("timestep", "gravity", "integrator", "cone", "impratio", "noslip_iterations",
                 "noslip_tolerance", "solver", "iterations", "ls_iterations",
                 "tolerance"):  # fmt: skip
        assert np.array_equal(getattr(twin.opt, name), getattr(loaded.opt, name)), name


def test_classes_the_writer_does_not_resolve_are_refused() -> None:
    """A site with a class would lose its class values: refused rather than written wrong."""
    spec = mujoco.MjSpec.from_string(
        '<mujoco><default><default class="s"><site size="0.3"/></default></default>'
        '<worldbody><body><geom size="1"/><site class="s"/></body></worldbody></mujoco>'
    )
    with pytest.raises(ValueError, match="site"):
        explicit_xml(spec)


def test_the_robot_file_itself_round_trips(tmp_path: Path) -> None:
    """robot.xml's own classes (wheel, caster, visual, motor) resolve for any spec built on it."""
    spec = mujoco.MjSpec.from_file(robot_xml_path())
    text = explicit_xml(spec)
    assert 'class="' not in text and "<default" not in text
    out = tmp_path / "robot_explicit.xml"
    out.write_text(text)
    original = mujoco.MjModel.from_xml_path(robot_xml_path())
    loaded = mujoco.MjModel.from_xml_path(str(out))
    for name in ("body_mass", "geom_friction", "geom_type", "actuator_gainprm", "dof_armature"):
        assert np.array_equal(getattr(original, name), getattr(loaded, name)), name
