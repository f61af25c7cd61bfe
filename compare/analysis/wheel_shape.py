"""What the twin's wheel shape does to the robot, in closed form: its contact points, how they
share a wheel's load, and the scrub torque they put on a turn.

MuJoCo's cylinder and capsule wheels touch the floor at two points each, +-w/2 along the axle
(``ddxval.mjcf.contact_points``), which share the wheel's load N (N / 2 each, every point sunk by
its share: ``ddxval.soft_contact.soft_contact``'s ``points``). Each point's friction row is a
creep damper c = B/R_f on its own sliding velocity (inside the friction cone). Turning at omega,
a point delta along the axle from the wheel's centre plane slides along the heading at
-+delta omega relative to that plane's, so the points' creep forces, c delta omega, pull the
wheel's sides forward and back: a yaw torque of c sum(delta^2) omega per wheel, 2 c (w/2)^2 omega
for the two ends, resisting the turn (the scrub). A uniform line contact of the same total creep
2c over the width w would give c w^2 omega / 6: MuJoCo's two end points, the line's farthest,
scrub three times as hard. A point's creep force reaches its cone, mu N / 2, at
omega* = mu (N / 2) / (c max|delta|); faster, the points slide on the cone and the torque
saturates near mu (N / 2) sum|delta| = mu N w/2 per wheel for the two ends.
"""

from __future__ import annotations

from dataclasses import dataclass

from ddxval.compare.analysis.matching import twin_constraint, twin_contact_offsets_m
from ddxval.mjcf.simulate import mujoco_options
from ddxval.scenario import Scenario
from ddxval.soft_contact import soft_contact


@dataclass(frozen=True)
class WheelShape:
    """A twin wheel's contact points and their scrub on the planar twin (module docstring).

    Attributes:
        geometry: MuJoCo's wheel shape (``MujocoOptions.wheel_geometry``).
        offsets_m: each point's lateral offset from the wheel's centre plane (outwards), m.
        point_load_N: each point's normal load at rest, N.
        point_sink_m: each point's sink at rest, m.
        point_creep_N_s_per_m: each point's creep damping B/R_f, N s/m.
        friction_coefficient: mu.
    """

    geometry: str
    offsets_m: tuple[float, ...]
    point_load_N: float
    point_sink_m: float
    point_creep_N_s_per_m: float
    friction_coefficient: float

    @property
    def scrub_damping_N_m_s(self) -> float:
        """The scrub torque per wheel and unit yaw rate inside the friction cone,
        c sum(delta^2), N m s."""
        return self.point_creep_N_s_per_m * sum(delta * delta for delta in self.offsets_m)

    @property
    def cone_yaw_rate_rad_s(self) -> float:
        """The yaw rate at which the outermost point's scrub force c |delta| omega reaches its
        cone mu N_p, rad/s (inf for a point at the centre plane)."""
        reach = max(abs(delta) for delta in self.offsets_m)
        if reach == 0.0:
            return float("inf")
        return self.friction_coefficient * self.point_load_N / (self.point_creep_N_s_per_m * reach)

    @property
    def saturated_scrub_N_m(self) -> float:
        """The scrub torque per wheel once every point slides on its cone, about
        mu N_p sum|delta|, N m (the cone's projection raises f_n a little above N_p)."""
        return self.friction_coefficient * self.point_load_N * sum(map(abs, self.offsets_m))


def twin_wheel_shape(scenario: Scenario) -> WheelShape:
    """The twin's wheel shape on the planar twin (``twin_contact_offsets_m``): its points, their
    load and sink, their creep."""
    offsets = twin_contact_offsets_m(scenario)
    p = scenario.parameters
    contact = soft_contact(p, twin_constraint(scenario), points=len(offsets))
    return WheelShape(
        geometry=mujoco_options(scenario).wheel_geometry,
        offsets_m=offsets,
        point_load_N=p.wheel_normal_load_N / len(offsets),
        point_sink_m=contact.sink_m,
        point_creep_N_s_per_m=contact.creep_damping_N_s_per_m,
        friction_coefficient=p.friction_coefficient,
    )
