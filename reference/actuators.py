"""A user's robot's wheel drives as bond-graph parts: MuJoCo's actuators behind the gear.

Each part runs from its command to the wheel rim, like the paper's ``motor_and_wheel``, and has
the same ports and detectors (port ``rim``; detectors ``w``, the wheel's forward speed, and for
a DC motor ``i``, its current), so that the robot's graph joins it to the chassis the same way.
MuJoCo's actuator force acts on the actuator's velocity v_a = gear w and the wheel feels
gear x force: in the graph a transformer TF:gear between the actuator's side and the wheel's
1_w (with the wheel's rotor inertia J, armature included, and viscous friction B):

- ``dcmotor``: ``Se:U -> 1_i (I:L, R:R) -> GY:k -> TF:gear -> 1_w``, MuJoCo's DC motor: the
  current i with L di/dt = U - R i - k v_a and force k i;
- ``motor``: ``Se:u -> TF:gain -> TF:gear -> 1_w``, a torque source behind the gear: force
  gain u (N m at the actuator), clamped to its force range before it reaches the source;
- ``velocity``: ``Sf:u -> TF:set -> 0_a (R:kv) -> TF:gear -> 1_w``, MuJoCo's velocity servo
  (``general`` with gain g and bias -kv v_a): the set speed s = (g / kv) u flows into 0_a,
  whose resistor carries s - v_a, so that its effort, the force, is kv (s - v_a) = g u - kv v_a;
  with a force range, R:kv's law is that force clamped to it.

All parts are in the wheel's forward sense (``command_input``): a wheel whose positive command
drives it backward (``Robot.left_direction`` -1: its axis or gear mirrored) gets the command
negated, its speed and current read negated; the gear is its magnitude. The command is clamped
to ``ctrlrange`` first, as MuJoCo clamps ``ctrl``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from numpy.typing import ArrayLike, NDArray

from bgmodel.elements import GY, TF, I, Input, OneJunction, R, Se, Sf, ZeroJunction
from bgmodel.expr import Expr, maximum, minimum
from bgmodel.graph import BondGraph
from ddxval.robot_file import Actuator, Robot
from ddxval.voltage import VoltageProfile

DriveKind = Literal["paper", "dcmotor", "motor", "velocity"]
DRIVE_KINDS: tuple[str, ...] = get_args(DriveKind)
"""``paper``: the paper's DC motor without gear (``reference.robot.motor_and_wheel``); the others
MuJoCo's actuators of a user's robot."""
DRIVE_PARAMETERS: dict[str, tuple[str, ...]] = {
    "paper": (),
    "dcmotor": ("gear",),
    "motor": ("gain", "gear"),
    "velocity": ("kv", "set", "gear"),
}
"""The drive's own shared parameters beside the robot's L, R, k, J, B, r."""


@dataclass(frozen=True)
class Drive:
    """Which drive part a robot's graph uses (part of its structure: ``GraphStructure``).

    Attributes:
        kind: ``DRIVE_KINDS``.
        force_limited: a velocity servo whose force is clamped to a range (the clamp is then in
            R:kv's law; a torque motor's is on its command, outside the graph).
    """

    kind: DriveKind = "paper"
    force_limited: bool = False

    def __post_init__(self) -> None:
        if self.kind not in DRIVE_KINDS:
            raise ValueError(f"drive kind {self.kind!r}; allowed: {', '.join(DRIVE_KINDS)}")
        if self.force_limited and self.kind != "velocity":
            raise ValueError("only a velocity servo's force limit is part of the graph")


PAPER_DRIVE = Drive()


def drive_of(robot: Robot | None) -> Drive:
    """The drive part of a robot (the paper's without one)."""
    if robot is None:
        return PAPER_DRIVE
    actuator = robot.actuator
    return Drive(actuator.kind, actuator.kind == "velocity" and actuator.force_range is not None)


def command_source(kind: DriveKind) -> str:
    """The name of a drive part's command source (its input)."""
    return "U" if kind in ("paper", "dcmotor") else "u"


def drive_part(drive: Drive) -> BondGraph:
    """The drive part (module docstring); its parameters' values are the robot's, set per
    simulation (``drive_values``), 1 until then."""
    part = BondGraph(f"{drive.kind} and wheel")
    gear = part.param("gear", 1.0)
    part.add(OneJunction("1_w"), I("J", 1.0), R("B", 1.0), TF("TF_r", part.param("r", 1.0)),
             TF("TF_gear", 1.0 / gear))  # fmt: skip
    if drive.kind == "dcmotor":
        part.add(Se("U", Input()), OneJunction("1_i"), I("L", 1.0), R("R", 1.0), GY("k", 1.0))
        chain = (("U", "1_i"), ("1_i", "L"), ("1_i", "R"), ("1_i", "k"), ("k", "TF_gear"))
        part.detect_flow("i", "1_i")
    elif drive.kind == "motor":
        part.add(Se("u", Input()), TF("TF_gain", 1.0 / part.param("gain", 1.0)))
        chain = (("u", "TF_gain"), ("TF_gain", "TF_gear"))
    elif drive.kind == "velocity":
        kv = part.param("kv", 1.0)
        part.add(Sf("u", Input()), TF("TF_set", 1.0 / part.param("set", 1.0)),
                 ZeroJunction("0_a"), _servo(kv, part, drive.force_limited))  # fmt: skip
        chain = (("u", "TF_set"), ("TF_set", "0_a"), ("0_a", "R_kv"), ("0_a", "TF_gear"))
    else:
        raise ValueError("the paper's drive is reference.robot.motor_and_wheel")
    for tail, head in (*chain, ("TF_gear", "1_w"), ("1_w", "J"), ("1_w", "B"), ("1_w", "TF_r")):
        part.bond(tail, head)
    part.detect_flow("w", "1_w")
    part.port("rim", "TF_r")
    return part


def _servo(kv: Expr, part: BondGraph, limited: bool) -> object:
    """R:kv of the velocity servo, its force clamped to [f_low, f_high] where ``limited``."""
    if not limited:
        return R("R_kv", kv)
    low, high = part.param("f_low", -1.0), part.param("f_high", 1.0)
    return R("R_kv", effort_of_flow=lambda flow: minimum(maximum(kv * flow, low), high))


def drive_values(robot: Robot) -> dict[str, float]:
    """The robot's drive parameters by graph name, shared ones and each side's own (the force
    limits of a velocity servo, in each wheel's forward sense)."""
    a = robot.actuator
    values = {"gear": abs(a.gear), "J": robot.spin_inertia_kg_m2, "B": a.damping_Nm_s_per_rad}
    if a.kind == "dcmotor":
        values |= {"L": a.inductance_H, "R": a.resistance_ohm, "k": a.motor_constant_Nm_per_A}
    elif a.kind == "motor":
        values["gain"] = a.gain
    else:
        values |= {"kv": a.damping_gain_Nm_s_per_rad, "set": a.gain / a.damping_gain_Nm_s_per_rad}
        if a.force_range is not None:
            for part, sign in (("left", robot.left_direction), ("right", robot.right_direction)):
                low, high = sorted(sign * f for f in a.force_range)
                values |= {f"{part}.f_low": low, f"{part}.f_high": high}
    return values


def command_input(profile: VoltageProfile, actuator: Actuator,
                  direction: int) -> Callable[[ArrayLike], NDArray[np.float64]]:  # fmt: skip
    """The command a drive part's source takes at t (a time or an array of them): the
    scenario's command clamped to the actuator's ``ctrlrange``, then (a torque motor) its force
    gain u clamped to its force range, in the wheel's forward sense (``direction``)."""
    low, high = actuator.control_range or (-math.inf, math.inf)
    force = actuator.force_range if actuator.kind == "motor" else None

    def command(t: ArrayLike) -> NDArray[np.float64]:
        if isinstance(t, float):  # one time, as a solver asks: floats, no arrays made
            u = min(max(float(profile(t)), low), high)
            if force is not None:
                u = min(max(actuator.gain * u, force[0]), force[1]) / actuator.gain
            return direction * u  # type: ignore[return-value]
        u = np.clip(profile(t), low, high)
        if force is not None:
            u = np.clip(actuator.gain * u, *force) / actuator.gain
        return direction * u

    return command


def wheel_sense(robot: Robot, side: int) -> int:
    """+1 where the wheel's joint turns forward with a positive joint speed, -1 where it turns
    backward (its axis mirrored): the direction of its command over the sign of its gear."""
    direction = robot.left_direction if side == 1 else robot.right_direction
    return direction * (1 if robot.actuator.gear > 0 else -1)
