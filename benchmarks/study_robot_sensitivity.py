"""How a free robot's budget residual responds to the robot's own properties: the budget of
``bench_robot``'s 10 s ramped turn on variants of the robot's MJCF file.

Each variant changes one property of the file (through ``mujoco.MjSpec``, found by structure:
the chassis is the body with a free joint, the casters the bodies on ball joints) and the
whole budget runs again on it, reference built from the variant by the importer. A cause the
budget leaves out shows how it scales: a yaw torque the reference misses moves the heading by
torque / yaw inertia (the residual times the robot's yaw inertia I_z, the importer's about its
centre of mass, then stays put as I_z changes), an effect of the centre of mass' height
vanishes with it, and a caster that is not involved changes nothing when it becomes a
frictionless slider.

Variants: the file as written (its round trip through ``MjSpec`` must give the budget's own
residual), the chassis' yaw inertia x1.2, its roll inertia x2, its centre of mass on the
axle's height and twice as high above it, each ball caster replaced by a frictionless
sphere of the same size and mass fixed to its parent (condim 1, priority 1), and each ball
caster with its mass but nearly no inertia (its rolling mass gone, its contact as it was), the
wheel joints' damping halved and their armature removed, the wheels' inertia doubled, the
chassis' mass and inertia doubled (together and each alone), the wheels' mass doubled,
every contact's time constant halved and made 1.5 times as long, every contact's damping ratio
times 0.7 and 1.4, and gravity halved.
``--duration`` runs the turn for another time than ``bench_robot``'s 10 s (a cause that acts
in the steady turn grows with it), ``--commands`` with other steady commands (equal ones: a
straight run).

    python benchmarks/study_robot_sensitivity.py [--robot geared_spheres] [--duration 10]
                                                 [--commands LEFT RIGHT] [--only NAME]
"""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Callable
from pathlib import Path

import mujoco
from bench_robot import COMMANDS, DURATION_S, ROBOTS, robot_scenario, suite_item

from ddxval.compare.cli import process_settings
from ddxval.scenario import Scenario

Variant = Callable[[mujoco.MjSpec], None]
"""An edit of the robot's model specification, in place."""


def _chassis(spec: mujoco.MjSpec) -> mujoco.MjsBody:
    """The body on a free joint, with its inertia given explicitly (the variants scale it)."""
    for body in spec.bodies:
        if any(joint.type == mujoco.mjtJoint.mjJNT_FREE for joint in body.joints):
            if not body.explicitinertial:
                raise SystemExit(f"body {body.name!r}: the study needs its <inertial> given")
            return body
    raise SystemExit("no body on a free joint: the study varies a free robot")


def _scaled(index: int, factor: float, what: str) -> Variant:
    """The chassis' principal inertia ``index`` (0 roll, 2 yaw) times ``factor``."""

    def edit(spec: mujoco.MjSpec) -> None:
        inertia = _chassis(spec).inertia
        inertia[index] *= factor
        a, b, c = sorted(inertia)
        if a + b < c:
            raise SystemExit(f"{what} x{factor:g}: the inertia {list(inertia)} breaks A + B >= C")

    return edit


def _height(factor: float) -> Variant:
    """The chassis' centre of mass at ``factor`` times its height above its frame's origin."""

    def edit(spec: mujoco.MjSpec) -> None:
        _chassis(spec).ipos[2] *= factor

    return edit


def _slider_casters(spec: mujoco.MjSpec) -> None:
    """Each body on a ball joint (a ball caster) becomes a frictionless sphere of its geom's
    size and mass fixed to its parent at the same place."""
    balls = [b for b in spec.bodies if any(j.type == mujoco.mjtJoint.mjJNT_BALL for j in b.joints)]
    if not balls:
        raise SystemExit("no ball caster to replace")
    for body in balls:
        (geom,) = body.geoms
        parent = body.parent
        parent.add_geom(name=f"{body.name}_slider", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                        size=geom.size, pos=body.pos + geom.pos, mass=geom.mass,
                        condim=1, priority=1)  # fmt: skip
        spec.delete(body)


def _spinless_balls(spec: mujoco.MjSpec) -> None:
    """Each ball caster keeps its mass and place but nearly no inertia (``SPINLESS_KG_M2``):
    its rolling mass I_b / r_b^2 all but vanishes, and with it what its spin does."""
    balls = [b for b in spec.bodies if any(j.type == mujoco.mjtJoint.mjJNT_BALL for j in b.joints)]
    if not balls:
        raise SystemExit("no ball caster to make spinless")
    for body in balls:
        (geom,) = body.geoms
        body.explicitinertial = True
        body.mass, body.ipos, body.inertia = geom.mass, geom.pos, [SPINLESS_KG_M2] * 3


def _wheel_joints(field: str, factor: float) -> Variant:
    """Each hinge's (the wheels' joints') ``field`` (damping, armature) times ``factor``."""

    def edit(spec: mujoco.MjSpec) -> None:
        for joint in spec.joints:
            if joint.type == mujoco.mjtJoint.mjJNT_HINGE:
                setattr(joint, field, getattr(joint, field) * factor)

    return edit


def _wheels(spec: mujoco.MjSpec) -> list[mujoco.MjsBody]:
    """The bodies on hinges (the wheels), each with its inertia given explicitly (the variants
    scale it)."""
    wheels = [b for b in spec.bodies if any(j.type == mujoco.mjtJoint.mjJNT_HINGE
                                            for j in b.joints)]  # fmt: skip
    for body in wheels:
        if not body.explicitinertial:
            raise SystemExit(f"body {body.name!r}: the study needs its <inertial> given")
    return wheels


def _wheel_inertia(factor: float) -> Variant:
    """Each wheel's principal inertia times ``factor``."""

    def edit(spec: mujoco.MjSpec) -> None:
        for body in _wheels(spec):
            body.inertia = [value * factor for value in body.inertia]

    return edit


def _chassis_mass(mass: float, inertia: float) -> Variant:
    """The chassis' mass times ``mass`` and its inertia times ``inertia`` (both: its shape,
    and so its radii of gyration, kept)."""

    def edit(spec: mujoco.MjSpec) -> None:
        chassis = _chassis(spec)
        chassis.mass *= mass
        chassis.inertia = [inertia * value for value in chassis.inertia]

    return edit


def _wheel_mass(spec: mujoco.MjSpec) -> None:
    """Each wheel's mass doubled, its inertia kept."""
    for body in _wheels(spec):
        body.mass *= 2.0


def _solref(index: int, factor: float) -> Variant:
    """Every geom's contact solref number ``index`` times ``factor``: 0 its time constant (the
    contacts sink factor^2 as deep and creep factor as far), 1 its damping ratio (their
    stiffness, and with it their sinks and the sinks' lag, go as 1 / factor^2; their damping B,
    creep and contact mass are kept)."""

    def edit(spec: mujoco.MjSpec) -> None:
        for geom in spec.geoms:
            solref = list(geom.solref)
            solref[index] *= factor
            geom.solref = solref

    return edit


def _gravity(factor: float) -> Variant:
    """Gravity times ``factor``: every load and sink scales with it, MuJoCo's creep per unit
    of force (the time constant over the contact's mass) does not."""

    def edit(spec: mujoco.MjSpec) -> None:
        spec.option.gravity = [factor * value for value in spec.option.gravity]

    return edit


SPINLESS_KG_M2 = 1e-7
"""A spinless ball's inertia, kg m^2: 0.3% of geared_spheres' 3.6e-5."""

VARIANTS: dict[str, Variant] = {
    "as written": lambda spec: None,
    "yaw inertia x1.2": _scaled(2, 1.2, "yaw inertia"),
    "roll inertia x2": _scaled(0, 2.0, "roll inertia"),
    "centre of mass at the axle's height": _height(0.0),
    "centre of mass twice as high": _height(2.0),
    "ball casters as frictionless sliders": _slider_casters,
    "ball casters without spin inertia": _spinless_balls,
    "wheel joints' damping x0.5": _wheel_joints("damping", 0.5),
    "wheel joints without armature": _wheel_joints("armature", 0.0),
    "wheels' inertia x2": _wheel_inertia(2.0),
    "chassis' mass and inertia x2": _chassis_mass(2.0, 2.0),
    "chassis' mass x2": _chassis_mass(2.0, 1.0),
    "chassis' inertia x2": _chassis_mass(1.0, 2.0),
    "wheels' mass x2": _wheel_mass,
    "contacts' time constant x0.5": _solref(0, 0.5),
    "contacts' time constant x1.5": _solref(0, 1.5),
    "contacts' damping ratio x0.7": _solref(1, 0.7),
    "contacts' damping ratio x1.4": _solref(1, 1.4),
    "gravity x0.5": _gravity(0.5),
}


def variant_scenario(robot: str, variant: Variant, directory: Path,
                     duration_s: float = DURATION_S,
                     commands: tuple[float, float] | None = None) -> Scenario:  # fmt: skip
    """The robot's turn on its file edited by ``variant`` (written to ``directory``), at
    ``commands`` (``bench_robot``'s by default)."""
    spec = mujoco.MjSpec.from_file(str(ROBOTS / f"{robot}.xml"))
    variant(spec)
    (directory / f"{robot}.xml").write_text(spec.to_xml())
    return robot_scenario(robot, directory, duration_s, commands)[0]


def residual(scenario: Scenario) -> tuple[float, float, float, float]:
    """(residual, along, across, m; the robot's yaw inertia, kg m^2) of a turn's budget."""
    budget = suite_item(scenario).budget
    last = budget.steps[-1]
    return (budget.residual_m, last.remaining_along_m, last.remaining_cross_m,
            scenario.parameters.yaw_inertia_kg_m2)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", choices=sorted(COMMANDS), default="geared_spheres")
    parser.add_argument("--duration", type=float, default=DURATION_S,
                        help="the turn's duration, s (default: bench_robot's)")
    parser.add_argument("--commands", type=float, nargs=2, metavar=("LEFT", "RIGHT"),
                        help="the steady commands, in the actuators' unit (default: "
                             "bench_robot's)")
    parser.add_argument("--only", choices=sorted(VARIANTS), action="append",
                        help="this variant alone (repeatable)")
    args = parser.parse_args()
    process_settings()
    commands = COMMANDS[args.robot] if args.commands is None else tuple(args.commands)
    print(f"== {args.robot}: the budget's residual on variants of its file, "
          f"{args.duration:g} s run, commands {commands[0]:g} and {commands[1]:g}")
    for name, variant in VARIANTS.items():
        if args.only and name not in args.only:
            continue
        with tempfile.TemporaryDirectory() as directory:
            scenario = variant_scenario(args.robot, variant, Path(directory), args.duration,
                                        commands)  # fmt: skip
            total, along, across, yaw = residual(scenario)
            print(f"   {name:38s} residual {total * 1e6:7.3f} um ({along * 1e6:+7.3f} along, "
                  f"{across * 1e6:+7.3f} across); I_z {yaw:.5f} kg m^2, across x I_z "
                  f"{across * yaw * 1e6:+.4f} um kg m^2")


if __name__ == "__main__":
    main()
