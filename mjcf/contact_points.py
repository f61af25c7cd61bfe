"""Where MuJoCo's collision functions put a twin wheel's contact points with the floor.

MuJoCo collides each wheel geom with the floor plane by a function of its shape (C source
``engine_collision_primitive.c``: ``mjc_PlaneSphere``, ``mjc_PlaneCapsule``,
``mjc_PlaneCylinder``; ``engine_collision_convex.c``: ``mjc_PlaneConvex`` with the ellipsoid's
support function). For the wheels ``mjcf.build`` makes (radius r; the cylinder's and the
capsule's axis and the ellipsoid's semi-axis w/2 along the axle, w = ``WHEEL_WIDTH_M``), with
the axle level, as it always is on the planar twin (no roll):

- sphere: one point, the sphere's lowest, r below its centre;
- ellipsoid of semi-axes (r, w/2, r): one point, the support point in the direction -z. In the
  geom's frame that direction has no component along the axle (the wheel spins about it), so
  the support point S^2 d / |S d| (S = diag(r, w/2, r), d the direction) is r d: r below the
  centre whatever the wheel's spin angle, as the sphere's;
- cylinder: the rim's lowest line, represented by its two ends (``mjc_PlaneCylinder``'s first
  two points), +-w/2 along the axle from the wheel's centre plane, r below its centre. Its two
  further points, on the face nearer the floor and r/2 higher than the lowest line, need that
  face within r/2 of the floor: never with a level axle;
- capsule of radius r and half-length w/2: its two end spheres' lowest points
  (``mjc_PlaneCapsule``), the cylinder's two. Its contact frames take the capsule's axis (the
  axle) as their first tangent, where the others build theirs from the normal alone; with
  condim 3 and the elliptic cone, whose friction is isotropic, the frame's turn about the
  normal changes no force.

MuJoCo puts each contact half-way into its own penetration: dist / 2 above the point's deepest
place, so a point sunk by s rolls at r - s/2 from the wheel's centre.

On the free twin the chassis rolls by phi: the cylinder's and the capsule's two points then sink
by different depths (their depths differ by w sin(phi)), and the ellipsoid's lowest point leaves
the wheel's centre plane, sitting (r^2 - (w/2)^2) sin(phi) cos(phi) / h to the side of the
point below the centre, h = sqrt(r^2 cos^2(phi) + (w/2)^2 sin^2(phi)) its depth: the points
below are the level pose's.
"""

from __future__ import annotations

from dataclasses import dataclass

from ddxval.mjcf.build import WHEEL_WIDTH_M
from ddxval.mjcf.options import MujocoOptions
from ddxval.parameters import RobotParameters


@dataclass(frozen=True)
class ContactPoint:
    """One of a wheel's contact points with the floor, the axle level.

    Attributes:
        lateral_offset_m: along the axle from the wheel's centre plane, outwards (away from
            the chassis' centre) positive, m.
        depth_m: how far below the wheel's centre the shape's lowest place at the point lies
            (its penetration is depth - the centre's height above the floor), m.
        tangent_along_axle: whether MuJoCo's contact frame takes the axle as its first
            tangent (the capsule's); else the frame is built from the normal alone.
    """

    lateral_offset_m: float
    depth_m: float
    tangent_along_axle: bool = False


def wheel_contact_points(
    parameters: RobotParameters, options: MujocoOptions
) -> tuple[ContactPoint, ...]:
    """Each twin wheel's contact points with the floor at its level pose (module docstring),
    the same for both wheels (mirrored: offsets outwards)."""
    r = parameters.wheel_radius_m
    half_width = WHEEL_WIDTH_M / 2.0
    shape = options.wheel_geometry
    if shape in ("sphere", "ellipsoid"):
        return (ContactPoint(0.0, r),)
    along = shape == "capsule"
    return (ContactPoint(-half_width, r, along), ContactPoint(half_width, r, along))
