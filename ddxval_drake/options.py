"""The Drake twin's options: how it simulates a scenario (each of these changes the answer)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

from ddxval.errors import ParameterError
from ddxval.scenario import check_one_of, check_positive

Approximation = Literal["lagged", "similar"]
APPROXIMATIONS: tuple[str, ...] = get_args(Approximation)
MAX_TIME_STEP_S = 0.01
WHERE = "drake options"


@dataclass(frozen=True)
class DrakeOptions:
    """How the Drake twin simulates a scenario.

    The wheel-floor contact is Drake's compliant point contact (hydroelastic off) with
    Hunt & Crossley dissipation, solved by SAP in one of its two convex Hunt & Crossley
    approximations; the chassis is planar (a vertical slide and a planar x, y, yaw joint), the
    twin's ``planar`` variant.

    Attributes:
        time_step_s: the discrete plant's (and the motors') update period, 0 < dt <= 0.01.
        contact_approximation: SAP's convex approximation of Hunt & Crossley contact:
            ``lagged`` (friction bounded by the previous step's normal impulse; Drake's default)
            or ``similar`` (by the current one, with the convex model's normal-tangential
            coupling).
        point_contact_stiffness_N_m: stiffness k of the wheel-floor pair, N/m (each geometry
            gets 2 k, which Drake combines in series to k).
        hunt_crossley_dissipation_s_m: Hunt & Crossley dissipation d, s/m: the normal force is
            k x (1 + d x_dot).
        stiction_tolerance_m_s: Drake's friction regularisation v_s, m/s: below it friction
            grows linearly with the sliding speed (a creep damper of slope mu N / v_s).
    """

    time_step_s: float = 0.001
    contact_approximation: Approximation = "lagged"
    point_contact_stiffness_N_m: float = 5.0e5
    hunt_crossley_dissipation_s_m: float = 50.0
    stiction_tolerance_m_s: float = 1.0e-4

    def __post_init__(self) -> None:
        check_positive(WHERE, "time_step_s", self.time_step_s)
        if self.time_step_s > MAX_TIME_STEP_S:
            allowed = f"0 < time_step_s <= {MAX_TIME_STEP_S}"
            raise ParameterError("time_step_s", self.time_step_s, allowed, WHERE)
        check_one_of(WHERE, "contact_approximation", self.contact_approximation, APPROXIMATIONS)
        check_positive(WHERE, "point_contact_stiffness_N_m", self.point_contact_stiffness_N_m)
        check_positive(WHERE, "stiction_tolerance_m_s", self.stiction_tolerance_m_s)
        d = self.hunt_crossley_dissipation_s_m
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d < 0:
            raise ParameterError("hunt_crossley_dissipation_s_m", d, "a finite number >= 0", WHERE)
