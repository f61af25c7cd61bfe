"""The robot's physical parameters: the one source of truth both simulators read.

Defaults are the values of Joshi et al., "Bond Graph Modeling and Simulation of a Differential
Drive Mobile Robot", Sect. 4 (L, R, k, J, B, r, mu, m, l, Iz), plus standard gravity. The paper
prints J as "kg/m^2"; it is a rotary inertia, kg m^2. Both motors and both wheels are identical,
as in the paper (L1 = L2, R1 = R2, ...).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from ddxval.errors import ParameterError

MAY_BE_ZERO = ("viscous_friction_Nm_s_per_rad",)
"""Parameters that may be 0 (every other is > 0): a shaft without viscous friction."""


@dataclass(frozen=True)
class RobotParameters:
    """Physical parameters of the differential-drive robot, SI units throughout.

    Attributes:
        inductance_H: motor winding inductance L.
        resistance_ohm: motor winding resistance R.
        motor_constant_Nm_per_A: torque constant k (equal to the back-EMF constant, V s/rad).
        rotor_inertia_kg_m2: rotary inertia J of the motor-wheel shaft (rotor plus wheel spin).
        viscous_friction_Nm_s_per_rad: viscous friction B of the motor shaft (>= 0: a user's
            robot may have none).
        wheel_radius_m: wheel radius r.
        friction_coefficient: wheel-ground friction coefficient mu (dimensionless).
        mass_kg: total robot mass m (chassis and wheels).
        half_axle_m: distance l from the centre of mass to each wheel along the axle.
        yaw_inertia_kg_m2: total yaw inertia Iz about the centre of mass (wheels included).
        gravity_m_s2: gravitational acceleration g.
    """

    inductance_H: float = 0.05
    resistance_ohm: float = 0.5
    motor_constant_Nm_per_A: float = 0.1
    rotor_inertia_kg_m2: float = 0.2
    viscous_friction_Nm_s_per_rad: float = 0.1
    wheel_radius_m: float = 0.05
    friction_coefficient: float = 0.6
    mass_kg: float = 5.0
    half_axle_m: float = 0.15
    yaw_inertia_kg_m2: float = 1.5
    gravity_m_s2: float = 9.81

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            sign = ">= 0" if field.name in MAY_BE_ZERO else "> 0"
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ParameterError(field.name, value, f"a real number {sign}")
            if not math.isfinite(value) or value < 0.0 or (value == 0.0 and sign == "> 0"):
                raise ParameterError(field.name, value, f"a finite number {sign}")

    def replace(self, **changes: float) -> RobotParameters:
        """A copy with some fields changed (validated again)."""
        unknown = sorted(set(changes) - {f.name for f in dataclasses.fields(self)})
        if unknown:
            raise ParameterError(unknown[0], changes[unknown[0]], "a known parameter name")
        return dataclasses.replace(self, **changes)

    @property
    def wheel_normal_load_N(self) -> float:
        """Normal load on each wheel, m*g/2 (the paper's CM lies on the axle midpoint)."""
        return self.mass_kg * self.gravity_m_s2 / 2.0

    @property
    def paper_contact_coefficient(self) -> float:
        """The paper's contact coefficient S = mu*m*g/2 (Eq. 8), used as N s/m (see docs)."""
        return self.friction_coefficient * self.wheel_normal_load_N


PAPER_PARAMETERS = RobotParameters()
"""The seed paper's parameter set."""
