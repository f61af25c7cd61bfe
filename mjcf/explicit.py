"""MJCF that any reader understands: no default classes, every attribute written out.

MuJoCo's own writer (``MjSpec.to_xml``) keeps the file's ``<default>`` classes and leaves out
every attribute that equals its class's value or MuJoCo's built-in default: a wheel geom is
``<geom class="wheel"/>``, a sphere because ``type="sphere"`` is the built-in default. A reader
that does not implement MuJoCo's class inheritance (PyBullet's ``loadMJCF``, for one) then sees
a geom of no type, size or friction and bodies of mass 0.

:func:`explicit_xml` writes the same model without any ``<default>``: each body, joint, geom and
actuator carries the values MjSpec resolved for it (types, sizes, masses, inertias, friction,
solref/solimp, contact filters, actuator dynamics, gains, biases, damping and armature), and
``limited`` flags are written as MuJoCo resolved them (never ``auto``). The option element gets
its integrator, cone, time step, gravity and solver settings. MuJoCo loads the text to the same
model (``tests/test_mjcf_explicit.py`` compares the compiled arrays).
"""

from __future__ import annotations

import ctypes
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import mujoco
import numpy as np

XML_DIGITS = 17
"""Significant digits of MuJoCo-written numbers: enough to round-trip every double exactly."""

CLASS_ATTRIBUTES = ("class", "childclass")
RESOLVED_TAGS = frozenset({"body", "joint", "freejoint", "geom", "general"})
"""The elements whose class values are written out; any other element with a class is refused."""
MUJOCO_ENUMS = (
    mujoco.mjtGeom,
    mujoco.mjtJoint,
    mujoco.mjtDyn,
    mujoco.mjtGain,
    mujoco.mjtBias,
    mujoco.mjtCone,
)
"""MuJoCo's enumerations written as their lower-cased names (mjGEOM_SPHERE -> sphere)."""
SOLVER_KEYWORDS = {
    mujoco.mjtSolver.mjSOL_PGS: "PGS",
    mujoco.mjtSolver.mjSOL_CG: "CG",
    mujoco.mjtSolver.mjSOL_NEWTON: "Newton",
}
INTEGRATOR_KEYWORDS = {
    mujoco.mjtIntegrator.mjINT_EULER: "Euler",
    mujoco.mjtIntegrator.mjINT_RK4: "RK4",
    mujoco.mjtIntegrator.mjINT_IMPLICIT: "implicit",
    mujoco.mjtIntegrator.mjINT_IMPLICITFAST: "implicitfast",
}
"""The solver's and integrator's MJCF keywords, not all their enumerations' lower-cased names."""


def explicit_xml(spec: mujoco.MjSpec) -> str:
    """The MJCF text of ``spec`` with every default class resolved into explicit attributes.

    Raises:
        ValueError: the spec uses a class on an element this writer does not resolve (sites,
            cameras, lights, tendons...), or MuJoCo's file and the spec's elements disagree.
    """
    model = spec.compile()
    root = ET.fromstring(_mujoco_xml(spec))
    _check_classes_resolvable(root)
    worldbody = _child(root, "worldbody")
    bodies = list(worldbody.iter("body"))
    joints = [e for e in worldbody.iter() if e.tag in ("joint", "freejoint")]
    geoms = list(worldbody.iter("geom"))
    actuator_section = root.find("actuator")
    actuators = list(actuator_section) if actuator_section is not None else []
    for element, body in _pairs(bodies, spec.bodies[1:], "body"):  # bodies[0] is the world
        _write_body(element, body)
    for element, joint in _pairs(joints, spec.joints, "joint"):
        _write_joint(element, joint, bool(model.jnt_limited[joint.id]))
    for element, geom in _pairs(geoms, spec.geoms, "geom"):
        _write_geom(element, geom)
    for element, actuator in _pairs(actuators, spec.actuators, "actuator"):
        if element.tag != "general":
            raise ValueError(f"explicit MJCF: unexpected actuator element <{element.tag}>")
        _write_actuator(element, actuator, model)
    _write_option(_child(root, "option"), spec.option)
    for default in root.findall("default"):
        root.remove(default)
    for element in root.iter():
        for name in CLASS_ATTRIBUTES:
            element.attrib.pop(name, None)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="unicode") + "\n"


def _write_body(element: ET.Element, body: mujoco.MjsBody) -> None:
    _set(element, pos=body.pos, quat=body.quat)
    inertial = element.find("inertial")
    if inertial is None:
        return  # inertia from the geoms, which are written out below
    _set(inertial, pos=body.ipos, quat=body.iquat, mass=body.mass)
    if "diaginertia" in inertial.attrib:
        _set(inertial, diaginertia=body.inertia)


def _write_joint(element: ET.Element, joint: mujoco.MjsJoint, limited: bool) -> None:
    element.tag = "joint"  # <freejoint> is <joint type="free">
    _set(
        element,
        type=joint.type,
        pos=joint.pos,
        axis=joint.axis,
        limited=limited,
        range=joint.range,
        ref=joint.ref,
        springref=joint.springref,
        stiffness=joint.stiffness,
        damping=joint.damping,
        armature=joint.armature,
        frictionloss=joint.frictionloss,
        margin=joint.margin,
        solreflimit=joint.solref_limit,
        solimplimit=joint.solimp_limit,
        solreffriction=joint.solref_friction,
        solimpfriction=joint.solimp_friction,
        group=joint.group,
    )


def _write_geom(element: ET.Element, geom: mujoco.MjsGeom) -> None:
    _set(
        element,
        type=geom.type,
        size=geom.size,
        pos=geom.pos,
        quat=geom.quat,
        friction=geom.friction,
        condim=geom.condim,
        contype=geom.contype,
        conaffinity=geom.conaffinity,
        priority=geom.priority,
        solref=geom.solref,
        solimp=geom.solimp,
        margin=geom.margin,
        gap=geom.gap,
        density=geom.density,
        group=geom.group,
        rgba=geom.rgba,
    )
    if not math.isnan(geom.mass):  # NaN: the mass follows from the density
        _set(element, mass=geom.mass)


def _write_actuator(
    element: ET.Element, actuator: mujoco.MjsActuator, model: mujoco.MjModel
) -> None:
    index = actuator.id
    _set(
        element,
        gear=actuator.gear,
        dyntype=actuator.dyntype,
        gaintype=actuator.gaintype,
        biastype=actuator.biastype,
        dynprm=actuator.dynprm,
        gainprm=actuator.gainprm,
        biasprm=actuator.biasprm,
        actdim=actuator.actdim,
        actearly=actuator.actearly,
        ctrllimited=bool(model.actuator_ctrllimited[index]),
        ctrlrange=actuator.ctrlrange,
        forcelimited=bool(model.actuator_forcelimited[index]),
        forcerange=actuator.forcerange,
        actlimited=bool(model.actuator_actlimited[index]),
        actrange=actuator.actrange,
        damping=actuator.damping,
        armature=actuator.armature,
        group=actuator.group,
    )


def _write_option(element: ET.Element, option: mujoco.MjOption) -> None:
    _set(
        element,
        timestep=option.timestep,
        gravity=option.gravity,
        integrator=INTEGRATOR_KEYWORDS[mujoco.mjtIntegrator(option.integrator)],
        cone=mujoco.mjtCone(option.cone),
        solver=SOLVER_KEYWORDS[mujoco.mjtSolver(option.solver)],
        iterations=option.iterations,
        ls_iterations=option.ls_iterations,
        tolerance=option.tolerance,
        impratio=option.impratio,
        noslip_iterations=option.noslip_iterations,
        noslip_tolerance=option.noslip_tolerance,
    )


def _set(element: ET.Element, **values: object) -> None:
    for name, value in values.items():
        element.set(name, _text(value))


def _text(value: object) -> str:
    """An attribute's MJCF text: enums by MuJoCo's keyword, numbers exactly (they round-trip)."""
    if isinstance(value, str):
        return value
    if isinstance(value, MUJOCO_ENUMS):
        return value.name.split("_", 1)[1].lower()  # mjGEOM_SPHERE -> sphere
    if isinstance(value, bool | np.bool_):
        return "true" if value else "false"
    if isinstance(value, int | np.integer):
        return str(int(value))
    if isinstance(value, float | np.floating):
        return _number(value)
    if isinstance(value, Iterable):
        return " ".join(_number(v) for v in value)
    raise TypeError(f"no MJCF text for {value!r}")


def _number(value: object) -> str:
    """Shortest text that reads back to the same value (float32 arrays such as rgba stay short)."""
    number = float(value)  # type: ignore[arg-type]
    if number.is_integer():
        return str(int(number))
    return str(value) if isinstance(value, np.float32) else repr(number)


def _pairs(
    elements: Sequence[ET.Element], items: Sequence[object], kind: str
) -> Iterable[tuple[ET.Element, object]]:
    """Each XML element with the spec element it was written from (same order, same names)."""
    if len(elements) != len(items):
        raise ValueError(f"explicit MJCF: {len(elements)} <{kind}> elements for {len(items)}")
    for element, item in zip(elements, items, strict=True):
        name = item.name  # type: ignore[attr-defined]
        if element.get("name", "") != name:
            raise ValueError(f"explicit MJCF: <{kind}> {element.get('name')!r} is not {name!r}")
    return zip(elements, items, strict=True)


def _check_classes_resolvable(root: ET.Element) -> None:
    for element in root.iter():
        if element.tag in RESOLVED_TAGS or element.tag == "default":
            continue
        if any(name in element.attrib for name in CLASS_ATTRIBUTES):
            raise ValueError(f"explicit MJCF: classes of <{element.tag}> are not resolved")


def _child(root: ET.Element, tag: str) -> ET.Element:
    element = root.find(tag)
    if element is None:
        element = ET.SubElement(root, tag)
    return element


def _mujoco_xml(spec: mujoco.MjSpec) -> str:
    """MuJoCo's own text of the spec, its numbers written with XML_DIGITS digits.

    MuJoCo writes 6 significant digits by default, which would move e.g. the wheels' inertia
    1.3166667e-4 by 3e-6 relative; its writer's precision is a private, thread-local setting of
    libmujoco (``_mjPRIVATE__set_xml_precision``), raised here and restored after. Without it
    (another MuJoCo build), the text is MuJoCo's default; the attributes written by this module
    are exact either way.
    """
    setter, getter = _xml_precision_functions()
    if setter is None or getter is None:
        return spec.to_xml()
    before = getter()
    setter(XML_DIGITS)
    try:
        return spec.to_xml()
    finally:
        setter(before)


def _xml_precision_functions() -> tuple[Callable[[int], None] | None, Callable[[], int] | None]:
    """libmujoco's XML precision setter and getter, or (None, None) if this build has none."""
    libraries = sorted(Path(mujoco.__file__).parent.glob("libmujoco.so*"))
    if not libraries:
        return None, None
    library = ctypes.CDLL(str(libraries[0]))
    try:
        setter = library._mjPRIVATE__set_xml_precision
        getter = library._mjPRIVATE__get_xml_precision
    except AttributeError:
        return None, None
    setter.argtypes, setter.restype = [ctypes.c_int], None
    getter.argtypes, getter.restype = [], ctypes.c_int
    return setter, getter
