"""Build the MuJoCo twin for any parameter set: robot.xml edited through MjSpec.

``robot.xml`` holds the structure (bodies, joints, motors, contact sensors) at the paper's
numbers; :func:`build_spec` overwrites every physical number from ``RobotParameters`` and every
numerical option from ``MujocoOptions``, and swaps the planar chassis joints for a free joint and
casters when asked. :func:`mass_properties` does the bookkeeping that makes the twin the same
machine as the paper's: total mass m, total yaw inertia Iz about the centre of mass (wheels
included) and total wheel spin inertia J (rotor armature plus the wheel body's own).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco

from ddxval.errors import ParameterError
from ddxval.mjcf.explicit import explicit_xml
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import RobotParameters

WHEEL_MASS_FRACTION = 0.04
"""Each wheel body's share of the total mass m (0.2 kg of the paper's 5 kg)."""
WHEEL_WIDTH_M = 0.02
"""Wheel (disc or cylinder) width, m; sets the disc inertia and the cylinder's contact line."""
CHASSIS_TILT_INERTIA_RATIO = 0.6
"""Chassis roll and pitch inertia as a fraction of its yaw inertia (a flat plate)."""
CASTER_RADIUS_M = 0.02
"""Radius of the frictionless caster spheres (free variant), m."""
CASTER_OFFSETS_M: dict[int, tuple[float, ...]] = {2: (0.12, -0.12), 1: (0.2,)}
"""Caster positions along the chassis x axis (forward), m, by number of casters."""
CM_OFFSET_M: dict[int, float] = {2: 0.0, 1: 0.1}
"""Robot centre of mass ahead of the axle midpoint, m, free variant by number of casters.

Two casters fore and aft support the chassis with the CM on the axle, as in the paper. One
caster needs the CM ahead of the axle (here half-way to the caster, which then carries m g / 2):
otherwise the motors' reaction torque tips the chassis backwards.
"""

_INTEGRATORS: dict[str, mujoco.mjtIntegrator] = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
}
_CONES: dict[str, mujoco.mjtCone] = {
    "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC,
    "pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL,
}
_SOLVERS: dict[str, mujoco.mjtSolver] = {
    "newton": mujoco.mjtSolver.mjSOL_NEWTON,
    "cg": mujoco.mjtSolver.mjSOL_CG,
    "pgs": mujoco.mjtSolver.mjSOL_PGS,
}
_PLANAR_JOINTS = ("x", "y", "z", "yaw")
WHEELS = ("left", "right")
"""Wheel 1 is the left wheel (y = +l), wheel 2 the right (y = -l)."""


@dataclass(frozen=True)
class MassProperties:
    """How m, Iz and J are split between the MuJoCo bodies, SI units.

    Attributes:
        wheel_mass_kg: mass of each wheel body.
        wheel_spin_inertia_kg_m2: each wheel body's inertia about its axle, m_w r^2 / 2.
        wheel_diameter_inertia_kg_m2: each wheel body's inertia about a diameter,
            m_w (3 r^2 + w^2) / 12.
        armature_kg_m2: motor armature, J minus the wheel spin inertia.
        chassis_mass_kg: m - 2 m_w.
        chassis_com_x_m: chassis centre of mass ahead of the axle midpoint.
        chassis_inertia_kg_m2: chassis principal inertia (roll, pitch, yaw) about its own CM.
        cm_offset_m: the whole robot's centre of mass ahead of the axle midpoint.
    """

    wheel_mass_kg: float
    wheel_spin_inertia_kg_m2: float
    wheel_diameter_inertia_kg_m2: float
    armature_kg_m2: float
    chassis_mass_kg: float
    chassis_com_x_m: float
    chassis_inertia_kg_m2: tuple[float, float, float]
    cm_offset_m: float


def mass_properties(parameters: RobotParameters, cm_offset_m: float = 0.0) -> MassProperties:
    """Split m, Iz and J between chassis, wheels and rotors, with the robot CM at ``cm_offset_m``.

    Yaw inertia about the robot CM (at x = d on the axle's normal, wheels at (0, +-l)):
    Iz = I_c + m_c (x_c - d)^2 + 2 (I_wd + m_w (l^2 + d^2)), solved for the chassis' own I_c.
    """
    p = parameters
    m_w = WHEEL_MASS_FRACTION * p.mass_kg
    r = p.wheel_radius_m
    spin = 0.5 * m_w * r * r
    diameter = m_w * (3.0 * r * r + WHEEL_WIDTH_M**2) / 12.0
    armature = p.rotor_inertia_kg_m2 - spin
    if armature <= 0.0:
        raise ParameterError(
            "rotor_inertia_kg_m2",
            p.rotor_inertia_kg_m2,
            f"> the wheel body's own spin inertia {spin:.6g} kg m^2",
        )
    m_c = p.mass_kg - 2.0 * m_w
    x_c = p.mass_kg * cm_offset_m / m_c
    d = cm_offset_m
    yaw = (
        p.yaw_inertia_kg_m2
        - m_c * (x_c - d) ** 2
        - 2.0 * (diameter + m_w * (p.half_axle_m**2 + d * d))
    )
    if yaw <= 0.0:
        wheels = p.yaw_inertia_kg_m2 - yaw
        raise ParameterError(
            "yaw_inertia_kg_m2",
            p.yaw_inertia_kg_m2,
            f"> {wheels:.6g} kg m^2, the wheels' share about the centre of mass",
        )
    tilt = CHASSIS_TILT_INERTIA_RATIO * yaw
    return MassProperties(
        wheel_mass_kg=m_w,
        wheel_spin_inertia_kg_m2=spin,
        wheel_diameter_inertia_kg_m2=diameter,
        armature_kg_m2=armature,
        chassis_mass_kg=m_c,
        chassis_com_x_m=x_c,
        chassis_inertia_kg_m2=(tilt, tilt, yaw),
        cm_offset_m=cm_offset_m,
    )


def robot_xml_path() -> str:
    """Path of the standalone model file ``mjcf/robot.xml``."""
    return str(Path(__file__).with_name("robot.xml"))


def build_spec(parameters: RobotParameters, options: MujocoOptions) -> mujoco.MjSpec:
    """robot.xml with the given parameters and options written in, not yet compiled."""
    p = parameters
    spec = mujoco.MjSpec.from_file(robot_xml_path())
    cm_offset = CM_OFFSET_M[options.casters] if options.variant == "free" else 0.0
    masses = mass_properties(p, cm_offset)

    write_options(spec, options)
    spec.option.gravity = [0.0, 0.0, -p.gravity_m_s2]

    chassis = spec.body("chassis")
    chassis.pos = [0.0, 0.0, p.wheel_radius_m]
    chassis.mass = masses.chassis_mass_kg
    chassis.ipos = [masses.chassis_com_x_m, 0.0, 0.0]
    chassis.inertia = list(masses.chassis_inertia_kg_m2)

    spec.geom("floor").friction = [p.friction_coefficient, 0.0, 0.0]
    for side, sign in zip(WHEELS, (1.0, -1.0), strict=True):
        body = spec.body(f"wheel_{side}")
        body.pos = [0.0, sign * p.half_axle_m, 0.0]
        body.mass = masses.wheel_mass_kg
        body.inertia = [
            masses.wheel_diameter_inertia_kg_m2,
            masses.wheel_spin_inertia_kg_m2,
            masses.wheel_diameter_inertia_kg_m2,
        ]
        _set_wheel_geom(spec.geom(f"wheel_{side}"), p, options)
        motor = spec.actuator(f"motor_{side}")
        k = p.motor_constant_Nm_per_A
        motor.set_to_dcmotor(
            motorconst=[k, k], resistance=p.resistance_ohm, inductance=[p.inductance_H, 0.0]
        )
        motor.damping = [p.viscous_friction_Nm_s_per_rad, 0.0, 0.0]
        motor.armature = masses.armature_kg_m2

    if options.variant == "free":
        _make_free(spec, chassis, p, options)
    return spec


def write_options(spec: mujoco.MjSpec, options: MujocoOptions) -> None:
    """The twin's numerical options into a model's ``<option>``: time step, integrator, cone,
    solver and its caps, impratio, noslip and its tolerance, tolerance."""
    spec.option.timestep = options.timestep_s
    spec.option.integrator = _INTEGRATORS[options.integrator]
    spec.option.cone = _CONES[options.cone]
    spec.option.solver = _SOLVERS[options.solver]
    spec.option.iterations = options.iterations
    spec.option.ls_iterations = options.ls_iterations
    spec.option.impratio = options.impratio
    spec.option.noslip_iterations = options.noslip_iterations
    spec.option.noslip_tolerance = options.noslip_tolerance
    spec.option.tolerance = options.tolerance


def build_model(parameters: RobotParameters, options: MujocoOptions) -> mujoco.MjModel:
    """The compiled MuJoCo twin for one parameter set (mu included) and one set of options."""
    return build_spec(parameters, options).compile()


def _set_wheel_geom(
    geom: mujoco.MjsGeom, parameters: RobotParameters, options: MujocoOptions
) -> None:
    """Wheel collision shape, friction and softness.

    A sphere touches the floor at one point: no scrub torque, the paper's point contact; so does
    an ellipsoid of semi-axes (r, w/2, r), its lowest point found by MuJoCo's convex collision.
    A cylinder (axis along y) touches along a line of width WHEEL_WIDTH_M, which MuJoCo's
    plane-cylinder collision represents by the line's two end points; a capsule of radius r and
    half-length w/2 touches at the same two points (its end spheres'). Turning twists the pair
    of points about the wheel and their friction resists it (scrub torque). ``condim`` and the
    wheel's three friction coefficients (sliding, torsional, rolling) are the contact's, the
    wheel having the higher priority.
    """
    r = parameters.wheel_radius_m
    half_width = WHEEL_WIDTH_M / 2.0
    axis_z_to_y = [math.sqrt(0.5), math.sqrt(0.5), 0.0, 0.0]
    if options.wheel_geometry == "sphere":
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = [r, 0.0, 0.0]
    elif options.wheel_geometry == "ellipsoid":
        geom.type = mujoco.mjtGeom.mjGEOM_ELLIPSOID
        geom.size = [r, half_width, r]
    else:
        kind = "CYLINDER" if options.wheel_geometry == "cylinder" else "CAPSULE"
        geom.type = getattr(mujoco.mjtGeom, f"mjGEOM_{kind}")
        geom.size = [r, half_width, 0.0]
        geom.quat = axis_z_to_y
    geom.condim = options.condim
    geom.friction = [
        parameters.friction_coefficient, options.torsional_friction_m, options.rolling_friction_m
    ]
    geom.solref = list(options.solref)
    geom.solimp = list(options.solimp)


def _make_free(
    spec: mujoco.MjSpec,
    chassis: mujoco.MjsBody,
    parameters: RobotParameters,
    options: MujocoOptions,
) -> None:
    """Replace the planar slides and yaw hinge by a free joint; add frictionless casters."""
    for name in _PLANAR_JOINTS:
        spec.delete(spec.joint(name))
    chassis.add_freejoint(name="free")
    caster_class = spec.find_default("caster")
    height = CASTER_RADIUS_M - parameters.wheel_radius_m  # caster bottom on the floor
    for index, x in enumerate(CASTER_OFFSETS_M[options.casters]):
        chassis.add_geom(
            name=f"caster{index + 1}",
            default=caster_class,
            type=mujoco.mjtGeom.mjGEOM_SPHERE,
            size=[CASTER_RADIUS_M, 0.0, 0.0],
            pos=[x, 0.0, height],
            solref=list(options.solref),
            solimp=list(options.solimp),
        )


def export_xml(parameters: RobotParameters, options: MujocoOptions) -> str:
    """The MJCF text of the exact model the twin runs, every default class written out.

    Other MJCF readers need not implement MuJoCo's classes to read it (``mjcf/explicit.py``).
    """
    return explicit_xml(build_spec(parameters, options))
