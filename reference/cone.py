"""The reference's MuJoCo-equivalent contact with the friction cone and the normal dynamics.

The soft law's effects ``friction_cone`` and ``normal_dynamics`` (``reference.options``) make
the reference reproduce MuJoCo's continuous-time limit (dt -> 0) where friction gives out. This
module is a numerical law outside the bond graph: at every right-hand side the accelerations
come from MuJoCo's convex primal contact problem (derived in ``reference.cone_solver``, solved
on the robot's rows by ``reference.robot_cone_solver``, warm-started from the previous right-hand
side's solution; in plain floats, as is the rest of the right-hand side: with arrays of six,
numpy's per-call overhead would be most of its cost), a nonlinear algebraic loop that couples
the chassis' height, both wheels' normal rows and their tangential rows (and so both motors'
wheels) through the cone projection. The motors and the chassis are written here in the same
co-energy states as the graph's ``soft`` law (currents, wheel speeds, chassis v, u, omega),
with the same equations where the contact is inside the cone. The engine provides the rest:
the modes below, their guarded transitions, the known landing time and the sliding mode's
Filippov combination are ``bgmodel.hybrid``'s (``simulate_hybrid``, ``filippov_sliding``); the
MuJoCo primal cone problem at each right-hand side stays outside it, solved by
``reference.robot_cone_solver`` in plain floats. With the height held the same law is also
built in the bond graph, one IR-field per wheel (``reference.cone_field``: the same right-hand
side to round-off), and so are the normal dynamics: ``GraphConeModel`` takes every mode's
right-hand side from the graph's generated equations (contact: the cone fields on the free
height, or inside the cone the fields' bottom zone alone; flight: their top zone, no force;
sliding: the Filippov combination), in place of ``ConeModel``'s plain floats
(``ConeLaw.in_graph``; the simulator keeps the plain floats, 1.3-1.7x faster).

Derivation (MuJoCo's "Computation" chapter, soft constraints and friction cones; C source
``engine_core_constraint.c``: ``getimpedance``, ``mj_makeImpedance``, ``mj_referenceConstraint``,
``mj_constraintUpdate_impl``; ``engine_solver.c``: Newton on the primal cost):

- Generalised velocities of the planar twin (slides x, y, z, yaw hinge, two wheel hinges)
  written in the chassis' turning axes: nu = (v, u, vz, omega, w1, w2); the accelerations MuJoCo
  solves for, qacc, are in the fixed axes, which in chassis axes are
  a = (v' - u omega, u' + v omega, vz', omega', w1', w2'). M = diag(m, m, m, Iz, J, J) (the
  centre of mass on the yaw axis, the wheels' inertias booked into m, Iz, J; ``mjcf.build``).
  Smooth forces: gravity -m g on z, the motors k i_j - B w_j on the wheels;
  a0 = M^-1 (smooth forces), L i_j' = U_j - R i_j - k w_j.
- Wheel j (side s_j = +1 left, -1 right) touches the floor where its distance
  dist = z (the chassis' height above the wheels' touching the floor, both wheels alike: the
  twin has no roll) is < 0 (margin 0). Penetration x = -z; the contact point sits half-way
  in, at rho = r - x/2 below the wheel centre. Its rows (contact frame: normal +z, tangents
  forward and left): J_n a = a_z; J_f a = a_f - s_j l omega' - rho w_j'; J_l a = a_l, with the
  same rows on nu for the velocities (MuJoCo's J-dot v left out: the turn's centripetal
  acceleration v omega sits in J_l a). A wheel on several contact points (a cylinder's two,
  ``ConeLaw.contact_offsets_m``) has these rows at each point, its forward row's lever l + offset
  instead of l, every point at the one penetration x (``reference.robot_cone_points``).
- Impedance d(x) (``SoftConstraint.impedance``, d(0) = dmin), regulariser R_n = (1 - d)/d A
  (A = 1/m + l^2 / (3 Iz), ``soft_contact``), R_t = R_n / impratio; reference accelerations
  aref_n = -B vz - K d(x) dist, aref_t = -B (J_t nu) (K = 0 for an elliptic cone's friction
  rows), B and K from solref after refsafe.
- a minimises 1/2 (a - a0)^T M (a - a0) + sum_j s_j(J_j a - aref_j), s the elliptic-cone cost
  with mu_f the geom friction and the regularised cone's mu = mu_f / sqrt(impratio)
  (``reference.cone_solver``): in the middle zone f_n = (mu_f |jar_t| - jar_n) /
  (R_n (1 + mu^2)), f_t = -mu_f f_n jar_t / |jar_t|.
- A condim-4 or condim-6 contact (``ConeLaw.torsional_friction_m``, ``rolling_friction_m``)
  adds each wheel's torsional row J a = omega' and rolling row J a = w_j', aref = -B (J nu),
  which the cone sees as sliding rows of levers l_j = mu_j / mu_f (``ddxval.rotational_friction``;
  ``reference.robot_cone_solver``): jar_t gains the components l_j jar_j, and sum_j (f_j /
  mu_j)^2 <= f_n^2 caps the torques and the sliding friction together.
- On MuJoCo's pyramidal cone (``SoftConstraint.cone``; ``ddxval.soft_contact`` derives it) s is
  the four edges' cost: jar_e = jar_n +- mu_f jar_tk along the contact frame's tangents, which
  are the world's +y and -x, so in the chassis' axes t1 = (sin theta, cos theta), t2 =
  (-cos theta, sin theta): the accelerations depend on the heading theta; each edge
  s_e = 1/2 min(0, jar_e)^2 / R_e, R_e = 2 mu_f^2 / impratio (1 + mu_f^2) (1 - d)/d A. Inside
  (every edge active) the rows are the elliptic's dampers with D_n = 4 / R_e,
  D_t = 2 mu_f^2 / R_e, while |f_tk| <= mu_f f_n / 2 along both tangents.

Modes (``normal_dynamics``):

- ``contact``: z < 0, the problem above;
- ``flight``: z > 0, no contact: a = a0 (the chassis falls freely, the wheels spin freely);
- ``sliding``: z = 0 = vz, where the sliding wheels' cone pushes the chassis up (a_on,z > 0
  at x = 0) while gravity pulls it down (a_off,z = -g). MuJoCo at a finite dt chatters on
  and off the floor; its dt -> 0 limit is Filippov's sliding mode a = lam a_on + (1 - lam)
  a_off with lam = g / (a_on,z + g) = m g / (f_n1 + f_n2)_on, the share of time in contact,
  so only lam of the on-contact friction is transmitted. The mode ends when a_on,z falls to 0
  (the contact holds: back to ``contact``).

Transitions (``cone_modes``, guards and a known end of ``bgmodel.hybrid``): contact -> flight
when z crosses 0 upwards; a flight is ballistic in z (a_z = -g), so it lands after 2 vz / g,
back in contact at the speed it left. A contact that reaches z = 0 at a speed below
``bounce_speed_m_s`` (the flights having shrunk geometrically, a Zeno accumulation) enters the
sliding mode directly, at the cost of that small vertical speed. With ``friction_cone`` alone
the chassis height is held at the rest sink (vz = 0, no normal motion): the cone with the
wheels kept on the floor, one mode.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from bgmodel.codegen import Compiled
from bgmodel.errors import ModeChangeLimitError, SimulationFailedError
from bgmodel.hybrid import Guard, Jump, Mode, filippov_sliding, simulate_hybrid, to_mode
from bgmodel.simulate import Model
from ddxval.errors import SimulationError
from ddxval.parameters import RobotParameters
from ddxval.reference.cone_solver import ConeSolveError
from ddxval.reference.options import SOFT_EFFECTS
from ddxval.reference.robot import (
    PARAMETER_FIELDS,
    GraphStructure,
    check_point_offsets,
    normal_values,
    robot_model,
)
from ddxval.reference.robot_cone_points import PointConeProblem, solve_point_cone
from ddxval.reference.robot_cone_solver import SIDE_SIGNS, RobotConeProblem, solve_robot_cone
from ddxval.rotational_friction import row_lever_m
from ddxval.soft_contact import (
    SoftConstraint,
    edge_factor,
    frame_tangents,
    pyramid_active_limit_N,
    soft_contact,
)

Array = NDArray[np.float64]
Vector = list[float]
Forces = tuple[tuple[float, ...], ...]
Solution = tuple[Vector, Forces]
"""Accelerations (6) and each contact's (normal, forward, lateral) force, N: one contact per
wheel, with rotational rows also its (torsional, rolling) torque, N m (``ConeLaw.rotational``),
or each wheel's contact points (``ConeLaw.contact_offsets_m``), wheel 1's first."""
STATES = ("i1", "i2", "w1", "w2", "v", "u", "omega", "theta", "x", "y", "z", "vz")
"""The cone law's states: currents A, wheel speeds rad/s, chassis v, u m/s, omega rad/s,
heading rad, position x, y m, height z m (0: the wheels touch the floor), vertical speed m/s."""
Z, VZ = STATES.index("z"), STATES.index("vz")
CONTACT, FLIGHT, SLIDING = "contact", "flight", "sliding"
START_GUARD_S = 1e-9
"""A contact entered at the floor's surface ignores crossings in its first nanosecond."""
MAX_MODE_CHANGES = 1_000_000


@dataclass(frozen=True)
class ConeLaw:
    """Every coefficient of the cone law, from the robot parameters and MuJoCo's settings, and
    whether its modes' right-hand sides come from the bond graph (``in_graph``:
    ``GraphConeModel``, the normal dynamics only) or from plain floats (``ConeModel``).
    ``torsional_friction_m`` and ``rolling_friction_m`` are the contacts' mu_s and mu_r (0: no
    such row; module docstring)."""

    parameters: RobotParameters
    constraint: SoftConstraint
    normal_dynamics: bool
    bounce_speed_m_s: float
    in_graph: bool = False
    contact_offsets_m: tuple[float, ...] = (0.0,)
    """Each wheel's contact points (``ReferenceOptions.contact_offsets_m``): with several, every
    point is a contact of its own (``reference.robot_cone_points``)."""
    torsional_friction_m: float = 0.0
    rolling_friction_m: float = 0.0

    def __post_init__(self) -> None:
        if self.in_graph and not self.normal_dynamics:
            raise ValueError("the cone law in the graph has the normal dynamics")
        if self.in_graph and self.points_per_wheel > 1:
            raise ValueError("the cone law in the graph has one contact point per wheel")
        check_point_offsets(self.parameters, self.contact_offsets_m)
        if self.in_graph and self.rotational:
            raise ValueError("the cone law in the graph has no torsional or rolling rows")
        if self.points_per_wheel > 1 and self.rotational:
            raise ValueError("torsional and rolling rows are a one-point wheel's")
        if self.in_graph and self.constraint.cone != "elliptic":
            raise ValueError("the cone law in the graph has the elliptic cone")
        pyramid = self.constraint.cone != "elliptic"
        if pyramid and (self.points_per_wheel > 1 or self.rotational):
            raise ValueError("the pyramidal cone law has one contact point per wheel, no "
                             "rotational rows")

    @property
    def points_per_wheel(self) -> int:
        return len(self.contact_offsets_m)

    @property
    def rotational(self) -> bool:
        """Whether the contacts have torsional or rolling rows."""
        return self.torsional_friction_m > 0.0 or self.rolling_friction_m > 0.0

    @property
    def levers_m(self) -> tuple[float, float]:
        """(l_s, l_r): the rotational rows' levers mu_j / mu_f (0 for a row it has not)."""
        mu = self.parameters.friction_coefficient
        return (row_lever_m(self.torsional_friction_m, mu),
                row_lever_m(self.rolling_friction_m, mu))  # fmt: skip

    @property
    def rest_sink_m(self) -> float:
        """Each contact point's sink at rest (the wheel's load shared by its points)."""
        return soft_contact(self.parameters, self.constraint, points=self.points_per_wheel).sink_m

    @property
    def inverse_inertia_1_kg(self) -> float:
        return soft_contact(self.parameters, self.constraint).inverse_inertia_1_kg

    @property
    def positions_m(self) -> tuple[float, ...]:
        """Every contact point's lateral position on the chassis' left axis, s_j (l + offset),
        wheel 1's (left, s = +1) first."""
        arm = self.parameters.half_axle_m
        return tuple(s * (arm + offset) for s in SIDE_SIGNS for offset in self.contact_offsets_m)


class ConeModel:
    """The cone law's right-hand sides per mode (module docstring), for one scenario."""

    def __init__(self, law: ConeLaw, left: Callable[[float], float],
                 right: Callable[[float], float]) -> None:  # fmt: skip
        p = law.parameters
        self.law = law
        self.p = p
        self.voltages = (left, right)
        self.mass = [p.mass_kg, p.mass_kg, p.mass_kg, p.yaw_inertia_kg_m2,
                     p.rotor_inertia_kg_m2, p.rotor_inertia_kg_m2]  # fmt: skip
        self.inverse_inertia = law.inverse_inertia_1_kg
        self.damping = law.constraint.damping_1_s
        self.stiffness = law.constraint.stiffness_1_s2
        self.sink = law.rest_sink_m
        self.levers = law.levers_m
        self.force_width = 5 if law.rotational else 3  # per wheel: forces, then torques
        self.pyramid = law.constraint.cone == "pyramidal"
        self.edge_factor = edge_factor(law.constraint, p.friction_coefficient)
        self.previous: Vector | None = None
        self.last_key: tuple[float, ...] | None = None
        self.last_solution: Solution = ([0.0] * 6, ((0.0,) * 3, (0.0,) * 3))

    def _penetration(self, z: float) -> float:
        return -z if self.law.normal_dynamics else self.sink

    def _free(self, i1: float, i2: float, w1: float, w2: float) -> Vector:
        """a0 = M^-1 (smooth forces): gravity on z (with the normal dynamics), the motors."""
        p = self.p
        k, b = p.motor_constant_Nm_per_A, p.viscous_friction_Nm_s_per_rad
        fall = -p.mass_kg * p.gravity_m_s2 * (1.0 / p.mass_kg) if self.law.normal_dynamics else 0.0
        spin = 1.0 / p.rotor_inertia_kg_m2
        return [0.0, 0.0, fall, 0.0, (k * i1 - b * w1) * spin, (k * i2 - b * w2) * spin]

    def accelerations(self, y: Vector, mode: str) -> tuple[Vector, Forces, float]:
        """(accelerations a, contact forces per wheel, contact share lam) in ``mode`` at the
        state ``y`` (plain floats: the right-hand side's hot path)."""
        i1, i2, w1, w2, v, u, omega, theta, _, _, z, vz = y
        a0 = self._free(i1, i2, w1, w2)
        if mode == FLIGHT:
            return a0, ((0.0,) * self.force_width,) * (2 * self.law.points_per_wheel), 0.0
        if mode == SLIDING:
            x, vz = 0.0, 0.0
        else:
            x = self._penetration(z)
        a_on, force = self.solve(a0, x, v, u, omega, w1, w2, vz, theta)
        if mode == CONTACT:
            return a_on, force, 1.0
        # Filippov on z = 0: n . a_on = a_on,z (lifting), n . a_off = -g (falling), so
        # lam = g / (a_on,z + g); continued past the exit (a_on,z < 0), which the step that
        # locates the exit samples
        g = self.p.gravity_m_s2
        blend, share = filippov_sliding(a_on, a0, a_on[2], -g, beyond_exit=True)
        lifted = tuple(tuple(share * f for f in wheel) for wheel in force)
        return blend.tolist(), lifted, share  # type: ignore[return-value]

    def forces_and_acceleration(self, t: float, y: Array, mode: str) -> tuple[Array, Array, float]:
        """(accelerations a, contact forces (k, 3), contact share lam) in ``mode`` at (t, y)
        (k contacts: ``Solution``)."""
        a, force, share = self.accelerations(np.asarray(y, dtype=float).tolist(), mode)
        return np.array(a), np.array(force), share

    def forces(self, t: float, y: Array, mode: str) -> tuple[Array, float]:
        """(contact forces (k, 3), contact share lam) in ``mode`` at (t, y)."""
        _, force, share = self.forces_and_acceleration(t, y, mode)
        return force, share

    def solve(self, a0: Vector, x: float, v: float, u: float, omega: float, w1: float,
              w2: float, vz: float, theta: float = 0.0) -> Solution:  # fmt: skip
        """The contact problem's solution (accelerations, forces) at the free accelerations
        ``a0``, the penetration ``x`` (m), the velocities (chassis axes) and the heading
        ``theta`` (the pyramidal cone's frame turns in the chassis' axes; the elliptic cone is
        isotropic), kept for a second call at the same point."""
        key = (*a0, x, v, u, omega, w1, w2, vz, theta if self.pyramid else 0.0)
        if key == self.last_key:  # the event function and the step share their end point
            return self.last_solution
        self.last_key = key
        self.last_solution = self._solve_uncached(a0, x, v, u, omega, w1, w2, vz, theta)
        return self.last_solution

    def _solve_uncached(self, a0: Vector, x: float, v: float, u: float, omega: float,
                        w1: float, w2: float, vz: float, theta: float) -> Solution:  # fmt: skip
        """The contact problem at penetration x (heading theta: the pyramid's frame)."""
        p, law = self.p, self.law
        d = float(law.constraint.impedance(x))
        r_normal = (1.0 - d) / d * self.inverse_inertia
        rho = p.wheel_radius_m - 0.5 * x
        arm, b = p.half_axle_m, self.damping
        if law.points_per_wheel > 1:
            return self._solve_points(a0, (d * x, r_normal, rho), (v, u, omega, w1, w2, vz))
        frame = frame_tangents(math.cos(theta), math.sin(theta)) if self.pyramid else None
        inside = self._inside_cone(a0, r_normal, rho, d * x, (v, u, omega, w1, w2, vz), frame)
        if inside is not None:
            return inside
        mu_f = p.friction_coefficient
        problem = RobotConeProblem(
            a0=a0, mass=self.mass, arm_m=arm, rho_m=rho,
            normal_rows=law.normal_dynamics, aref_normal=-b * vz + self.stiffness * d * x,
            aref_forward=(-b * (v - arm * omega - rho * w1), -b * (v + arm * omega - rho * w2)),
            aref_lateral=-b * u, d_normal=1.0 / r_normal,
            d_tangent=law.constraint.impratio * (1.0 / r_normal), mu_f=mu_f,
            mu=mu_f / math.sqrt(law.constraint.impratio),
            spin_lever_m=self.levers[0], roll_lever_m=self.levers[1],
            aref_spin=-b * self.levers[0] * omega,
            aref_roll=(-b * self.levers[1] * w1, -b * self.levers[1] * w2),
            frame=frame, d_edge=1.0 / (self.edge_factor * r_normal),
        )  # fmt: skip
        try:
            solution = solve_robot_cone(problem, a0 if self.previous is None else self.previous)
        except ConeSolveError as error:
            raise SimulationError("reference", math.nan, str(error)) from error
        self.previous = solution.acceleration
        if not law.rotational:
            return solution.acceleration, solution.force
        spin, roll = self.levers  # the scaled rows' forces g_j -> torques l_j g_j
        torques = tuple((*f[:3], spin * f[3], roll * f[4]) for f in solution.force)
        return solution.acceleration, torques  # type: ignore[return-value]

    def _solve_points(self, a0: Vector, contact: tuple[float, float, float],
                      speeds: tuple[float, ...]) -> Solution:  # fmt: skip
        """The problem on every contact point (``reference.robot_cone_points``; ``contact``
        d x, R_n and rho at the penetration x): each point's forces, wheel 1's points first."""
        p, law, b = self.p, self.law, self.damping
        dx, r_normal, rho = contact
        v, u, omega, w1, w2, vz = speeds
        wheels = tuple(j for j in (0, 1) for _ in law.contact_offsets_m)
        positions = law.positions_m
        problem = PointConeProblem(
            a0=a0, mass=self.mass, positions_m=positions, wheels=wheels, rho_m=rho,
            normal_rows=law.normal_dynamics, aref_normal=-b * vz + self.stiffness * dx,
            aref_forward=tuple(-b * (v - y * omega - rho * (w1, w2)[j])
                               for y, j in zip(positions, wheels, strict=True)),
            aref_lateral=-b * u, d_normal=1.0 / r_normal,
            d_tangent=law.constraint.impratio * (1.0 / r_normal), mu_f=p.friction_coefficient,
            mu=p.friction_coefficient / math.sqrt(law.constraint.impratio),
        )  # fmt: skip
        try:
            solution = solve_point_cone(problem, a0 if self.previous is None else self.previous)
        except ConeSolveError as error:
            raise SimulationError("reference", math.nan, str(error)) from error
        self.previous = solution.acceleration
        return solution.acceleration, solution.force

    def _inside_cone(
        self, a0: Vector, r_normal: float, rho: float, dx: float,
        speeds: tuple[float, float, float, float, float, float],
        frame: tuple[tuple[float, float], tuple[float, float]] | None,
    ) -> Solution | None:  # fmt: skip
        """The solution if both contacts are inside the cone (bottom zone), else None.

        There every row is its own damper, f = D (aref - J a), and the rows separate (scalar
        closed form): a_z = (m a0_z + D_n sum aref_n) / (m + 2 D_n); a_l = D_t sum aref_l /
        (m + 2 D_t); eliminating each wheel, w_j' = a0_wj - rho f_j / J, the forward rows give
        f_j = -G (a_f - s_j l omega' - h_j) with G = D_t / (1 + D_t rho^2 / J),
        h_j = rho a0_wj + aref_fj, so a_f = G (h_1 + h_2) / (m + 2 G) and
        omega' = -G l (h_1 - h_2) / (Iz + 2 G l^2). Inside iff |f_t| <= mu_f f_n for both
        (elliptic: D_n = 1/R_n, D_t = impratio D_n), or every edge active, |f_tk| <= mu_f f_n / 2
        along each of the ``frame``'s tangents (pyramidal: D_n = 4 / R_e, D_t = 2 mu_f^2 / R_e,
        ``ddxval.soft_contact``).

        With rotational rows (weights W_j = D_t l_j^2, their torques -W_j (J_j a + B J_j nu);
        elliptic only): the rolling row makes each wheel's inertia J' = J + W_r and its free
        acceleration (J a0_wj - W_r B w_j) / J' (then as above with J'), the torsional rows the
        yaw's inertia Iz + 2 W_s and add -2 W_s B omega to its torque; inside iff
        sum_j (f_j / mu_j)^2 <= f_n^2, i.e. |(f_t, g_s, g_r)| <= mu_f f_n with g_j the scaled
        rows' forces, torque / l_j. Without them W_j = 0 and every added term is an exact 0.
        """
        p, law = self.p, self.law
        v, u, omega, w1, w2, vz = speeds
        m, iz, jw, arm = p.mass_kg, p.yaw_inertia_kg_m2, p.rotor_inertia_kg_m2, p.half_axle_m
        mu_f = p.friction_coefficient
        dn, dt = self._row_weights(r_normal, frame is not None)
        b = self.damping
        aref_n = -b * vz + self.stiffness * dx
        if law.normal_dynamics:
            a_z = (m * a0[2] + 2.0 * dn * aref_n) / (m + 2.0 * dn)
        else:
            a_z = 0.0
        f_n = dn * (aref_n - a_z)
        aref_l = -b * u
        a_l = 2.0 * dt * aref_l / (m + 2.0 * dt)
        f_l = dt * (aref_l - a_l)
        spin, roll = self.levers
        w_spin, w_roll = dt * spin * spin, dt * roll * roll
        jw = jw + w_roll
        free1 = a0[4] - w_roll * (a0[4] + b * w1) / jw  # (J a0_w - W_r B w) / J'
        free2 = a0[5] - w_roll * (a0[5] + b * w2) / jw
        g = dt / (1.0 + dt * rho * rho / jw)
        h1 = rho * free1 - b * (v - arm * omega - rho * w1)
        h2 = rho * free2 - b * (v + arm * omega - rho * w2)
        a_f = g * (h1 + h2) / (m + 2.0 * g)
        yaw = (-g * arm * (h1 - h2) - 2.0 * w_spin * b * omega) / (
            iz + 2.0 * w_spin + 2.0 * g * arm * arm)
        f1 = -g * (a_f - arm * yaw - h1)
        f2 = -g * (a_f + arm * yaw - h2)
        a = [a_f, a_l, a_z, yaw, free1 - rho * f1 / jw, free2 - rho * f2 / jw]
        if self.law.rotational:
            return self._inside_with_rows(a, (f_n, f1, f2, f_l), dt, (omega, w1, w2))
        if f_n <= 0.0 or not (_inside(f1, f_l, f_n, mu_f, frame)
                              and _inside(f2, f_l, f_n, mu_f, frame)):  # fmt: skip
            return None
        self.previous = a
        return a, ((f_n, f1, f_l), (f_n, f2, f_l))

    def _row_weights(self, r_normal: float, pyramid: bool) -> tuple[float, float]:
        """(D_n, D_t) of a contact's rows inside the cone: the elliptic's 1/R_n and impratio
        D_n, or the pyramid's 4 / R_e and 2 mu_f^2 / R_e (``ddxval.soft_contact``)."""
        if not pyramid:
            dn = 1.0 / r_normal
            return dn, self.law.constraint.impratio * dn
        mu_f = self.p.friction_coefficient
        d_edge = 1.0 / (self.edge_factor * r_normal)
        return 4.0 * d_edge, 2.0 * mu_f * mu_f * d_edge

    def _inside_with_rows(self, a: Vector, forces: tuple[float, float, float, float], dt: float,
                          rates: tuple[float, float, float]) -> Solution | None:  # fmt: skip
        """``_inside_cone``'s solution ``a`` with its forces (f_n, f_1, f_2, f_l) and the
        rotational rows' torques, if every wheel's forces and torques lie inside the cone
        (rates: omega, w1, w2; the scaled rows' forces g_j = -D_t l_j (J_j a + B J_j nu))."""
        f_n, f1, f2, f_l = forces
        omega, w1, w2 = rates
        (spin, roll), b = self.levers, self.damping
        g_s = -dt * spin * (a[3] + b * omega)
        g_r = [-dt * roll * (a[4 + j] + b * w) for j, w in enumerate((w1, w2))]
        wheels = tuple(zip((f1, f2), g_r, strict=True))
        cap = self.p.friction_coefficient * f_n
        if f_n <= 0.0 or any(math.hypot(f, f_l, g_s, r) > cap for f, r in wheels):
            return None
        self.previous = a
        return a, tuple((f_n, f, f_l, spin * g_s, roll * r) for f, r in wheels)

    def derivative(self, t: float, y: Array, mode: str) -> Array:
        """dy/dt in ``mode``."""
        p = self.p
        state = y.tolist()
        a, _, _ = self.accelerations(state, mode)
        i1, i2, w1, w2, v, u, omega, theta, _, _, _, vz = state
        k, r, inductance = p.motor_constant_Nm_per_A, p.resistance_ohm, p.inductance_H
        cos, sin = math.cos(theta), math.sin(theta)
        normal = self.law.normal_dynamics
        return np.array([
            (self.voltages[0](t) - r * i1 - k * w1) / inductance,
            (self.voltages[1](t) - r * i2 - k * w2) / inductance,
            a[4], a[5], a[0] + u * omega, a[1] - v * omega, a[3], omega,
            v * cos - u * sin, v * sin + u * cos,
            vz if normal and mode != SLIDING else 0.0,
            a[2] if normal and mode != SLIDING else 0.0,
        ])  # fmt: skip

    def lift(self, t: float, y: Array) -> float:
        """a_on,z at z = 0 = vz: > 0 while the sliding wheels' cone pushes the chassis up."""
        p = self.p
        i1, i2, w1, w2, v, u, omega = np.asarray(y, dtype=float).tolist()[:7]
        k, b, jw = p.motor_constant_Nm_per_A, p.viscous_friction_Nm_s_per_rad, p.rotor_inertia_kg_m2
        a0 = [0.0, 0.0, -p.gravity_m_s2, 0.0, (k * i1 - b * w1) / jw, (k * i2 - b * w2) / jw]
        a_on, _ = self.solve(a0, 0.0, v, u, omega, w1, w2, 0.0, float(y[STATES.index("theta")]))
        return float(a_on[2])


def _inside(forward: float, lateral: float, normal: float, mu_f: float,
            frame: tuple[tuple[float, float], tuple[float, float]] | None) -> bool:  # fmt: skip
    """Whether a wheel's force lies inside the cone: |f_t| <= mu_f f_n (elliptic), or every
    edge active, |f_tk| <= mu_f f_n / 2 along both of the ``frame``'s tangents (pyramidal)."""
    if frame is None:
        return math.hypot(forward, lateral) <= mu_f * normal
    limit = pyramid_active_limit_N(normal, mu_f)
    (t1f, t1l), (t2f, t2l) = frame
    return (abs(t1f * forward + t1l * lateral) <= limit
            and abs(t2f * forward + t2l * lateral) <= limit)  # fmt: skip


GRAPH_STATES = {"f_left.L": "i1", "f_right.L": "i2", "f_left.J": "w1", "f_right.J": "w2",
                "f_chassis.m": "v", "f_chassis.m_u": "u", "f_chassis.Iz": "omega",
                "chassis.theta": "theta", "chassis.x": "x", "chassis.y": "y", "chassis.z": "z",
                "f_chassis.m_z": "vz"}  # fmt: skip
"""The robot graph's co-energy states with the normal dynamics, by the cone law's names."""
FLOOR = GraphStructure("soft", SOFT_EFFECTS, cone_field=True)
INSIDE = GraphStructure("soft", SOFT_EFFECTS, cone_field=True, zone="bottom")
AIRBORNE = GraphStructure("soft", SOFT_EFFECTS, cone_field=True, zone="top")
FIELD_BONDS = ("normal1", "slip1", "lat1", "normal2", "slip2", "lat2")
FIELD_SIGNS = (-1.0, 1.0, -1.0, -1.0, 1.0, -1.0)
"""Each wheel's (normal, forward, lateral) force is its field's (-e, e, -e) on these bonds."""


class GraphConeModel:
    """The cone law's right-hand sides per mode from the robot's bond graph with the normal
    dynamics (``reference.robot``'s ``_floor_graph``): contact the cone fields' graph, or where
    both wheels' forces lie inside the cone the same graph with the fields' bottom zone alone
    (the primal problem's solution there, in closed form: ``ConeModel._inside_cone``'s
    shortcut); flight the graph of their top zone (no force); the sliding mode the Filippov
    combination at z = 0 = vz (module docstring). States in ``STATES``' order, as
    ``ConeModel``'s."""

    def __init__(self, law: ConeLaw, left: Callable[[float], float],
                 right: Callable[[float], float]) -> None:  # fmt: skip
        p = law.parameters
        self.law = law
        self.voltages = (left, right)
        contact, inside = robot_model(FLOOR), robot_model(INSIDE)
        values = {n: getattr(p, f) for n, f in PARAMETER_FIELDS.items()}
        values |= normal_values(p, law.constraint)
        given = [values[name] for name in contact.parameter_names]
        self.cone = _prepared(_with_efforts(contact, "on_cone"), given)
        self.inside = _prepared(_with_efforts(inside, "inside_cone"), given)
        self.flight = _prepared(robot_model(AIRBORNE).right_hand_side(False, "scalar"), given)
        self.mu = p.friction_coefficient
        self.force_width = 3
        self.inside_last = True
        names = [GRAPH_STATES[name] for name in contact.state_names]
        self.to_graph = [STATES.index(name) for name in names]
        self.from_graph = [names.index(name) for name in STATES]
        self.gravity = p.gravity_m_s2
        self.vz = names.index("vz")
        self.last_key: tuple[float, ...] | None = None
        self.last_contact: tuple[Vector, Vector] = ([], [])

    def _at(self, t: float, y: Array, mode: str) -> tuple[Vector, Vector]:
        """(the graph's state, its inputs) at (t, y); at the floor's surface in ``SLIDING``."""
        state = np.asarray(y, dtype=float).tolist()
        if mode == SLIDING:
            state[Z] = state[VZ] = 0.0
        return [state[k] for k in self.to_graph], [self.voltages[0](t), self.voltages[1](t)]

    def _contact(self, t: float, x: Vector, u: Vector) -> tuple[Vector, Vector]:
        """(the contact's rates, its fields' efforts) in the graph's order: the bottom zone's
        where both wheels' forces lie inside the cone, else the cone fields'. Each is the
        primal problem's solution where it applies; the bottom zone is tried first while the
        last contact's forces were inside the cone (then it is the one that applies, mostly).
        Kept for the next call at the same point (a step's end, its guards, its sample)."""
        key = (t, *x)
        if key == self.last_key:
            return self.last_contact
        n = len(x)
        values = self.inside(t, x, u) if self.inside_last else ()
        if not (values and self._within(values[n:])):
            values = self.cone(t, x, u)
            self.inside_last = self._within(values[n:])
        self.last_key, self.last_contact = key, (list(values[:n]), list(values[n:]))
        return self.last_contact

    def _within(self, efforts: tuple[float, ...]) -> bool:
        """Whether both wheels' forces, from their fields' efforts (normal, forward, lateral:
        -f_n, f_f, -f_l), lie inside the cone: f_n > 0 and |f_t| <= mu f_n."""
        return all(-normal > 0.0 and math.hypot(forward, lateral) <= -self.mu * normal
                   for normal, forward, lateral in (efforts[:3], efforts[3:]))  # fmt: skip

    def _sliding(self, t: float, x: Vector, u: Vector) -> tuple[Vector, float]:
        """Filippov's lam f_on + (1 - lam) f_off at the floor's surface (graph order), and lam
        = g / (a_on,z + g), continued past the exit as ``ConeModel.accelerations`` does."""
        on = self._contact(t, x, u)[0]
        off = list(self.flight(t, x, u))
        blend, share = filippov_sliding(on, off, on[self.vz], -self.gravity, beyond_exit=True)
        return blend.tolist(), share

    def _rates(self, t: float, y: Array, mode: str) -> tuple[Vector, float]:
        """(dy/dt in the graph's order, the contact share lam) in ``mode``."""
        x, u = self._at(t, y, mode)
        if mode == FLIGHT:
            return list(self.flight(t, x, u)), 0.0
        if mode == SLIDING:
            return self._sliding(t, x, u)
        return self._contact(t, x, u)[0], 1.0

    def derivative(self, t: float, y: Array, mode: str) -> Array:
        """dy/dt in ``mode`` (z and vz held at 0 in ``SLIDING``)."""
        rates, _ = self._rates(t, y, mode)
        out = np.array([rates[k] for k in self.from_graph])
        if mode == SLIDING:
            out[Z] = out[VZ] = 0.0
        return out

    def lift(self, t: float, y: Array) -> float:
        """a_on,z at z = 0 = vz (``ConeModel.lift``)."""
        x, u = self._at(t, y, SLIDING)
        return self._contact(t, x, u)[0][self.vz]

    def forces(self, t: float, y: Array, mode: str) -> tuple[Array, float]:
        """(contact forces (2, 3), contact share lam) in ``mode`` at (t, y): the fields'
        efforts, times lam in ``SLIDING``, none in ``FLIGHT``."""
        if mode == FLIGHT:
            return np.zeros((2, 3)), 0.0
        x, u = self._at(t, y, mode)
        share = self._sliding(t, x, u)[1] if mode == SLIDING else 1.0
        force = np.array(self._contact(t, x, u)[1]) * FIELD_SIGNS * share
        return force.reshape(2, 3), share


def _with_efforts(model: Model, name: str) -> Compiled:
    """A robot graph's dx/dt followed by its cone fields' efforts on ``FIELD_BONDS``."""
    eq = model.equations
    outputs = [*eq.derivatives, *(eq.efforts[bond] for bond in FIELD_BONDS)]
    return model.cached(name, outputs, "scalar")


def _prepared(compiled: Compiled, parameters: list[float]) -> Callable[..., tuple]:
    """``compiled`` as f(t, x, u), its parameters prepared once."""
    constants = compiled.prepare(parameters)
    evaluate = compiled.evaluate
    return lambda t, x, u: evaluate(t, x, constants, u)


@dataclass(frozen=True)
class ConeRun:
    """The cone law's solution on the sample grid: states (n, 12) in ``STATES``' order, every
    contact's forces (n, k, 3: normal, forward, lateral, N, ``Solution``; with rotational rows
    (n, 2, 5): and its torsional and rolling torques, N m), the contact share lam, the mode
    changes and right-hand sides."""

    t: Array
    states: Array
    force: Array
    share: Array
    mode_changes: int
    nfev: int

    @property
    def wheel_force(self) -> Array:
        """Each wheel's forces, its contact points' summed, shape (n, 2, width): (normal,
        forward, lateral) and, with rotational rows (one point per wheel), the torques."""
        n, k, width = self.force.shape
        return self.force.reshape(n, 2, k // 2, width).sum(axis=2)


def cone_modes(model: ConeModel | GraphConeModel) -> dict[str, Mode]:
    """The cone law's modes for ``bgmodel.hybrid`` (module docstring): with the normal dynamics,
    contact ends when z crosses 0 upwards (guarded just after its entry, which may be at the
    floor's surface going in), into a flight or, below the bounce speed, the sliding mode (or
    contact again where nothing lifts); a flight's landing is known (ballistic); the sliding
    mode ends when the on-contact lift a_on,z falls through 0. Without them: contact alone."""
    law = model.law

    def field(mode: str) -> Callable[[float, Array], Array]:
        return lambda t, y: model.derivative(t, y, mode)

    if not law.normal_dynamics:
        return {CONTACT: Mode(field(CONTACT))}

    def leave_floor(t: float, y: Array) -> tuple[str, Array]:
        y[Z] = 0.0
        if y[VZ] <= law.bounce_speed_m_s:
            mode = SLIDING if model.lift(t, y) > 0.0 else CONTACT
            y[VZ] = 0.0
            return mode, y
        return FLIGHT, y

    def landing(t: float, y: Array) -> tuple[float, Jump]:
        speed = float(y[VZ])  # ballistic: it lands after 2 vz / g at the speed it left

        def land(t_land: float, y_land: Array) -> tuple[str, Array]:
            y_land[Z], y_land[VZ] = 0.0, -speed
            return CONTACT, y_land

        return t + 2.0 * speed / law.parameters.gravity_m_s2, land

    upward = Guard(lambda t, y: y[Z], 1.0, leave_floor, start_guard_s=START_GUARD_S)
    holds = Guard(model.lift, -1.0, to_mode(CONTACT))
    return {
        CONTACT: Mode(field(CONTACT), [upward]),
        FLIGHT: Mode(field(FLIGHT), end=landing),
        SLIDING: Mode(field(SLIDING), [holds]),
    }


def _rest(law: ConeLaw) -> Array:
    """The robot at rest on the floor, sunk in by the rest sink."""
    y = np.zeros(len(STATES))
    y[Z] = -law.rest_sink_m
    return y


def run_cone_law(
    law: ConeLaw,
    left: Callable[[float], float],
    right: Callable[[float], float],
    sample_times_s: Array,
    breakpoints_s: list[float],
    method: str,
    rtol: float,
    atol: float,
    initial_state: Array | None = None,
) -> ConeRun:
    """Integrate the cone law over the sample grid (modes and events: module docstring), from
    rest on the floor at the rest sink unless ``initial_state`` (order ``STATES``) is given;
    its right-hand sides ``ConeModel``'s plain floats, or with ``law.in_graph`` the graph's
    (``GraphConeModel``)."""
    model = (GraphConeModel if law.in_graph else ConeModel)(law, left, right)
    y0 = _rest(law) if initial_state is None else np.array(initial_state, dtype=float)
    try:
        run = simulate_hybrid(
            cone_modes(model), CONTACT, y0, (0.0, float(sample_times_s[-1])), sample_times_s,
            breakpoints=breakpoints_s, method=method, rtol=rtol, atol=atol,
            max_mode_changes=MAX_MODE_CHANGES,
        )  # fmt: skip
    except ModeChangeLimitError as error:
        raise SimulationError("reference", error.time_s,
                              "cone law: too many contact mode changes") from error  # fmt: skip
    except SimulationFailedError as error:
        raise SimulationError("reference", error.time_s, error.reason) from error
    n = len(run.t)
    force = np.empty((n, 2 * law.points_per_wheel, model.force_width))
    share = np.empty(n)
    for k, (t, mode) in enumerate(zip(run.t, run.modes, strict=True)):
        force[k], share[k] = model.forces(float(t), run.y[:, k], mode)
    return ConeRun(run.t, np.ascontiguousarray(run.y.T), force, share, run.mode_changes, run.nfev)
