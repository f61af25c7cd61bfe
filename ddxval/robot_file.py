"""A two-wheel differential-drive robot as its own model describes it: the robot file.

``ddxval import-mjcf`` reads a user's MJCF into a ``Robot`` (``ddxval.mjcf.importer``) and writes
it as a robot file (TOML, ``ddxval.compare.inputs.robot_toml``): every number the reference
needs, in SI units, in the robot's own frame:

- origin at the axle midpoint (half-way between the two wheel centres), x forward (the way both
  wheels drive the robot when their actuators push positive), y to the left, z up (the floor's
  normal);
- both wheels alike (the reference's two motor-and-wheel parts share one parameter set), the
  left one at y = +l, the right one at y = -l;
- the chassis' mass, centre of mass and inertia (about its centre of mass) are those of every
  body rigidly joined to it; each wheel's are its own bodies' (the rotor's inertia, reflected
  through the gear, is the actuator's armature).

``Robot.parameters`` reduces it to the paper's eleven numbers (``RobotParameters``) where that
reduction is exact: a DC motor drive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from ddxval.checks import check_one_of
from ddxval.errors import ParameterError
from ddxval.parameters import PAPER_PARAMETERS, RobotParameters

ActuatorKind = Literal["dcmotor", "motor", "velocity"]
ACTUATOR_KINDS: tuple[str, ...] = get_args(ActuatorKind)
WheelShape = Literal["sphere", "cylinder", "capsule", "ellipsoid"]
WHEEL_SHAPES: tuple[str, ...] = get_args(WheelShape)
ChassisJoint = Literal["free", "planar"]
CHASSIS_JOINTS: tuple[str, ...] = get_args(ChassisJoint)
CasterKind = Literal["support", "ball"]
CASTER_KINDS: tuple[str, ...] = get_args(CasterKind)
COMMAND_UNITS: dict[str, str] = {"dcmotor": "V", "motor": "N m", "velocity": "rad/s"}
"""The unit of each actuator kind's control: a voltage, a torque before the gear, a speed."""

Vector3 = tuple[float, float, float]
Matrix3 = tuple[Vector3, Vector3, Vector3]


def _finite(where: str, name: str, value: object, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ParameterError(name, value, "a finite number" + (" > 0" if positive else ""), where)
    if positive and value <= 0:
        raise ParameterError(name, value, "a finite number > 0", where)
    return float(value)


def _non_negative(where: str, name: str, value: object) -> float:
    number = _finite(where, name, value)
    if number < 0:
        raise ParameterError(name, value, "a finite number >= 0", where)
    return number


def _range(where: str, name: str, value: object) -> tuple[float, float] | None:
    if value is None:
        return None
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ParameterError(name, value, "two numbers (low, high), or none", where)
    low, high = (_finite(where, name, v) for v in value)
    if not low < high:
        raise ParameterError(name, value, "low < high", where)
    return low, high


def _vector(where: str, name: str, value: object) -> Vector3:
    if not isinstance(value, (tuple, list)) or len(value) != 3:
        raise ParameterError(name, value, "three numbers (x, y, z)", where)
    x, y, z = (_finite(where, name, v) for v in value)
    return x, y, z


@dataclass(frozen=True)
class Actuator:
    """Each wheel's actuator, in MuJoCo's terms: its force is gain x u + bias, u its control
    clamped to ``control_range``, the force clamped to ``force_range``, and the wheel joint
    feels gear x force.

    Attributes:
        kind: ``dcmotor`` (u a voltage: MuJoCo's DC motor, current i with L di/dt = u - R i -
            k gear w, force k i), ``motor`` (u a torque before the gear: force = gain u) or
            ``velocity`` (u a wheel speed: force = gain u - damping_gain gear w; MuJoCo's
            velocity servo has gain = damping_gain = kv).
        gear: the joint transmission's gear ratio.
        resistance_ohm, motor_constant_Nm_per_A, inductance_H: the DC motor's R, k, L.
        gain: the control's gain (motor, velocity), N m per control unit.
        damping_gain_Nm_s_per_rad: the velocity servo's kv on the actuator's velocity gear w.
        control_range: MuJoCo's ctrlrange where ctrllimited, else None.
        force_range: MuJoCo's forcerange where forcelimited, else None.
        armature_kg_m2: rotor inertia at the wheel joint (the joint's armature plus the
            actuator's, times gear^2).
        damping_Nm_s_per_rad: viscous friction at the wheel joint (the joint's damping plus
            the actuator's, times gear^2).
    """

    kind: ActuatorKind
    gear: float = 1.0
    resistance_ohm: float = 0.0
    motor_constant_Nm_per_A: float = 0.0
    inductance_H: float = 0.0
    gain: float = 0.0
    damping_gain_Nm_s_per_rad: float = 0.0
    control_range: tuple[float, float] | None = None
    force_range: tuple[float, float] | None = None
    armature_kg_m2: float = 0.0
    damping_Nm_s_per_rad: float = 0.0

    def __post_init__(self) -> None:
        where = "actuator"
        check_one_of(where, "kind", self.kind, ACTUATOR_KINDS)
        gear = _finite(where, "gear", self.gear)
        if gear == 0.0:
            raise ParameterError("gear", self.gear, "a finite number other than 0", where)
        object.__setattr__(self, "gear", gear)
        for name in ("resistance_ohm", "motor_constant_Nm_per_A", "inductance_H", "gain",
                     "damping_gain_Nm_s_per_rad", "armature_kg_m2", "damping_Nm_s_per_rad"):
            object.__setattr__(self, name, _non_negative(where, name, getattr(self, name)))
        needed = {"dcmotor": ("resistance_ohm", "motor_constant_Nm_per_A"), "motor": ("gain",),
                  "velocity": ("gain", "damping_gain_Nm_s_per_rad")}[self.kind]  # fmt: skip
        for name in needed:
            if getattr(self, name) <= 0.0:
                raise ParameterError(name, getattr(self, name), f"> 0 for a {self.kind}", where)
        for name in ("control_range", "force_range"):
            object.__setattr__(self, name, _range(where, name, getattr(self, name)))

    @property
    def command_unit(self) -> str:
        """The unit of this actuator's control (``COMMAND_UNITS``)."""
        return COMMAND_UNITS[self.kind]


@dataclass(frozen=True)
class Wheel:
    """Each wheel: its collision shape and its own body's mass and inertia.

    Attributes:
        shape: the collision geom's type.
        radius_m: its rolling radius (sphere, cylinder and capsule radius; the ellipsoid's two
            equal semi-axes across the axle).
        width_m: the span of its floor contact along the axle (cylinder: its length; capsule:
            its segment's, between its end spheres; ellipsoid: twice its semi-axis along the
            axle; sphere: 0).
        mass_kg: the wheel body's mass (with bodies rigidly joined to it).
        spin_inertia_kg_m2: about the axle.
        diameter_inertia_kg_m2: about a horizontal diameter across the axle.
    """

    shape: WheelShape
    radius_m: float
    width_m: float
    mass_kg: float
    spin_inertia_kg_m2: float
    diameter_inertia_kg_m2: float

    def __post_init__(self) -> None:
        where = "wheel"
        check_one_of(where, "shape", self.shape, WHEEL_SHAPES)
        object.__setattr__(self, "radius_m", _finite(where, "radius_m", self.radius_m,
                                                     positive=True))  # fmt: skip
        for name in ("width_m", "mass_kg", "spin_inertia_kg_m2", "diameter_inertia_kg_m2"):
            object.__setattr__(self, name, _non_negative(where, name, getattr(self, name)))


@dataclass(frozen=True)
class Caster:
    """A passive support of the chassis.

    Attributes:
        kind: ``support`` (a frictionless sphere geom on the chassis itself) or ``ball`` (a
            sphere on a ball joint, rolling freely in any direction).
        position_m: its sphere's centre in the robot frame.
        radius_m: its sphere's radius.
        mass_kg: the ball's own mass (0 for a support geom, part of the chassis).
        inertia_kg_m2: the ball's own inertia about its centre (0 for a support geom).
        friction_coefficient: the sliding friction of a ball's contact with the floor, as
            MuJoCo combines the two geoms' (> 0; a support geom's contact is frictionless: 0).
            On MuJoCo's pyramidal cone it sets the ball's normal regulariser, and so its sink.
    """

    kind: CasterKind
    position_m: Vector3
    radius_m: float
    mass_kg: float = 0.0
    inertia_kg_m2: float = 0.0
    friction_coefficient: float = 0.0

    def __post_init__(self) -> None:
        where = "caster"
        check_one_of(where, "kind", self.kind, CASTER_KINDS)
        object.__setattr__(self, "position_m", _vector(where, "position_m", self.position_m))
        object.__setattr__(self, "radius_m", _finite(where, "radius_m", self.radius_m,
                                                     positive=True))  # fmt: skip
        for name in ("mass_kg", "inertia_kg_m2", "friction_coefficient"):
            object.__setattr__(self, name, _non_negative(where, name, getattr(self, name)))
        mu = self.friction_coefficient
        if self.kind == "support" and mu != 0.0:
            raise ParameterError("friction_coefficient", mu, "0 for a support caster (a "
                                 "frictionless contact)", where)  # fmt: skip
        if self.kind == "ball" and mu == 0.0:
            raise ParameterError("friction_coefficient", mu, "> 0 for a ball caster (it rolls "
                                 "on its contact's friction)", where)  # fmt: skip


@dataclass(frozen=True)
class Contact:
    """The wheel-floor contact as MuJoCo combines the two geoms' settings (priority, condim by
    maximum, friction by maximum, solref and solimp mixed by solmix).

    Attributes:
        friction: (sliding, torsional m, rolling m).
        condim: 1, 3, 4 or 6.
        solref: (timeconst_s, dampratio).
        solimp: (dmin, dmax, width_m, midpoint, power).
    """

    friction: Vector3
    condim: int
    solref: tuple[float, float]
    solimp: tuple[float, float, float, float, float]

    def __post_init__(self) -> None:
        where = "contact"
        friction = _vector(where, "friction", self.friction)
        if min(friction) < 0:
            raise ParameterError("friction", self.friction, "three numbers >= 0", where)
        object.__setattr__(self, "friction", friction)
        if self.condim not in (1, 3, 4, 6) or isinstance(self.condim, bool):
            raise ParameterError("condim", self.condim, "1, 3, 4 or 6", where)
        if not isinstance(self.solref, (tuple, list)) or len(self.solref) != 2:
            raise ParameterError("solref", self.solref, "two numbers", where)
        if not isinstance(self.solimp, (tuple, list)) or len(self.solimp) != 5:
            raise ParameterError("solimp", self.solimp, "five numbers", where)
        object.__setattr__(self, "solref", tuple(_finite(where, "solref", v)
                                                 for v in self.solref))  # fmt: skip
        object.__setattr__(self, "solimp", tuple(_finite(where, "solimp", v)
                                                 for v in self.solimp))  # fmt: skip


@dataclass(frozen=True)
class Robot:
    """A two-wheel differential drive, in its own frame (module docstring).

    Attributes:
        name: the model's name.
        chassis_joint: ``free`` (a free joint) or ``planar`` (slides x, y, z and a yaw hinge).
        chassis_mass_kg: the chassis' mass (every body rigidly joined to it, casters' support
            geoms included, ball casters' own bodies not).
        chassis_centre_of_mass_m: its centre of mass.
        chassis_inertia_kg_m2: its inertia about its centre of mass, in the robot's axes.
        half_track_m: l, half the distance between the wheel centres.
        wheel: both wheels' shape, mass and inertia.
        actuator: both wheels' actuators.
        left_direction, right_direction: +1 where a positive control drives that wheel forward,
            -1 where the file's axis or gear makes it drive backward.
        contact: the wheel-floor contact.
        casters: the chassis' passive supports.
        gravity_m_s2: g.
        mujoco: the file's MuJoCo options, by the twin's option names (``MujocoOptions``).
        source: the MJCF file it was read from ("" for none).
    """

    name: str
    chassis_joint: ChassisJoint
    chassis_mass_kg: float
    chassis_centre_of_mass_m: Vector3
    chassis_inertia_kg_m2: Matrix3
    half_track_m: float
    wheel: Wheel
    actuator: Actuator
    contact: Contact
    left_direction: int = 1
    right_direction: int = 1
    casters: tuple[Caster, ...] = ()
    gravity_m_s2: float = 9.81
    mujoco: dict[str, object] = field(default_factory=dict)
    source: str = ""

    def __post_init__(self) -> None:
        where = "robot"
        check_one_of(where, "chassis_joint", self.chassis_joint, CHASSIS_JOINTS)
        for name in ("chassis_mass_kg", "half_track_m", "gravity_m_s2"):
            object.__setattr__(self, name, _finite(where, name, getattr(self, name),
                                                   positive=True))  # fmt: skip
        object.__setattr__(self, "chassis_centre_of_mass_m", _vector(
            where, "chassis_centre_of_mass_m", self.chassis_centre_of_mass_m))  # fmt: skip
        rows = self.chassis_inertia_kg_m2
        if not isinstance(rows, (tuple, list)) or len(rows) != 3:
            raise ParameterError("chassis_inertia_kg_m2", rows, "a 3 x 3 matrix", where)
        inertia = tuple(_vector(where, "chassis_inertia_kg_m2", row) for row in rows)
        matrix = np.array(inertia)
        if not np.allclose(matrix, matrix.T, rtol=1e-9, atol=1e-15) or np.min(
                np.linalg.eigvalsh(matrix)) < 0:  # fmt: skip
            raise ParameterError("chassis_inertia_kg_m2", rows,
                                 "a symmetric positive semi-definite matrix", where)  # fmt: skip
        object.__setattr__(self, "chassis_inertia_kg_m2", inertia)
        for name in ("left_direction", "right_direction"):
            if getattr(self, name) not in (1, -1) or isinstance(getattr(self, name), bool):
                raise ParameterError(name, getattr(self, name), "1 or -1", where)
        object.__setattr__(self, "casters", tuple(self.casters))

    @property
    def mass_kg(self) -> float:
        """The whole robot's mass: chassis, both wheels, ball casters."""
        return (self.chassis_mass_kg + 2.0 * self.wheel.mass_kg
                + sum(c.mass_kg for c in self.casters))  # fmt: skip

    @property
    def centre_of_mass_m(self) -> np.ndarray:
        """The whole robot's centre of mass in its frame, shape (3,), m (the wheels' centres
        are at (0, +-l, 0))."""
        moment = self.chassis_mass_kg * np.array(self.chassis_centre_of_mass_m)
        for caster in self.casters:
            moment = moment + caster.mass_kg * np.array(caster.position_m)
        return moment / self.mass_kg

    @property
    def yaw_inertia_kg_m2(self) -> float:
        """Iz: what turns with the chassis about the vertical through the robot's centre of
        mass (each wheel's diameter inertia and its mass at (0, +-l); the chassis' own and its
        mass at its centre of mass; a ball caster's mass at its centre, not its own inertia:
        neither its frictionless joint nor its point contact carries a torque about the
        vertical, so its spin about it stays as it was while the chassis turns)."""
        cm = self.centre_of_mass_m[:2]
        total = self.chassis_inertia_kg_m2[2][2]
        total += self.chassis_mass_kg * float(np.sum((np.array(
            self.chassis_centre_of_mass_m[:2]) - cm) ** 2))  # fmt: skip
        for y in (self.half_track_m, -self.half_track_m):
            total += self.wheel.diameter_inertia_kg_m2
            total += self.wheel.mass_kg * float(np.sum((np.array([0.0, y]) - cm) ** 2))
        for caster in self.casters:
            total += caster.mass_kg * float(np.sum((np.array(caster.position_m[:2]) - cm) ** 2))
        return total

    @property
    def spin_inertia_kg_m2(self) -> float:
        """J: everything that spins with a wheel, about its axle: the wheel's own inertia and
        the actuator's armature at the joint."""
        return self.wheel.spin_inertia_kg_m2 + self.actuator.armature_kg_m2

    @property
    def parameters(self) -> RobotParameters:
        """The paper's eleven numbers of this robot (a DC motor drive only: L, R and k are its
        motor's, k reflected through the gear, k gear; B the joint's damping; mu the contact's
        sliding friction)."""
        a = self.actuator
        if a.kind != "dcmotor":
            raise ParameterError("actuator.kind", a.kind, "'dcmotor' for the paper's parameters",
                                 "robot")  # fmt: skip
        return RobotParameters(
            inductance_H=a.inductance_H,
            resistance_ohm=a.resistance_ohm,
            motor_constant_Nm_per_A=a.motor_constant_Nm_per_A * abs(a.gear),
            rotor_inertia_kg_m2=self.spin_inertia_kg_m2,
            viscous_friction_Nm_s_per_rad=a.damping_Nm_s_per_rad,
            wheel_radius_m=self.wheel.radius_m,
            friction_coefficient=self.contact.friction[0],
            mass_kg=self.mass_kg,
            half_axle_m=self.half_track_m,
            yaw_inertia_kg_m2=self.yaw_inertia_kg_m2,
            gravity_m_s2=self.gravity_m_s2,
        )

    @property
    def shared_parameters(self) -> RobotParameters:
        """The numbers a scenario on this robot holds as its ``parameters``: ``parameters``
        for a DC motor drive; for another actuator the same geometry, masses, J, B, mu and g,
        and the paper's L, R, k, which nothing reads: both simulators of a robot drive its
        wheels through ``actuator`` (``ddxval.reference.actuators``, the twin's own model)."""
        if self.actuator.kind == "dcmotor":
            return self.parameters
        return PAPER_PARAMETERS.replace(
            rotor_inertia_kg_m2=self.spin_inertia_kg_m2,
            viscous_friction_Nm_s_per_rad=self.actuator.damping_Nm_s_per_rad,
            wheel_radius_m=self.wheel.radius_m,
            friction_coefficient=self.contact.friction[0],
            mass_kg=self.mass_kg,
            half_axle_m=self.half_track_m,
            yaw_inertia_kg_m2=self.yaw_inertia_kg_m2,
            gravity_m_s2=self.gravity_m_s2,
        )
