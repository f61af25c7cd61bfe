"""Drake's wheel-floor contact and SAP solver in closed form, for the paper's planar robot.

Derived from Drake 1.58's documentation and source (``SapHuntCrossleyConstraint``,
``SapSolver``; multibody/contact_solvers/sap/), each checked by a test against a simulation:

1. **Sink.** SAP's Hunt & Crossley constraint gives the normal impulse over a step as
   gamma_n / dt = k (x0 + dt x_dot)+ (1 + d x_dot)+, x the penetration. At rest x_dot = 0 and
   the impulse carries the wheel's load m g / 2 (the planar chassis has no roll, so the load
   splits evenly), so x = m g / (2 k) exactly, at any dt and any d. 0.049 mm at the defaults
   (k = 5e5 N/m), a quarter of MuJoCo's 0.21 mm.
2. **Rolling radius.** Drake puts a point contact's C between the two witness points, weighted
   by the geometries' stiffnesses; both are 2 k here, so C is half-way into the penetration and
   the wheel rolls without slip on r - x/2 (as in MuJoCo, whose contact point also sits at
   mid-penetration).
3. **Creep.** Friction is regularised: gamma_t = -mu gamma_n v_t / (|v_t|_s + eps), with the soft
   norm |v_t|_s = sqrt(|v_t|^2 + eps^2) - eps and eps = max(v_s, mu R_t n0) (v_s the stiction
   tolerance; SAP's own term mu R_t n0 is of order dt and far smaller here). For |v_t| << eps,
   |v_t|_s ~ |v_t|^2 / (2 eps) and gamma_t / dt ~ -(mu N / v_s) v_t: a linear creep damper
   mu N / v_s, 147 kN s/m per wheel at v_s = 1e-4 m/s (30x MuJoCo's 4.86 kN s/m).
4. **SAP's stopping tolerance: the 0.17% wheel-speed loss.** SAP stops its Newton iteration as
   soon as the momentum residual |grad l| <= eps_a + eps_r max(|p|, |j_c|), both norms weighted
   by diag(A)^(-1/2) (A = M + dt D, the mass matrix with the joint damping taken implicitly),
   and checks it first at its initial guess, the previous step's velocities. Approaching a
   steady state, the residual at that guess is the step's momentum change A dv, so once the
   scaled velocity change per step falls below eps_r (1e-6, not settable from pydrake) of the
   scaled momentum, SAP returns the previous velocities unchanged: the robot freezes short of
   its steady state. Driving straight (wheels at w, chassis at v = w r_e, r_e the rolling
   radius) both norms are proportional: |A^(1/2) dv| = dw sqrt(2 A_w + m r_e^2) and
   |A^(1/2) v| = w sqrt(2 A_w + m r_e^2), A_w = J + dt B the wheel's diagonal entry, so the
   freeze sets in where dw / dt = eps_r w / dt^2, i.e. where the net torque on the wheels,
   (2 A_w + m r_e^2) dw/dt / 2, equals eps_r (2 A_w + m r_e^2) w / (2 dt): an apparent extra
   damping
       B_sap = eps_r (2 A_w + m r_e^2) / (2 dt)      (2.06e-4 N m s at dt = 1 ms),
   and a steady wheel speed w = (k U / R) / (k^2 / R + B + B_sap), 16.638 rad/s instead of
   16.667 at 10 V. It grows as 1/dt (16.653, 16.638, 16.610 rad/s at 2, 1, 0.5 ms) and vanishes
   with the wheels in the air, where there is no constraint and SAP returns the free motion
   without iterating. So the Drake twin has no dt -> 0 limit at fixed eps_r: its error is its
   time step's C dt plus what SAP's stopping test leaves, which grows as dt shrinks and which
   the replica of its step computes (``ddxval_drake.sap``, ``ddxval_drake.simulator``).
"""

from __future__ import annotations

from ddxval.parameters import RobotParameters
from ddxval_drake.options import DrakeOptions

SAP_RELATIVE_TOLERANCE = 1.0e-6
"""SAP's optimality tolerance eps_r (SapSolverParameters::rel_tolerance, Drake 1.58 default)."""


def sink_m(parameters: RobotParameters, options: DrakeOptions) -> float:
    """Each wheel's static penetration m g / (2 k), m (item 1)."""
    return parameters.wheel_normal_load_N / options.point_contact_stiffness_N_m


def rolling_radius_m(parameters: RobotParameters, options: DrakeOptions) -> float:
    """The radius the wheel rolls on without slip, r - sink / 2, m (item 2)."""
    return parameters.wheel_radius_m - 0.5 * sink_m(parameters, options)


def creep_damping_N_s_per_m(parameters: RobotParameters, options: DrakeOptions) -> float:
    """The regularised friction's slope at zero slip, mu N / v_s, per wheel, N s/m (item 3)."""
    load = parameters.wheel_normal_load_N
    return parameters.friction_coefficient * load / options.stiction_tolerance_m_s


def sap_stopping_damping_Nm_s(parameters: RobotParameters, options: DrakeOptions) -> float:
    """The apparent wheel damping of SAP's stopping tolerance driving straight, N m s (item 4)."""
    p, dt = parameters, options.time_step_s
    wheel = p.rotor_inertia_kg_m2 + dt * p.viscous_friction_Nm_s_per_rad
    r_e = rolling_radius_m(p, options)
    return SAP_RELATIVE_TOLERANCE * (2.0 * wheel + p.mass_kg * r_e * r_e) / (2.0 * dt)


def steady_wheel_speed_rad_s(
    parameters: RobotParameters, options: DrakeOptions, voltage_V: float
) -> float:
    """The Drake twin's steady wheel speed driving straight at ``voltage_V`` (item 4), rad/s."""
    p = parameters
    k, resistance = p.motor_constant_Nm_per_A, p.resistance_ohm
    damping = p.viscous_friction_Nm_s_per_rad + sap_stopping_damping_Nm_s(p, options)
    return (k * voltage_V / resistance) / (k * k / resistance + damping)
