"""The free chassis' attitude in motion: what its pitch and roll rates do in the reference.

``reference.attitude`` places the chassis' inertial centre where its pitch dphi and roll psi
(functions of the wheels' lagged loads) carry it. As the loads move, the angles move at rates
(dphi', psi') that are functions of the lagged loads and their rates, micro-radians per second;
four things follow from them, each first order in the angles or their rates, and together they
are the step ``attitude rates`` (``ReferenceOptions.attitude_rates``):

- **the inertial centre's own motion**: the centre moves over the axle at (D', E') = (L dphi',
  -L psi') in the chassis' turning frame, so the floor must give the chassis' mass m the
  forces m (D'' - omega E', E'' + omega D') more (``reference.attitude``'s module docstring).
  The graph's loads' rates already hold the accelerations (the pitch load transfer carries
  them), and their own rates are not states: the centre's velocity over the axle is taken
  through a first-order lag of the sink's time constant tau_n, tau_n r' = (D', E') - r (the
  states ``centre_rate_x``, ``centre_rate_y``), and its rate r' stands for (D'', E''): the
  centre's velocity lags by tau_n, which leaves tau_n D' (nanometres) of its place;
- **the tilted spin**: rolled by psi, each wheel's axle leans, and its spin momentum I_s w has a
  part I_s w psi about the vertical; the robot's yaw momentum is what the floor gives it, so
  the chassis turns under a torque -I_s d(psi (w1 + w2))/dt more (I_s the wheel's own spin
  inertia, without a motor's or the joint's armature, which are no body's momentum);
- **the wheel joints' rate**: a wheel rolls at w, its rate about its axle's horizontal
  direction, and that is the chassis' pitch rate plus its joint's rate: the joint's damping,
  and the actuator, act on the joint's w - dphi', not on w. Each wheel takes the torque
  B dphi' back, and its actuator the command it needs to feel w - dphi': a DC motor's back-EMF
  k G (w - dphi') (its voltage k G dphi' more), a velocity servo's kv (s - G (w - dphi')) (its
  set speed G dphi' more); a torque motor feels no speed. (The armature resists the joint's
  acceleration, a dphi'' more: left out, 2% of the joints' shift on geared_spheres.)
- **sideways rolling**: every contact point lies (about) rho below its wheel's centre, so as the
  chassis rolls at psi' its contact points slide across at u + rho psi' (u the axle's lateral
  speed): each lateral row's creep pushes the chassis by -c rho psi' more (times the
  load-following creep's root^2, as its own force), and the axle rolls across, -rho psi. The
  contact mass' part, m_c rho psi'', is left out.
"""

from __future__ import annotations

from bgmodel.elements import Se, Sf
from bgmodel.expr import Expr, const, symbol
from bgmodel.graph import BondGraph, signal_symbol
from ddxval.reference.attitude import (
    CASTER_PITCH,
    angle_rates,
    angles,
    offsets,
)
from ddxval.reference.casters import CHASSIS, push_chassis

SIDES: dict[str, str] = {"1": "left", "2": "right"}
"""Wheel index -> its drive part's name, as ``reference.robot.SIDES`` (which imports this)."""


def pitch_and_roll_rates(g: BondGraph, pitched: bool = False) -> tuple[Expr, Expr]:
    """(dphi', psi'), rad/s, from the wheels' lagged loads' rates (``rolling_levers``'
    integrators ``load1``, ``load2``) and where ``pitched`` the casters' pitch's
    (``reference.attitude.caster_pitch``)."""
    caster = g.integrators[CASTER_PITCH][0] if pitched else None
    return angle_rates(g.integrators["load1"][0], g.integrators["load2"][0], caster)


def sideways_rolling_push(g: BondGraph, creep: Expr, scale: Expr) -> Expr:
    """The push on a lateral row's junction from its contact point sliding across at rho
    psi' (module docstring): -c rho psi', times ``scale`` (the load-following creep's root,
    1 without it: the row's transformer multiplies it by root once more)."""
    _, roll_rate = pitch_and_roll_rates(g)
    return -scale * creep * symbol("rho", "param") * roll_rate


def detect_wheel_torques(g: BondGraph) -> None:
    """The signals ``wheel_torque1``, ``wheel_torque2`` (the torques on the wheels' rotor
    inertias, J dw/dt), where the graph does not detect them yet."""
    for side, part in SIDES.items():
        if f"wheel_torque{side}" not in g.detectors:
            g.detect_effort(f"wheel_torque{side}", f"{part}.J")


def attitude_rates(g: BondGraph, drive_kind: str, pitched: bool = False) -> None:
    """The inertial centre's own motion, the tilted spin and the wheel joints' rate (module
    docstring) on a robot graph with the chassis' attitude (``pitched``: on two or more
    casters, ``reference.attitude.caster_pitch``); ``drive_kind`` the wheels' drive
    (``reference.actuators.DRIVE_KINDS``)."""
    pitch_rate, roll_rate = pitch_and_roll_rates(g, pitched)
    along, across = _centre_motion(g, pitch_rate, roll_rate)
    ahead, beside = offsets(pitched)
    centre = symbol("d", "param") + ahead  # the inertial centre, ahead of the axle
    yaw = centre * across - beside * along + _tilted_spin_torque(g, roll_rate)
    push_chassis(g, "Se_attitude_rate", along, across, yaw)
    _joint_rates(g, drive_kind, pitch_rate)


def _centre_motion(g: BondGraph, pitch_rate: Expr, roll_rate: Expr) -> tuple[Expr, Expr]:
    """The forces along and across the chassis of its inertial centre's own motion, its
    velocity over the axle lagged by tau_n (module docstring)."""
    height, lag, mass = (symbol(name, "param") for name in ("h_i", "tau_n", "m"))
    omega = signal_symbol(f"{CHASSIS}.theta_dot")
    rates = []
    for axis, rate in (("x", height * pitch_rate), ("y", -height * roll_rate)):
        lagged = symbol(f"centre_rate_{axis}", "state")
        change = (rate - lagged) / lag
        g.integrate(f"centre_rate_{axis}", change)
        rates.append((lagged, change))
    (ahead, ahead_change), (beside, beside_change) = rates
    return -mass * (ahead_change - omega * beside), -mass * (beside_change + omega * ahead)


def _tilted_spin_torque(g: BondGraph, roll_rate: Expr) -> Expr:
    """-I_s d(psi (w1 + w2))/dt, the wheels' accelerations from the torques on their rotor
    inertias (signals ``wheel_torque1``, ``wheel_torque2``, detected here where the pitch
    load transfer has not)."""
    _, roll = angles()
    spin_inertia, rotor = g.param("I_s", 0.0), symbol("J", "param")
    spins: Expr = const(0.0)
    accelerations: Expr = const(0.0)
    detect_wheel_torques(g)
    for side, part in SIDES.items():
        spins = spins + signal_symbol(f"{part}.w")
        accelerations = accelerations + signal_symbol(f"wheel_torque{side}") / rotor
    return -spin_inertia * (roll_rate * spins + roll * accelerations)


def _joint_rates(g: BondGraph, drive_kind: str, pitch_rate: Expr) -> None:
    """Each wheel's damping and actuator on its joint's rate w - dphi' (module docstring):
    Se:B dphi' on its spin junction, and a DC motor's Se:k G dphi' on its current's junction,
    a velocity servo's Sf:G dphi' into its set speed's."""
    damping = symbol("B", "param")
    gear = const(1.0) if drive_kind == "paper" else symbol("gear", "param")
    for side, part in SIDES.items():
        g.add(Se(f"Se_joint{side}", damping * pitch_rate))
        g.bond(f"Se_joint{side}", f"{part}.1_w")
        if drive_kind in ("paper", "dcmotor"):
            g.add(Se(f"Se_emf{side}", symbol("k", "param") * gear * pitch_rate))
            g.bond(f"Se_emf{side}", f"{part}.1_i")
        elif drive_kind == "velocity":
            g.add(Sf(f"Sf_set{side}", gear * pitch_rate))
            g.bond(f"Sf_set{side}", f"{part}.0_a")
