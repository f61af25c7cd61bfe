"""MuJoCo's noslip, converged, as the robot graph's wheel contacts: hard friction rows.

MuJoCo's noslip sweeps (``ddxval.noslip``) take the friction rows' regularisers out: converged,
inside the friction cone, each row holds J qacc = aref = -B J v, the soft law's
R f = aref - J qacc at R_f = 0. The rows' forces are then whatever the constraints need, and
each contact point's sliding velocity follows a law of its own: with J qacc in chassis axes
(d v_p/dt - u omega, du/dt + v omega), v_p = -slip (J-dot v omitted, ``reference.robot``),

    d slip_j/dt = -B slip_j - u omega,    du/dt = -B u - v omega.

In the graph each wheel's contact junction 0_F, where the flows balance as
rho w_j -+ l theta_dot - v = slip_j, takes a flow source Sf:slip_j of the state slip_j in place
of the soft law's creep and contact inertia; the chassis' lateral junction 1_u takes one flow
source Sf:u of the state u in place of both wheels' lateral rows (the two rows are one and the
same in the planar twin: the chassis' lateral speed). The sources impose the wheels' and the
chassis' lateral motion: the engine eliminates the storage they make dependent (as for the
rigid law, which this becomes as B grows without bound: slip = u = 0), and each source's effort
is the force its rows carry. The lateral pair's split between the wheels is left open by the
constraint (the twin's sweeps give the whole correction to the first wheel it visits): each
wheel is given half.
"""

from __future__ import annotations

from bgmodel.elements import Sf
from bgmodel.expr import Expr, symbol
from bgmodel.graph import BondGraph, signal_symbol

CHASSIS = "chassis"
LATERAL_BOND = "lat_ns"
"""The bond of the lateral source: its effort is the chassis' whole lateral ground force."""


def _chassis(name: str) -> Expr:
    return signal_symbol(f"{CHASSIS}.{name}")


def hard_friction_rows(g: BondGraph, sides: tuple[str, ...], damping: Expr) -> None:
    """The hard rows (module docstring) on a robot graph whose wheels ``sides`` are joined at
    their 0_F and whose chassis has a lateral junction, ``damping`` B (1/s).

    Each wheel: Sf on its 0_F of flow -slip (the bond points into the junction, where the soft
    law's creep takes slip out), slip a state with d slip/dt = -B slip - u theta_dot. Both
    wheels' lateral row: Sf on the chassis' lateral junction of flow u, a state with
    du/dt = -B u - v theta_dot.
    """
    for side in sides:
        name = f"slip_ns{side}"
        slip = symbol(name, "state")
        g.integrate(name, -damping * slip - _chassis("u") * _chassis("theta_dot"))
        g.add(Sf(f"Sf_slip{side}", -slip))
        g.bond(f"Sf_slip{side}", f"0_F{side}", name=f"slip{side}")
    lateral = symbol("u_ns", "state")
    g.integrate("u_ns", -damping * lateral - _chassis("v") * _chassis("theta_dot"))
    g.add(Sf("Sf_lat", lateral))
    g.bond("Sf_lat", f"{CHASSIS}.lateral", name=LATERAL_BOND)
