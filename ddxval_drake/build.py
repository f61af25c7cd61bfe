"""Build the Drake twin for any parameter set: a MultibodyPlant in code, DC motors as a system.

The plant is built from ``RobotParameters`` directly (not parsed from the MuJoCo twin's MJCF,
whose ``dcmotor`` actuators, armature, damping and contact settings Drake's parser drops):

- a massless ``lift`` body on a vertical prismatic joint ``z`` (the chassis height), and the
  chassis on a ``PlanarJoint`` (x, y, yaw) on it: the MuJoCo twin's ``planar`` variant (slides
  x, y, z and a yaw hinge; no roll or pitch, so each wheel carries m g / 2);
- two wheels on revolute joints about the chassis' y axis at y = +l (left, wheel 1) and -l
  (right, wheel 2), with the motor's viscous friction B as joint damping, and each joint's
  actuator carrying the rotor's inertia (J minus the wheel body's own spin inertia) as
  reflected inertia (gear ratio 1);
- a sphere of radius r on each wheel and a half-space floor, compliant point contact
  (hydroelastic off) of stiffness k and Hunt & Crossley dissipation d, friction mu.

Masses are booked as in the paper: total mass m, total yaw inertia Iz about the centre of mass
(the axle midpoint, where the chassis frame sits), total spin inertia J per wheel.

The motors are one discrete ``LinearSystem`` with the plant's period dt: its state is the two
currents, updated by the exact zero-order-hold solution of L di/dt = U - R i - k w over one step
with U and w held, i+ = a i + (1 - a) (U - k w) / R, a = exp(-R dt / L); its output, the torques
k i, drives the plant's actuation input; its inputs are the voltages (a ``TrajectorySource``)
and the plant's state (for w). Everything steps in C++: no Python runs per step. The plant's
update is an unrestricted one (it samples its results for its output ports), which Drake's
simulator applies before the discrete ones of the same time, so the w the motors hold is the
one the plant's step just produced: the plant steps with the currents of the step's start and
the motors with the wheel speeds of its end (``sap`` replicates both, and its tests show it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import AddContactMaterial, HalfSpace, ProximityProperties, Sphere
from pydrake.math import RigidTransform
from pydrake.multibody.plant import (
    AddMultibodyPlantSceneGraph,
    ContactModel,
    CoulombFriction,
    DiscreteContactApproximation,
    MultibodyPlant,
)
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    PlanarJoint,
    PrismaticJoint,
    RevoluteJoint,
    RigidBody,
    RotationalInertia,
    SpatialInertia,
)
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LinearSystem, Multiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ddxval.errors import ParameterError
from ddxval.parameters import RobotParameters
from ddxval_drake.options import DrakeOptions

WHEEL_MASS_FRACTION = 0.04
"""Each wheel body's share of the total mass m (a thin disc; the rest is the chassis)."""
WHEEL_WIDTH_M = 0.02
"""Wheel disc width, m (sets the disc's diameter inertia only; the contact is a sphere)."""
WHEELS = ("left", "right")
"""Wheel 1 is the left wheel (y = +l), wheel 2 the right (y = -l)."""

_APPROXIMATIONS = {
    "lagged": DiscreteContactApproximation.kLagged,
    "similar": DiscreteContactApproximation.kSimilar,
}


@dataclass(frozen=True)
class MassSplit:
    """How m, Iz and J are split between the Drake bodies and rotors, SI units."""

    wheel_mass_kg: float
    wheel_spin_inertia_kg_m2: float
    wheel_diameter_inertia_kg_m2: float
    rotor_inertia_kg_m2: float
    chassis_mass_kg: float
    chassis_yaw_inertia_kg_m2: float


def mass_split(parameters: RobotParameters) -> MassSplit:
    """Chassis, wheel discs and rotors with total mass m, yaw inertia Iz and spin inertia J.

    Yaw inertia about the axle midpoint: Iz = I_c + 2 (I_wd + m_w l^2), solved for I_c.
    """
    p = parameters
    m_w = WHEEL_MASS_FRACTION * p.mass_kg
    r = p.wheel_radius_m
    spin = 0.5 * m_w * r * r
    diameter = m_w * (3.0 * r * r + WHEEL_WIDTH_M**2) / 12.0
    rotor = p.rotor_inertia_kg_m2 - spin
    if rotor <= 0.0:
        allowed = f"> the wheel disc's own spin inertia {spin:.6g} kg m^2"
        raise ParameterError("rotor_inertia_kg_m2", p.rotor_inertia_kg_m2, allowed, "drake")
    yaw = p.yaw_inertia_kg_m2 - 2.0 * (diameter + m_w * p.half_axle_m**2)
    if yaw <= 0.0:
        allowed = f"> {p.yaw_inertia_kg_m2 - yaw:.6g} kg m^2, the wheels' share"
        raise ParameterError("yaw_inertia_kg_m2", p.yaw_inertia_kg_m2, allowed, "drake")
    return MassSplit(m_w, spin, diameter, rotor, p.mass_kg - 2.0 * m_w, yaw)


@dataclass
class Twin:
    """The built diagram and the handles a run needs (not shared between threads)."""

    diagram: Diagram
    plant: MultibodyPlant
    motors: LinearSystem
    voltages: TrajectorySource
    parameters: RobotParameters
    options: DrakeOptions


def motor_matrices(
    parameters: RobotParameters, time_step_s: float, wheel_velocity_rows: tuple[int, int], nx: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C, D) of the two motors' discrete current update (module docstring).

    Input: (U1, U2, plant state of size ``nx``); the wheel speeds are the plant state's rows
    ``wheel_velocity_rows``. Output: the torques (k i1, k i2).
    """
    p = parameters
    a = math.exp(-p.resistance_ohm * time_step_s / p.inductance_H)
    b = (1.0 - a) / p.resistance_ohm
    k = p.motor_constant_Nm_per_A
    A = a * np.eye(2)
    B = np.zeros((2, 2 + nx))
    for n, row in enumerate(wheel_velocity_rows):
        B[n, n] = b
        B[n, 2 + row] = -b * k
    return A, B, k * np.eye(2), np.zeros((2, 2 + nx))


def _contact_properties(parameters: RobotParameters, options: DrakeOptions) -> ProximityProperties:
    """Each geometry gets stiffness 2 k: Drake combines two in series, 2k 2k / (4k) = k."""
    properties = ProximityProperties()
    mu = parameters.friction_coefficient
    AddContactMaterial(
        dissipation=options.hunt_crossley_dissipation_s_m,
        point_stiffness=2.0 * options.point_contact_stiffness_N_m,
        friction=CoulombFriction(mu, mu),
        properties=properties,
    )
    return properties


def add_plant(
    builder: DiagramBuilder, parameters: RobotParameters, options: DrakeOptions
) -> MultibodyPlant:
    """The robot's plant and its scene graph in ``builder``, finalised (module docstring)."""
    p = parameters
    plant, _ = AddMultibodyPlantSceneGraph(builder, options.time_step_s)
    plant.set_contact_model(ContactModel.kPoint)
    plant.set_discrete_contact_approximation(_APPROXIMATIONS[options.contact_approximation])
    plant.set_stiction_tolerance(options.stiction_tolerance_m_s)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -p.gravity_m_s2])
    masses = mass_split(p)
    chassis = _add_chassis(plant, masses)
    properties = _contact_properties(p, options)
    for side, sign in zip(WHEELS, (1.0, -1.0), strict=True):
        _add_wheel(plant, chassis, side, sign * p.half_axle_m, p, masses, properties)
    plant.RegisterCollisionGeometry(
        plant.world_body(),
        HalfSpace.MakePose([0.0, 0.0, 1.0], [0.0, 0.0, 0.0]),
        HalfSpace(),
        "floor",
        properties,
    )
    plant.Finalize()
    return plant


def build_twin(parameters: RobotParameters, options: DrakeOptions) -> Twin:
    """The plant, the motors and a voltage source wired into one diagram (module docstring)."""
    builder = DiagramBuilder()
    plant = add_plant(builder, parameters, options)
    motors, source = _add_motors(builder, plant, parameters, options.time_step_s)
    return Twin(builder.Build(), plant, motors, source, parameters, options)


def _add_chassis(plant: MultibodyPlant, masses: MassSplit) -> RigidBody:
    """The chassis on a massless lift: vertical prismatic ``z``, then ``planar`` (x, y, yaw).

    Its roll and pitch inertias are set equal to its yaw inertia; the planar joints give it no
    roll or pitch, so they never enter the dynamics.
    """
    lift = plant.AddRigidBody("lift", SpatialInertia.Zero())
    yaw = masses.chassis_yaw_inertia_kg_m2
    chassis = plant.AddRigidBody(
        "chassis",
        SpatialInertia.MakeFromCentralInertia(
            masses.chassis_mass_kg, [0.0, 0.0, 0.0], RotationalInertia(yaw, yaw, yaw)
        ),
    )
    plant.AddJoint(PrismaticJoint("z", plant.world_frame(), lift.body_frame(), [0.0, 0.0, 1.0]))
    plant.AddJoint(PlanarJoint("planar", lift.body_frame(), chassis.body_frame(), [0.0, 0.0, 0.0]))
    return chassis


def _add_wheel(
    plant: MultibodyPlant,
    chassis: RigidBody,
    side: str,
    y_m: float,
    parameters: RobotParameters,
    masses: MassSplit,
    properties: ProximityProperties,
) -> None:
    """One wheel disc at (0, y_m, 0) on a damped revolute joint, its motor's rotor and sphere."""
    p = parameters
    wheel = plant.AddRigidBody(
        f"wheel_{side}",
        SpatialInertia.MakeFromCentralInertia(
            masses.wheel_mass_kg,
            [0.0, 0.0, 0.0],
            RotationalInertia(
                masses.wheel_diameter_inertia_kg_m2,
                masses.wheel_spin_inertia_kg_m2,
                masses.wheel_diameter_inertia_kg_m2,
            ),
        ),
    )
    axle = plant.AddFrame(
        FixedOffsetFrame(f"axle_{side}", chassis.body_frame(), RigidTransform([0.0, y_m, 0.0]))
    )
    joint = plant.AddJoint(
        RevoluteJoint(
            f"wheel_{side}",
            axle,
            wheel.body_frame(),
            [0.0, 1.0, 0.0],
            p.viscous_friction_Nm_s_per_rad,
        )
    )
    actuator = plant.AddJointActuator(f"motor_{side}", joint)
    actuator.set_default_rotor_inertia(masses.rotor_inertia_kg_m2)
    actuator.set_default_gear_ratio(1.0)
    plant.RegisterCollisionGeometry(
        wheel, RigidTransform(), Sphere(p.wheel_radius_m), f"wheel_{side}", properties
    )


def _add_motors(
    builder: DiagramBuilder, plant: MultibodyPlant, parameters: RobotParameters, time_step_s: float
) -> tuple[LinearSystem, TrajectorySource]:
    """The motors' LinearSystem fed by the voltages and the plant's state, driving the plant."""
    nx = plant.num_multibody_states()
    rows = tuple(
        plant.num_positions() + plant.GetJointByName(f"wheel_{side}").velocity_start()
        for side in WHEELS
    )
    A, B, C, D = motor_matrices(parameters, time_step_s, rows, nx)  # type: ignore[arg-type]
    motors = builder.AddSystem(LinearSystem(A, B, C, D, time_step_s))
    motors.set_name("motors")
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial(np.zeros((2, 1)))))
    source.set_name("voltages")
    inputs = builder.AddSystem(Multiplexer([2, nx]))
    builder.Connect(source.get_output_port(), inputs.get_input_port(0))
    builder.Connect(plant.get_state_output_port(), inputs.get_input_port(1))
    builder.Connect(inputs.get_output_port(), motors.get_input_port())
    builder.Connect(motors.get_output_port(), plant.get_actuation_input_port())
    return motors, source
