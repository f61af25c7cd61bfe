"""MuJoCo's noslip post-projection of the planar twin's wheel contacts, in closed form.

What MuJoCo does (its "Computation" chapter, "NoSlip"; its C source, ``engine_solver.c``:
``mj_solNoSlip``, and ``engine_forward.c``: ``mj_fwdConstraint``): after the main solver
(Newton, CG or PGS) has found a step's constraint forces, and only with ``noslip_iterations``
> 0, it sweeps Gauss-Seidel over the contacts' friction rows alone, one contact's block at a
time, each block's problem solved exactly (the least cost within the friction ellipse of the
contact's normal force, which stays the main solver's), with the friction rows' regularisers
taken out (R = 0): the block's matrix is A = J M^-1 J^T and its residual J qacc - aref. The
sweeps start from the main solver's forces and stop after ``noslip_iterations``, or as soon as
one improves the rows' cost by less than ``noslip_tolerance`` (scaled by 1/(meaninertia nv), as
the main solver's; the first sweep's improvement also counts the regularisers' cost 1/2 sum R f^2
that the main solver's forces carried, so it never stops there). The forces then give qacc.

Converged, inside the cone, every friction row holds J qacc = aref = -B J v: the soft contact's
law R f = aref - J qacc (``ddxval.soft_contact``) at R = 0, its creep B/R_f and contact mass
1/R_f both infinite, their ratio B kept. J qacc omits J-dot v: in chassis axes a wheel's rows
read (d v_p/dt - u omega, du/dt + v omega), v_p = -slip its contact point's forward sliding
velocity (``ddxval.reference.robot``), so each contact point's sliding becomes a first-order lag
of rate B, driven by the turn's cross terms::

    d slip_j/dt = -B slip_j - u omega,    du/dt = -B u - v omega,

(``noslip_steady_creep``: a steady turn keeps u = -v omega / B, the wheels still creeping
outwards, and slip = v omega^2 / B^2; a straight run from rest never slips at all: the rigid law
on the rolling radius r - s/2).

At a finite number of sweeps some creep is left. In chassis axes the rows of the planar twin
(``noslip_rows``: the centre of mass on the axle, so that M is diagonal) decouple: the two
wheels' longitudinal rows have A = [[a, b], [b, a]], a = 1/m + l^2/Iz + rho^2/J,
b = 1/m - l^2/Iz, and their lateral rows are one and the same row (the chassis' lateral speed),
A = (1/m) [[1, 1], [1, 1]]. A sweep solves the first contact's block, then the second's. With
e = f - f_hard the rows' error: the first block's update leaves e_1 = -(b/a) e_2, the second's
e_2 = -(b/a) e_1, so each sweep takes e_2 to (b/a)^2 e_2 (``noslip_leftover``), and the rows'
cost improvement falls by (b/a)^4 a sweep; the first block's lateral update alone sets the
lateral pair's sum to the hard one (it is all the dynamics sees of them).
"""

from __future__ import annotations

from dataclasses import dataclass

from ddxval.parameters import RobotParameters
from ddxval.soft_contact import SoftConstraint, soft_contact


@dataclass(frozen=True)
class NoslipRows:
    """The friction rows' A = J M^-1 J^T of the planar twin's two wheels, in chassis axes, 1/kg.

    Attributes:
        longitudinal_diagonal_1_kg: a = 1/m + l^2/Iz + rho^2/J, each longitudinal row's own.
        longitudinal_coupling_1_kg: b = 1/m - l^2/Iz, between the two longitudinal rows.
        lateral_1_kg: 1/m, every entry of the two (identical) lateral rows' block.
    """

    longitudinal_diagonal_1_kg: float
    longitudinal_coupling_1_kg: float
    lateral_1_kg: float

    @property
    def ratio(self) -> float:
        """b/a: how much of the other wheel's longitudinal error one block update leaves."""
        return self.longitudinal_coupling_1_kg / self.longitudinal_diagonal_1_kg

    @property
    def sweep_contraction(self) -> float:
        """(b/a)^2: the factor by which one sweep shrinks the longitudinal rows' error."""
        return self.ratio**2


def noslip_rows(parameters: RobotParameters, constraint: SoftConstraint) -> NoslipRows:
    """The planar twin's friction rows (module docstring), the wheels' contact points at their
    rest sink's lever rho = r - s/2 (the rolling radius of ``soft_contact``)."""
    p = parameters
    rho = soft_contact(p, constraint).rolling_radius_m
    yaw = p.half_axle_m**2 / p.yaw_inertia_kg_m2
    return NoslipRows(
        longitudinal_diagonal_1_kg=1.0 / p.mass_kg + yaw + rho**2 / p.rotor_inertia_kg_m2,
        longitudinal_coupling_1_kg=1.0 / p.mass_kg - yaw,
        lateral_1_kg=1.0 / p.mass_kg,
    )


def noslip_leftover(rows: NoslipRows, start_error_N: tuple[float, float],
                    sweeps: int) -> tuple[float, float]:  # fmt: skip
    """The longitudinal rows' error f - f_hard (first-swept wheel, last-swept wheel), N, after
    ``sweeps`` >= 1 full sweeps from the main solver's error ``start_error_N`` inside the cone:
    (-(b/a)^(2k-1) e_2, (b/a)^(2k) e_2), e_2 the last-swept wheel's start error (the first
    wheel's own is overwritten by its first update)."""
    if sweeps < 1:
        raise ValueError(f"sweeps = {sweeps}; at least one sweep")
    ratio, last = rows.ratio, start_error_N[1]
    return -(ratio ** (2 * sweeps - 1)) * last, ratio ** (2 * sweeps) * last


def noslip_steady_creep(speed_m_s: float, yaw_rate_rad_s: float,
                        damping_1_s: float) -> tuple[float, float]:  # fmt: skip
    """(u, slip) of a steady turn under converged noslip: the chassis' lateral speed
    u = -v omega / B (outwards) and each wheel's slip -u omega / B = v omega^2 / B^2, m/s (the
    rates of the module docstring's lags at zero)."""
    lateral = -speed_m_s * yaw_rate_rad_s / damping_1_s
    return lateral, -lateral * yaw_rate_rad_s / damping_1_s
