"""MuJoCo's torsional and rolling friction on the planar twin's wheels, in closed form.

A wheel contact of ``condim`` 4 has, beside its normal row and two sliding rows, a torsional row
that resists the wheel's turning about the floor's normal; ``condim`` 6 adds two rolling rows that
resist its rotation about the floor's two tangents. Where that comes from (MuJoCo's C source:
``engine_collision_driver.c``: ``mj_contactParam``, ``mj_setContact``; ``engine_core_constraint.c``:
``mj_assignFriction``, ``mj_instantiateContact``, ``mj_diagApprox``, ``mj_makeImpedance``,
``mj_constraintUpdate_impl``):

- The contact's friction is the 5-vector (mu, mu, mu_s, mu_r, mu_r), unpacked from the wheel
  geom's (sliding, torsional, rolling) (priority 1: the wheel's), each raised to at least
  ``MIN_FRICTION`` (mjMINMU); a row j has the coefficient friction[j - 1].
- Rows 4 to 6 are the contact frame's normal and tangents times the relative rotational Jacobian
  (``jacdifr``): the wheel's angular velocity about the normal, then about both tangents. In the
  planar twin (slides x, y, z, a yaw hinge; the wheel hinge's axis is the chassis' horizontal
  axle) the wheel turns about the normal at the chassis' yaw rate omega, whatever it spins, and
  its angular velocity in the floor's plane is its spin w about the axle: the torsional row is
  J nu = omega, and the rolling pair, isotropic (both mu_r) and so free to be written in any
  tangent axes, is (w, 0) in the axle's and the heading's. Neither has a J-dot v term to omit:
  J qacc is omega' and w' exactly.
- Regularisers: ``mj_diagApprox`` gives the rotational rows the bodies' rotational
  ``body_invweight0``, but ``mj_makeImpedance`` then sets every friction row's R from the first
  one's, R_j = R_1 mu^2 / mu_j^2 (R_1 = R_n / impratio), so the rotational weight never counts:
  1/R_j = (1/R_1) l_j^2 with l_j = mu_j / mu. Friction rows have K = 0, so aref_j = -B (J_j nu).
- The elliptic cone (``mj_constraintUpdate_impl``) maps jar to U = (mu_reg jar_n, mu_j jar_j)
  and T = |(U_1 .. U_dim-1)|: written in the scaled rows y_j = l_j jar_j (a rotational row of
  Jacobian l_j J_j and reference l_j aref_j), every tangential row has weight 1/R_1 and the cost
  is the condim-3 cone's with dim - 1 isotropic tangential components: a rotational row is a
  sliding row of lever l_j, the force g_j it carries making the torque l_j g_j. Hence:

  - inside the cone (every row its own damper): torque_j = -(B/R_j) (J_j nu) - (1/R_j) J_j qacc
    = -l_j^2 (c J_j nu + m_c J_j qacc), c = B/R_1 and m_c = 1/R_1 the sliding rows' creep
    damping and contact mass (``ddxval.soft_contact``);
  - the cone: sum_j (f_j / mu_j)^2 <= f_n^2 over the sliding forces and the torques, so a
    torsional torque near its cap mu_s f_n leaves the wheel little sliding friction; on the
    cone's surface each force is proportional to mu_j^2 jar_j (f_j = -f_n mu_j^2 jar_j / T).

For this robot: the torsional row damps the chassis' yaw on both wheels alike, the rolling row
each wheel's spin. Alone in the cone a row saturates where its damper's torque reaches
mu_j f_n, at the rate mu_j f_n / (c l_j^2) (``RotationalRow.saturation_rate_rad_s``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ddxval.errors import ParameterError
from ddxval.soft_contact import SoftContact

MIN_FRICTION = 1e-5
"""MuJoCo's mjMINMU: every component of a contact's friction is at least this."""
TORSIONAL_CONDIM = 4
ROLLING_CONDIM = 6
"""The smallest contact dimensionality with a torsional (rolling) row."""


def contact_frictions_m(condim: int, torsional_m: float, rolling_m: float) -> tuple[float, float]:
    """(mu_s, mu_r): the torsional and rolling friction a contact of dimensionality ``condim``
    uses, m (the geoms' friction[1] and friction[2], each at least ``MIN_FRICTION``), 0 where it
    has no such row (condim 3: neither; 4: no rolling)."""
    torsional = max(MIN_FRICTION, torsional_m) if condim >= TORSIONAL_CONDIM else 0.0
    rolling = max(MIN_FRICTION, rolling_m) if condim >= ROLLING_CONDIM else 0.0
    return torsional, rolling


def row_lever_m(friction_m: float, mu: float) -> float:
    """l_j = mu_j / mu: the lever of a rotational row written as a sliding row (module
    docstring), m; 0 for no row."""
    if not (math.isfinite(friction_m) and friction_m >= 0.0):
        raise ParameterError("friction_m", friction_m, "a finite number >= 0", "rotational row")
    return friction_m / mu


@dataclass(frozen=True)
class RotationalRow:
    """One wheel's torsional or rolling row inside the friction cone, and its cap.

    Attributes:
        friction_m: mu_j, the row's friction coefficient (torque per newton of normal force), m.
        lever_m: l_j = mu_j / mu.
        damping_N_m_s: B / R_j = c l_j^2, the torque per unit rate of its J nu, N m s/rad.
        inertia_kg_m2: 1 / R_j = m_c l_j^2, its weight on J qacc, kg m^2.
        torque_cap_N_m: mu_j f_n at the wheel's rest load: the most it can carry alone.
    """

    friction_m: float
    lever_m: float
    damping_N_m_s: float
    inertia_kg_m2: float
    torque_cap_N_m: float

    @property
    def saturation_rate_rad_s(self) -> float:
        """The rate of J nu above which the damper alone would leave the cone (steady, J qacc
        = 0): mu_j f_n / (c l_j^2) = mu^2 f_n / (c mu_j), rad/s."""
        return self.torque_cap_N_m / self.damping_N_m_s


def rotational_row(contact: SoftContact, friction_m: float, mu: float,
                   normal_load_N: float) -> RotationalRow:  # fmt: skip
    """A wheel's rotational row of friction ``friction_m`` (> 0) on a contact with the
    coefficients ``contact`` (``ddxval.soft_contact.soft_contact``), sliding friction ``mu``,
    carrying ``normal_load_N``."""
    if not friction_m > 0.0:
        raise ParameterError("friction_m", friction_m, "a finite number > 0", "rotational row")
    lever = row_lever_m(friction_m, mu)
    return RotationalRow(
        friction_m=friction_m,
        lever_m=lever,
        damping_N_m_s=contact.creep_damping_N_s_per_m * lever * lever,
        inertia_kg_m2=contact.contact_mass_kg * lever * lever,
        torque_cap_N_m=friction_m * normal_load_N,
    )
