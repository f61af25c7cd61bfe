"""Read a user's two-wheel differential-drive MJCF into a ``ddxval.robot_file.Robot``.

MuJoCo itself reads the file (``MjSpec.from_file``, then ``compile``), so includes, default
classes and inertias computed from geoms are resolved as MuJoCo resolves them; the parts are
then found by structure, not by name, in the compiled model at its reference pose (qpos0):

- the **floor**: the one plane geom of the world body;
- the **chassis**: the body whose joints to the world are a free joint, or three slides along
  the world's axes and a hinge about the vertical (on one body, or a chain of massless ones);
  with it, every body welded to it (no joint between them);
- the two **wheels**: the hinge joints driven by actuators, their axes parallel and
  horizontal, their centres on either side; each wheel's round collision geom (sphere,
  cylinder or capsule along the axle, ellipsoid round across it);
- the **casters**: the chassis' frictionless sphere geoms that reach the floor, and passive
  spheres on ball joints.

Anything the reference cannot represent is refused (``ModelError``: one line naming the file,
the element and why): more than two driven wheels (skid-steer), a steered wheel, a wheel that is
not round, a tendon or an equality constraint on the drive, a joint the reference has no part
for, an actuator type with no reference model, two wheels or actuators that differ, a model that
does not compile (MuJoCo's message). ``ImportedRobot.sources`` says, for every number of the
robot file, where in the model it was read.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace
from pathlib import Path

import mujoco
import numpy as np

from ddxval.errors import ModelError
from ddxval.robot_file import Actuator, Caster, Contact, Robot, Wheel

Array = np.ndarray
PARALLEL_TOLERANCE = 1e-6
"""The largest |sin| of the angle between two axes taken as parallel (or perpendicular)."""
TOUCH_TOLERANCE = 0.05
"""A geom reaches the floor where its lowest point lies within this share of the wheel radius
of the wheels' (the plane both wheels stand on)."""
MASSLESS_SHARE = 1e-9
"""A body of the planar joints' chain is taken as massless below this share of the model's
mass (its effect on the robot's motion is of that relative size)."""
ROUND_TOLERANCE = 1e-9
"""Relative tolerance of equal sizes (an ellipsoid's two semi-axes across its axle, the two
wheels' numbers)."""
_SHAPES = {
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
}
_INTEGRATORS = {
    mujoco.mjtIntegrator.mjINT_EULER: "euler",
    mujoco.mjtIntegrator.mjINT_IMPLICIT: "implicit",
    mujoco.mjtIntegrator.mjINT_IMPLICITFAST: "implicitfast",
    mujoco.mjtIntegrator.mjINT_RK4: "rk4",
}
_SOLVERS = {
    mujoco.mjtSolver.mjSOL_NEWTON: "newton",
    mujoco.mjtSolver.mjSOL_CG: "cg",
    mujoco.mjtSolver.mjSOL_PGS: "pgs",
}
_CONES = {mujoco.mjtCone.mjCONE_ELLIPTIC: "elliptic", mujoco.mjtCone.mjCONE_PYRAMIDAL: "pyramidal"}


@dataclass(frozen=True)
class DriveParts:
    """Where the drive's parts are in the compiled model, by index (left first): what the twin
    running the file reads its trajectory from (``ddxval.mjcf.parts``).

    Attributes:
        floor_geom: the floor plane.
        chassis_body: the chassis (the body its joints to the world end on).
        chassis_joints: its joints to the world: the free joint, or the slides and the hinge.
        wheel_joints, wheel_geoms, actuators: each wheel's hinge, round geom and actuator.
    """

    floor_geom: int
    chassis_body: int
    chassis_joints: tuple[int, ...]
    wheel_joints: tuple[int, int]
    wheel_geoms: tuple[int, int]
    actuators: tuple[int, int]


@dataclass(frozen=True)
class ImportedRobot:
    """A robot read from an MJCF, and where each of its numbers came from.

    Attributes:
        robot: the robot.
        sources: robot file key (``chassis.mass_kg``, ``wheel.radius_m``...) -> where it was
            read (``body 'base' + 'plate' (welded)``, ``geom 'wl' (class 'wheel'): size[0]``).
        summary: a few lines for people.
        parts: where its parts are in the compiled model.
    """

    robot: Robot
    sources: dict[str, str]
    summary: tuple[str, ...]
    parts: DriveParts


class _Model:
    """The compiled model at qpos0, with names and default classes to cite."""

    def __init__(self, path: Path, text: str | None = None) -> None:
        self.path = path
        try:
            if text is None:
                self.spec = mujoco.MjSpec.from_file(str(path))
            else:
                self.spec = mujoco.MjSpec.from_string(text)
            self.model = self.spec.compile()
        except (ValueError, RuntimeError) as error:  # MuJoCo's parse and compile errors
            message = " ".join(str(error).split())
            raise ModelError(path, "model", f"MuJoCo cannot compile it: {message}") from error
        self.data = mujoco.MjData(self.model)
        mujoco.mj_kinematics(self.model, self.data)

    def name(self, kind: mujoco.mjtObj, index: int) -> str:
        name = mujoco.mj_id2name(self.model, kind, index)
        return name if name else f"#{index}"

    def body(self, index: int) -> str:
        return f"body '{self.name(mujoco.mjtObj.mjOBJ_BODY, index)}'"

    def joint(self, index: int) -> str:
        return f"joint '{self.name(mujoco.mjtObj.mjOBJ_JOINT, index)}'"

    def actuator(self, index: int) -> str:
        return f"actuator '{self.name(mujoco.mjtObj.mjOBJ_ACTUATOR, index)}'"

    def geom(self, index: int) -> str:
        """The geom's name and, where it has one, its default class."""
        text = f"geom '{self.name(mujoco.mjtObj.mjOBJ_GEOM, index)}'"
        classname = self.spec.geoms[index].classname.name
        return text if classname in ("", "main") else f"{text} (class '{classname}')"

    def refuse(self, element: str, reason: str) -> ModelError:
        return ModelError(self.path, element, reason)

    def children(self, body: int) -> list[int]:
        return [b for b in range(1, self.model.nbody) if self.model.body_parentid[b] == body
                and b != body]  # fmt: skip

    def joints_of(self, body: int) -> list[int]:
        start, count = self.model.body_jntadr[body], self.model.body_jntnum[body]
        return list(range(start, start + count)) if count > 0 else []

    def collides(self, geom: int, other: int) -> bool:
        m = self.model
        return bool((m.geom_contype[geom] & m.geom_conaffinity[other])
                    or (m.geom_contype[other] & m.geom_conaffinity[geom]))  # fmt: skip

    def welded(self, root: int, stop: Iterable[int] = ()) -> list[int]:
        """``root`` and every body joined to it without a joint (not entering ``stop``)."""
        stop = set(stop)
        bodies, queue = [], [root]
        while queue:
            body = queue.pop()
            bodies.append(body)
            queue += [c for c in self.children(body) if not self.joints_of(c) and c not in stop]
        return bodies


def import_mjcf(path: str | Path, text: str | None = None) -> ImportedRobot:
    """The robot of the MJCF at ``path`` (module docstring); ``ModelError`` if it is not a
    two-wheel differential drive the reference can represent. Given ``text``, the model is that
    MJCF text (``path`` then only names it in messages and as the robot's source)."""
    model = _Model(Path(path), text)
    floor = _floor(model)
    up = model.data.geom_xmat[floor].reshape(3, 3)[:, 2].copy()
    chassis, chassis_joint, chassis_joints = _chassis(model, up)
    wheels = _wheel_joints(model, chassis, up)
    _check_drive_constraints(model, wheels, chassis)
    reader = _Reader(model, floor, up, chassis, chassis_joint, wheels)
    imported = reader.robot()
    parts = DriveParts(floor, chassis, chassis_joints, tuple(reader.joints),  # type: ignore[arg-type]
                       tuple(reader.wheel_geoms), tuple(reader.actuators))  # type: ignore[arg-type]
    return replace(imported, parts=parts)


def _listed(elements: list[str], shown: int = 3) -> str:
    """The first few elements, and how many there are in all."""
    if not elements:
        return "none"
    more = f", ... ({len(elements)} in all)" if len(elements) > shown else ""
    return ", ".join(elements[:shown]) + more


def _floor(model: _Model) -> int:
    m = model.model
    planes = [g for g in range(m.ngeom)
              if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE and m.geom_bodyid[g] == 0]
    if len(planes) != 1:
        found = _listed([model.geom(g) for g in planes])
        raise model.refuse("worldbody", f"needs exactly one plane geom as the floor (found "
                                        f"{found})")  # fmt: skip
    return planes[0]


def _axis(model: _Model, joint: int) -> Array:
    return model.data.xaxis[joint].copy()


def _chassis(model: _Model, up: Array) -> tuple[int, str, tuple[int, ...]]:
    """The chassis body, its joint to the world (``free`` or ``planar``) and those joints."""
    m = model.model
    roots = [b for b in range(1, m.nbody) if m.body_parentid[b] == 0]
    moving = [b for b in roots if _subtree_has_joints(model, b)]
    if len(moving) != 1:
        found = _listed([model.body(b) for b in moving])
        raise model.refuse("worldbody", "needs exactly one moving body tree, the robot (found "
                                        f"{found})")  # fmt: skip
    body = moving[0]
    joints = model.joints_of(body)
    if len(joints) == 1 and m.jnt_type[joints[0]] == mujoco.mjtJoint.mjJNT_FREE:
        return body, "free", (joints[0],)
    chain = list(joints)  # the planar joints: on one body, or down a chain of massless ones
    while len(chain) < 4 and len(model.children(body)) == 1 and _massless(model, body):
        body = model.children(body)[0]
        chain += model.joints_of(body)
    _check_planar(model, chain, up)
    kinds = sorted(int(m.jnt_type[j]) for j in chain)
    if kinds != sorted([int(mujoco.mjtJoint.mjJNT_SLIDE)] * 3 + [int(mujoco.mjtJoint.mjJNT_HINGE)]):
        raise model.refuse(model.body(body), "its joints to the world are neither a free joint "
                           "nor three slides and a yaw hinge (on one body or a chain of "
                           "massless ones)")  # fmt: skip
    return body, "planar", tuple(chain)


def _massless(model: _Model, body: int) -> bool:
    """Whether a body of a chain of planar joints weighs nothing beside the whole model
    (``MASSLESS_SHARE``): MuJoCo needs some mass on every moving body, and a body that slides
    along one axis alone would make the robot heavier along it than across it."""
    m = model.model
    return bool(m.body_mass[body] <= MASSLESS_SHARE * float(np.sum(m.body_mass)))


def _subtree_has_joints(model: _Model, body: int) -> bool:
    queue = [body]
    while queue:
        b = queue.pop()
        if model.joints_of(b):
            return True
        queue += model.children(b)
    return False


def _check_planar(model: _Model, joints: list[int], up: Array) -> None:
    """Three slides along three orthogonal axes, one of them the vertical, and a hinge about it."""
    m = model.model
    slides = [j for j in joints if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_SLIDE]
    hinges = [j for j in joints if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    if len(slides) != 3 or len(hinges) != 1:
        return  # refused by the caller, naming the body
    axes = np.array([_axis(model, j) for j in slides])
    if abs(np.linalg.det(axes)) < 1.0 - PARALLEL_TOLERANCE:
        raise model.refuse(model.joint(slides[0]), "the chassis' slides are not along three "
                                                   "orthogonal axes")  # fmt: skip
    if np.linalg.norm(np.cross(_axis(model, hinges[0]), up)) > PARALLEL_TOLERANCE:
        raise model.refuse(model.joint(hinges[0]), "the chassis' hinge is not vertical: the "
                                                   "robot must turn about the floor's normal")


def _wheel_joints(model: _Model, chassis: int, up: Array) -> list[tuple[int, int]]:
    """(actuator, joint) of each driven wheel, refusing what is not a two-wheel drive."""
    m = model.model
    if m.nu == 0:
        raise model.refuse("actuator", "the model has no actuators: nothing drives its wheels")
    driven = []
    for actuator in range(m.nu):
        trn = m.actuator_trntype[actuator]
        if trn == mujoco.mjtTrn.mjTRN_TENDON:
            raise model.refuse(model.actuator(actuator), "drives a tendon: the reference drives "
                                                         "each wheel's joint directly")  # fmt: skip
        if trn != mujoco.mjtTrn.mjTRN_JOINT:
            raise model.refuse(model.actuator(actuator), "its transmission is not a joint")
        joint = int(m.actuator_trnid[actuator, 0])
        if m.jnt_type[joint] != mujoco.mjtJoint.mjJNT_HINGE:
            raise model.refuse(model.actuator(actuator), f"drives {model.joint(joint)}, not a "
                                                         "hinge")  # fmt: skip
        if np.linalg.norm(np.cross(_axis(model, joint), up)) < PARALLEL_TOLERANCE:
            raise model.refuse(model.joint(joint), "a steered wheel: a driven hinge about the "
                                                   "vertical")  # fmt: skip
        driven.append((actuator, joint))
    joints = {j for _, j in driven}
    if len(joints) < len(driven):
        raise model.refuse("actuator", "two actuators drive one joint")
    if len(driven) > 2:
        names = ", ".join(model.joint(j) for _, j in driven)
        raise model.refuse("actuator", f"more than two driven wheels ({names}): a skid-steer "
                                       "drive, not a differential drive of two wheels")  # fmt: skip
    if len(driven) < 2:
        raise model.refuse(model.actuator(driven[0][0]), "only one driven wheel: a "
                                                         "differential drive has two")  # fmt: skip
    for _, joint in driven:
        _check_wheel_mount(model, joint, chassis, up)
    return driven


def _check_wheel_mount(model: _Model, joint: int, chassis: int, up: Array) -> None:
    """The wheel's body hangs on the chassis' welded bodies by its hinge alone."""
    m = model.model
    body = int(m.jnt_bodyid[joint])
    if model.joints_of(body) != [joint]:
        others = [j for j in model.joints_of(body) if j != joint]
        raise model.refuse(model.joint(others[0]), f"a second joint on the wheel "
                                                   f"{model.body(body)}")  # fmt: skip
    parent = int(m.body_parentid[body])
    if parent not in model.welded(chassis):
        steering = [j for j in _joints_up_to(model, parent, chassis)
                    if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]  # fmt: skip
        if steering:
            raise model.refuse(model.joint(steering[0]), f"a steered wheel: it turns "
                                                         f"{model.body(body)} about an axis")
        raise model.refuse(model.body(body), "the wheel is not mounted on the chassis")


def _joints_up_to(model: _Model, body: int, top: int) -> list[int]:
    joints: list[int] = []
    while body not in (0, top):
        joints += model.joints_of(body)
        body = int(model.model.body_parentid[body])
    return joints


def _check_drive_constraints(model: _Model, wheels: list[tuple[int, int]], chassis: int) -> None:
    """No tendon or equality constraint may couple the drive (its wheels or its chassis)."""
    m = model.model
    drive_joints = {j for _, j in wheels}
    drive_bodies = set(model.welded(chassis)) | {int(m.jnt_bodyid[j]) for j in drive_joints}
    for eq in range(m.neq):
        kind = m.eq_type[eq]
        objects = {int(m.eq_obj1id[eq]), int(m.eq_obj2id[eq])}
        if kind == mujoco.mjtEq.mjEQ_JOINT:
            touches = bool(objects & drive_joints)
        elif kind in (mujoco.mjtEq.mjEQ_CONNECT, mujoco.mjtEq.mjEQ_WELD):
            touches = bool(objects & drive_bodies)
        else:
            touches = True
        if touches:
            name = model.name(mujoco.mjtObj.mjOBJ_EQUALITY, eq)
            raise model.refuse(f"equality '{name}'", "an equality constraint on the drive: the "
                                                     "reference has no such coupling")  # fmt: skip
    for tendon in range(m.ntendon):
        start, count = m.tendon_adr[tendon], m.tendon_num[tendon]
        wrapped = {int(m.wrap_objid[w]) for w in range(start, start + count)
                   if m.wrap_type[w] == mujoco.mjtWrap.mjWRAP_JOINT}  # fmt: skip
        if wrapped & drive_joints:
            name = model.name(mujoco.mjtObj.mjOBJ_TENDON, tendon)
            raise model.refuse(f"tendon '{name}'", "a tendon on the drive: the reference has no "
                                                   "such coupling")  # fmt: skip


def _composite(model: _Model, bodies: list[int]) -> tuple[float, Array, Array]:
    """Mass, centre of mass (world) and inertia about it (world axes) of rigid bodies."""
    m, d = model.model, model.data
    mass = float(sum(m.body_mass[b] for b in bodies))
    if mass <= 0.0:
        return 0.0, d.xpos[bodies[0]].copy(), np.zeros((3, 3))
    centre = sum(m.body_mass[b] * d.xipos[b] for b in bodies) / mass
    inertia = np.zeros((3, 3))
    for b in bodies:
        axes = d.ximat[b].reshape(3, 3)
        offset = d.xipos[b] - centre
        inertia += axes @ np.diag(m.body_inertia[b]) @ axes.T
        inertia += m.body_mass[b] * (offset @ offset * np.eye(3) - np.outer(offset, offset))
    return mass, centre, inertia


@dataclass(frozen=True)
class _DrivenWheel:
    actuator: int
    joint: int
    body: int
    geom: int
    centre: Array
    drive: Array


class _Reader:
    """Reads the robot's numbers once its parts are found, noting where each came from."""

    def __init__(self, model: _Model, floor: int, up: Array, chassis: int, chassis_joint: str,
                 wheels: list[tuple[int, int]]) -> None:  # fmt: skip
        self.model, self.floor, self.up = model, floor, up
        self.chassis, self.chassis_joint = chassis, chassis_joint
        self.sources: dict[str, str] = {}
        found = [self._driven_wheel(actuator, joint) for actuator, joint in wheels]
        first, second = (_axis(model, wheel.joint) for wheel in found)
        if np.linalg.norm(np.cross(first, second)) > PARALLEL_TOLERANCE:
            raise model.refuse(f"{model.joint(found[0].joint)} and {model.joint(found[1].joint)}",
                               "the wheels' axes are not parallel")  # fmt: skip
        forward = found[0].drive  # the way the first actuator drives its wheel
        lateral = np.cross(up, forward)
        if (found[0].centre - found[1].centre) @ lateral < 0:
            found.reverse()  # left first
        self.actuators = [wheel.actuator for wheel in found]
        self.joints = [wheel.joint for wheel in found]
        self.wheel_bodies = [wheel.body for wheel in found]
        self.wheel_geoms = [wheel.geom for wheel in found]
        self.directions = [1 if wheel.drive @ forward > 0 else -1 for wheel in found]
        self.origin = 0.5 * (found[0].centre + found[1].centre)
        self.axes = np.column_stack([forward, lateral, up])  # robot axes in world coordinates
        across = float((found[0].centre - found[1].centre) @ lateral)
        if across <= 0.0 or abs((found[0].centre - found[1].centre) @ forward) > (
                ROUND_TOLERANCE * across):  # fmt: skip
            raise model.refuse(f"{model.joint(self.joints[0])} and {model.joint(self.joints[1])}",
                               "the wheels are not on one axle across the robot")  # fmt: skip
        self.half_track = 0.5 * across

    def _driven_wheel(self, actuator: int, joint: int) -> _DrivenWheel:
        """A driven wheel's body, round geom, centre and the way its actuator drives it."""
        model, m, d = self.model, self.model.model, self.model.data
        body = int(m.jnt_bodyid[joint])
        geom = self._wheel_geom(body)
        centre = d.geom_xpos[geom].copy()
        axis = _axis(model, joint)
        if np.linalg.norm(np.cross(axis, self.up)) < 1.0 - PARALLEL_TOLERANCE:
            raise model.refuse(model.joint(joint), "its axis is not horizontal")
        offset = centre - d.xanchor[joint]
        if np.linalg.norm(np.cross(offset, axis)) > ROUND_TOLERANCE * max(1.0, float(
                np.linalg.norm(offset))):  # fmt: skip
            raise model.refuse(model.geom(geom), "its centre is not on its wheel's axle: an "
                                                 "eccentric wheel")  # fmt: skip
        # a positive force turns the wheel about gear x axis; rolling, its centre moves along
        # (that axis) x (the floor's normal)
        drive = math.copysign(1.0, m.actuator_gear[actuator, 0]) * np.cross(axis, self.up)
        return _DrivenWheel(actuator, joint, body, geom, centre, drive / np.linalg.norm(drive))

    def to_robot_frame(self, point: Array) -> tuple[float, float, float]:
        x, y, z = self.axes.T @ (point - self.origin)
        return float(x), float(y), float(z)

    def robot(self) -> ImportedRobot:
        model = self.model
        wheel = self._wheel()
        actuator = self._actuator()
        contact, why = self._contact(self.wheel_geoms[0])
        for key in ("friction", "condim", "solref", "solimp"):
            self.sources[f"contact.{key}"] = why
        if self._contact(self.wheel_geoms[1])[0] != contact:
            raise model.refuse(f"{model.geom(self.wheel_geoms[0])} and "
                               f"{model.geom(self.wheel_geoms[1])}", "the two wheels' contacts "
                               "with the floor differ")  # fmt: skip
        casters = self._casters(wheel.radius_m, contact)
        mass, centre, inertia = self._chassis()
        g = float(np.linalg.norm(model.model.opt.gravity))
        if g <= 0 or np.linalg.norm(np.cross(model.model.opt.gravity, self.up)) > (
                PARALLEL_TOLERANCE * g) or model.model.opt.gravity @ self.up > 0:  # fmt: skip
            raise model.refuse("option gravity", "gravity must point into the floor")
        self.sources["gravity_m_s2"] = "option gravity"
        self.sources["half_track_m"] = (f"{model.joint(self.joints[0])} and "
                                        f"{model.joint(self.joints[1])}: half the distance "
                                        "between the wheel centres")  # fmt: skip
        mujoco_options = self._options()
        name = self.model.spec.modelname or self.model.path.stem
        robot = Robot(
            name=name,
            chassis_joint=self.chassis_joint,  # type: ignore[arg-type]
            chassis_mass_kg=mass,
            chassis_centre_of_mass_m=centre,
            chassis_inertia_kg_m2=inertia,
            half_track_m=self.half_track,
            wheel=wheel,
            actuator=actuator,
            contact=contact,
            left_direction=self.directions[0],
            right_direction=self.directions[1],
            casters=casters,
            gravity_m_s2=g,
            mujoco=mujoco_options,
            source=str(self.model.path),
        )
        no_parts = DriveParts(self.floor, self.chassis, (), (-1, -1), (-1, -1), (-1, -1))
        return ImportedRobot(robot, dict(self.sources), _summary(robot), no_parts)

    def _wheel_geom(self, body: int) -> int:
        model, m = self.model, self.model.model
        bodies = model.welded(body)
        geoms = [g for b in bodies for g in range(m.ngeom) if m.geom_bodyid[g] == b
                 and model.collides(g, self.floor)]  # fmt: skip
        if len(geoms) != 1:
            found = ", ".join(model.geom(g) for g in geoms) or "none"
            raise model.refuse(model.body(body), f"a wheel needs exactly one geom that collides "
                                                 f"with the floor (found {found})")  # fmt: skip
        geom = geoms[0]
        if int(m.geom_type[geom]) not in _SHAPES:
            kind = mujoco.mjtGeom(m.geom_type[geom]).name.removeprefix("mjGEOM_").lower()
            raise model.refuse(model.geom(geom), f"a wheel that is not round ({kind}): the "
                                                 "reference rolls spheres, cylinders, capsules "
                                                 "and round ellipsoids")  # fmt: skip
        return geom

    def _wheel(self) -> Wheel:
        readings = [self._wheel_reading(i) for i in (0, 1)]
        if not _alike(readings[0][0], readings[1][0]):
            raise self.model.refuse(
                f"{self.model.body(self.wheel_bodies[0])} and "
                f"{self.model.body(self.wheel_bodies[1])}",
                f"the wheels differ ({_differences(readings[0][0], readings[1][0])}): the "
                "reference's two wheels are one part")  # fmt: skip
        wheel, sources = readings[0]
        self.sources.update(sources)
        return Wheel(**wheel)  # type: ignore[arg-type]

    def _wheel_reading(self, side: int) -> tuple[dict[str, object], dict[str, str]]:
        model, m = self.model, self.model.model
        geom, joint = self.wheel_geoms[side], self.joints[side]
        axis = _axis(model, joint)
        frame = model.data.geom_xmat[geom].reshape(3, 3)
        size = m.geom_size[geom]
        shape = _SHAPES[int(m.geom_type[geom])]
        cite = model.geom(geom)
        if shape in ("cylinder", "capsule"):
            if np.linalg.norm(np.cross(frame[:, 2], axis)) > PARALLEL_TOLERANCE:
                raise model.refuse(cite, f"a {shape} wheel whose axis is not its axle's")
            radius, width = float(size[0]), 2.0 * float(size[1])
            width_source = f"{cite}: 2 x size[1]"
        elif shape == "ellipsoid":
            along = int(np.argmax(np.abs(frame.T @ axis)))
            if abs(frame[:, along] @ axis) < 1.0 - PARALLEL_TOLERANCE:
                raise model.refuse(cite, "an ellipsoid wheel whose axes are not along its axle")
            across = [float(size[k]) for k in range(3) if k != along]
            if not math.isclose(across[0], across[1], rel_tol=ROUND_TOLERANCE):
                raise model.refuse(cite, "an ellipsoid wheel that is not round across its axle "
                                         f"(semi-axes {across[0]:g} and {across[1]:g} m)")
            radius, width = across[0], 2.0 * float(size[along])
            width_source = f"{cite}: 2 x its semi-axis along the axle"
        else:
            radius, width, width_source = float(size[0]), 0.0, f"{cite}: a sphere (0)"
        mass, _, inertia = _composite(model, model.welded(self.wheel_bodies[side]))
        forward = self.axes[:, 0]
        bodies = " + ".join(f"'{model.name(mujoco.mjtObj.mjOBJ_BODY, b)}'"
                            for b in model.welded(self.wheel_bodies[side]))  # fmt: skip
        wheel = {
            "shape": shape,
            "radius_m": radius,
            "width_m": width,
            "mass_kg": mass,
            "spin_inertia_kg_m2": float(axis @ inertia @ axis),
            "diameter_inertia_kg_m2": float(forward @ inertia @ forward),
        }
        sources = {
            "wheel.shape": f"{cite}: type",
            "wheel.radius_m": f"{cite}: size[0]" if shape != "ellipsoid" else
            f"{cite}: its semi-axes across the axle",
            "wheel.width_m": width_source,
            "wheel.mass_kg": f"body {bodies}",
            "wheel.spin_inertia_kg_m2": f"body {bodies}: about {model.joint(joint)}'s axis",
            "wheel.diameter_inertia_kg_m2": f"body {bodies}: about a horizontal diameter",
        }
        return wheel, sources

    def _actuator(self) -> Actuator:
        readings = [self._actuator_reading(i) for i in (0, 1)]
        if not _alike(readings[0][0], readings[1][0]):
            raise self.model.refuse(
                f"{self.model.actuator(self.actuators[0])} and "
                f"{self.model.actuator(self.actuators[1])}",
                f"the actuators differ ({_differences(readings[0][0], readings[1][0])}): the "
                "reference's two motors are one part")  # fmt: skip
        actuator, sources = readings[0]
        self.sources.update(sources)
        return Actuator(**actuator)  # type: ignore[arg-type]

    def _actuator_reading(self, side: int) -> tuple[dict[str, object], dict[str, str]]:
        model, m = self.model, self.model.model
        a, joint = self.actuators[side], self.joints[side]
        cite = model.actuator(a)
        dof = int(m.jnt_dofadr[joint])
        for name, value in (("frictionloss", m.dof_frictionloss[dof]),
                            ("stiffness", m.jnt_stiffness[joint])):  # fmt: skip
            if value != 0.0:
                raise model.refuse(model.joint(joint), f"{name} {value:g} on a wheel joint: "
                                                       "the reference has no such part")
        if m.jnt_limited[joint]:
            raise model.refuse(model.joint(joint), "a wheel joint with limits")
        for name in ("actuator_delay", "actuator_dampingpoly"):
            if hasattr(m, name) and np.any(getattr(m, name)[a] != 0):
                raise model.refuse(cite, f"{name.removeprefix('actuator_')} is set: the "
                                         "reference has no such part")  # fmt: skip
        gear = float(m.actuator_gear[a, 0])
        if np.any(m.actuator_gear[a, 1:] != 0):
            raise model.refuse(cite, "a joint transmission with more than one gear component")
        gear2 = gear * gear
        reading: dict[str, object] = {
            "gear": gear,
            "armature_kg_m2": float(m.dof_armature[dof] + m.actuator_armature[a] * gear2),
            "damping_Nm_s_per_rad": float(m.dof_damping[dof] + m.actuator_damping[a] * gear2),
            "control_range": tuple(map(float, m.actuator_ctrlrange[a]))
            if m.actuator_ctrllimited[a] else None,
            "force_range": tuple(map(float, m.actuator_forcerange[a]))
            if m.actuator_forcelimited[a] else None,
        }
        reading |= _actuator_law(model, a)
        joint_cite = model.joint(joint)
        sources = {
            "actuator.kind": f"{cite}: gain, bias and dynamics types",
            "actuator.gear": f"{cite}: gear[0]",
            "actuator.armature_kg_m2": f"{joint_cite}: armature + {cite}: armature x gear^2",
            "actuator.damping_Nm_s_per_rad": f"{joint_cite}: damping + {cite}: damping x gear^2",
            "actuator.control_range": f"{cite}: ctrlrange (ctrllimited)",
            "actuator.force_range": f"{cite}: forcerange (forcelimited)",
        }
        for key in reading:
            sources.setdefault(f"actuator.{key}", f"{cite}: gainprm, biasprm, dynprm")
        return reading, sources

    def _contact(self, wheel_geom: int) -> tuple[Contact, str]:
        """The contact of a geom with the floor, its parameters combined as MuJoCo combines
        two geoms', and where they come from."""
        m = self.model.model
        geoms = (wheel_geom, self.floor)
        priority = [int(m.geom_priority[g]) for g in geoms]
        if priority[0] != priority[1]:
            winner = geoms[0] if priority[0] > priority[1] else geoms[1]
            condim = int(m.geom_condim[winner])
            friction = tuple(float(v) for v in m.geom_friction[winner])
            solref = tuple(float(v) for v in m.geom_solref[winner])
            solimp = tuple(float(v) for v in m.geom_solimp[winner])
            why = f"{self.model.geom(winner)} (the higher priority)"
        else:
            condim = max(int(m.geom_condim[g]) for g in geoms)
            friction = tuple(float(max(a, b)) for a, b in zip(*(m.geom_friction[g]
                                                                 for g in geoms), strict=True))
            mix = _solmix(m, *geoms)
            refs = [m.geom_solref[g] for g in geoms]
            if refs[0][0] > 0 and refs[1][0] > 0:
                solref = tuple(float(mix * a + (1 - mix) * b) for a, b in zip(*refs, strict=True))
            else:
                solref = tuple(float(min(a, b)) for a, b in zip(*refs, strict=True))
            imps = [m.geom_solimp[g] for g in geoms]
            solimp = tuple(float(mix * a + (1 - mix) * b) for a, b in zip(*imps, strict=True))
            why = (f"{self.model.geom(wheel_geom)} and {self.model.geom(self.floor)} (equal "
                   "priority: condim and friction by maximum, solref and solimp mixed)")
        friction = tuple(max(mujoco.mjMINMU, f) for f in friction)  # MuJoCo's floor on each
        return Contact(friction, condim, solref, solimp), why  # type: ignore[arg-type]

    def _chassis(self) -> tuple[float, tuple[float, float, float], tuple[tuple[float, ...], ...]]:
        model = self.model
        bodies = model.welded(self.chassis)
        mass, centre, inertia = _composite(model, bodies)
        if mass <= 0.0:
            raise model.refuse(model.body(self.chassis), "the chassis has no mass")
        local = self.axes.T @ inertia @ self.axes
        names = " + ".join(f"'{model.name(mujoco.mjtObj.mjOBJ_BODY, b)}'" for b in bodies)
        for key in ("mass_kg", "centre_of_mass_m", "inertia_kg_m2"):
            self.sources[f"chassis.{key}"] = (f"body {names}" + (" (welded)" if len(bodies) > 1
                                                                 else ""))  # fmt: skip
        joint = "a free joint" if self.chassis_joint == "free" else "slides x, y, z and a yaw hinge"
        self.sources["chassis.joint"] = f"{model.body(self.chassis)}: {joint}"
        symmetric = 0.5 * (local + local.T)
        return mass, self.to_robot_frame(centre), tuple(tuple(map(float, row)) for row in symmetric)

    def _casters(self, wheel_radius: float, wheels: Contact) -> tuple[Caster, ...]:
        """The chassis' frictionless sphere geoms reaching the floor, and balls on ball joints
        (their contacts' soft settings the ``wheels``' contact's: ``_ball``)."""
        model, m, d = self.model, self.model.model, self.model.data
        chassis_bodies = model.welded(self.chassis)
        level = -wheel_radius  # the floor in the robot frame, where the wheels stand
        casters: list[Caster] = []
        for body in chassis_bodies:
            for geom in (g for g in range(m.ngeom) if m.geom_bodyid[g] == body):
                if not model.collides(geom, self.floor):
                    continue
                centre = self.to_robot_frame(d.geom_xpos[geom])
                lowest = _lowest_point(m, d, geom, self.up, self.axes, self.origin)
                if lowest - level > TOUCH_TOLERANCE * wheel_radius:
                    continue  # above the floor: it does not support the chassis
                if m.geom_type[geom] != mujoco.mjtGeom.mjGEOM_SPHERE:
                    raise model.refuse(model.geom(geom), "reaches the floor but is not a sphere: "
                                                         "casters are spheres")  # fmt: skip
                contact, _ = self._contact(geom)
                if contact.condim != 1 and contact.friction[0] > 0.0:
                    raise model.refuse(model.geom(geom), "supports the chassis with friction "
                                                         f"mu = {contact.friction[0]:g}: a sliding "
                                                         "skid, no reference model")  # fmt: skip
                casters.append(Caster("support", centre, float(m.geom_size[geom, 0])))
                self.sources[f"casters[{len(casters) - 1}]"] = model.geom(geom)
        for body in range(1, m.nbody):
            if int(m.body_parentid[body]) not in chassis_bodies or body in self.wheel_bodies:
                continue
            joints = model.joints_of(body)
            if not joints:
                continue
            if len(joints) != 1 or m.jnt_type[joints[0]] != mujoco.mjtJoint.mjJNT_BALL:
                kind = mujoco.mjtJoint(m.jnt_type[joints[0]]).name.removeprefix("mjJNT_").lower()
                raise model.refuse(model.joint(joints[0]), f"a passive {kind} joint the reference "
                                                           "has no part for")  # fmt: skip
            ball, friction = self._ball(body, joints[0], wheels)
            casters.append(ball)
            self.sources[f"casters[{len(casters) - 1}]"] = model.body(body)
            self.sources[f"casters[{len(casters) - 1}].friction_coefficient"] = friction
        self.sources["casters"] = ("sphere geoms of the chassis reaching the floor, balls on ball "
                                   "joints")
        return tuple(casters)

    def _ball(self, body: int, joint: int, wheels: Contact) -> tuple[Caster, str]:
        """A ball caster (its sphere, mass and inertia, and its contact's friction with the
        floor) and where its friction comes from; refused where that contact is not a condim-3
        one with the wheels' solref and solimp (the reference's ball rolls on such a contact,
        its sink on the wheels' soft law)."""
        model, m, d = self.model, self.model.model, self.model.data
        bodies = model.welded(body)
        geoms = [g for b in bodies for g in range(m.ngeom)
                 if m.geom_bodyid[g] == b and model.collides(g, self.floor)]  # fmt: skip
        if len(geoms) != 1 or m.geom_type[geoms[0]] != mujoco.mjtGeom.mjGEOM_SPHERE:
            raise model.refuse(model.body(body), "a ball joint's body needs one sphere geom "
                                                 "touching the floor")  # fmt: skip
        geom = geoms[0]
        if np.linalg.norm(d.geom_xpos[geom] - d.xanchor[joint]) > ROUND_TOLERANCE:
            raise model.refuse(model.geom(geom), "a ball caster not centred on its ball joint")
        contact, why = self._contact(geom)
        if contact.condim != 3:
            raise model.refuse(model.geom(geom), f"a ball caster's contact of condim "
                                                 f"{contact.condim}: the reference's ball rolls "
                                                 "on a condim-3 contact")  # fmt: skip
        if (contact.solref, contact.solimp) != (wheels.solref, wheels.solimp):
            raise model.refuse(model.geom(geom), "a ball caster's contact whose solref or "
                                                 "solimp differ from the wheels': the "
                                                 "reference sinks both by one soft law")
        mass, _, inertia = _composite(model, bodies)
        ball = Caster("ball", self.to_robot_frame(d.geom_xpos[geom]), float(m.geom_size[geom, 0]),
                      mass, float(np.trace(inertia) / 3.0), contact.friction[0])  # fmt: skip
        return ball, why

    def _options(self) -> dict[str, object]:
        o = self.model.model.opt
        options: dict[str, object] = {
            "timestep_s": float(o.timestep),
            "integrator": _INTEGRATORS[mujoco.mjtIntegrator(o.integrator)],
            "cone": _CONES[mujoco.mjtCone(o.cone)],
            "solver": _SOLVERS[mujoco.mjtSolver(o.solver)],
            "iterations": int(o.iterations),
            "ls_iterations": int(o.ls_iterations),
            "tolerance": float(o.tolerance),
            "impratio": float(o.impratio),
            "noslip_iterations": int(o.noslip_iterations),
        }
        for key in options:
            self.sources[f"mujoco.{key}"] = "option"
        return options


def _lowest_point(m: mujoco.MjModel, d: mujoco.MjData, geom: int, up: Array, axes: Array,
                  origin: Array) -> float:  # fmt: skip
    """The height of a geom's lowest point in the robot frame: its centre's height less its
    support distance along -up (the farthest its surface reaches that way)."""
    frame = d.geom_xmat[geom].reshape(3, 3)
    local_up = frame.T @ up  # the vertical in the geom's own axes
    size = m.geom_size[geom]
    kind = int(m.geom_type[geom])
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        reach = size[0]
    elif kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        reach = size[1] * abs(local_up[2]) + size[0]
    elif kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        reach = size[1] * abs(local_up[2]) + size[0] * math.sqrt(max(0.0, 1.0 - local_up[2] ** 2))
    elif kind == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
        reach = float(np.linalg.norm(size * local_up))
    elif kind == mujoco.mjtGeom.mjGEOM_BOX:
        reach = float(np.abs(local_up) @ size)
    elif kind == mujoco.mjtGeom.mjGEOM_MESH:
        mesh = m.geom_dataid[geom]
        start, count = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        reach = float(np.max(-(m.mesh_vert[start:start + count] @ local_up)))
    else:
        reach = float(m.geom_rbound[geom])
    return float((axes.T @ (d.geom_xpos[geom] - origin))[2] - reach)


def _solmix(m: mujoco.MjModel, geom: int, other: int) -> float:
    """MuJoCo's mixing weight of ``geom``'s solref and solimp against ``other``'s: 1/2 where the
    model has no ``geom_solmix`` (MuJoCo 4.2 averages them), else by the two solmix."""
    weights = getattr(m, "geom_solmix", None)
    if weights is None:
        return 0.5
    first, second = float(weights[geom]), float(weights[other])
    tiny = mujoco.mjMINVAL
    if first >= tiny and second >= tiny:
        return first / (first + second)
    if first < tiny and second < tiny:
        return 0.5
    return 0.0 if first < tiny else 1.0


def _actuator_law(model: _Model, a: int) -> dict[str, object]:
    """An actuator's force law as the reference's kinds (``Actuator``), or refused by name."""
    m = model.model
    gain_type, bias_type, dyn_type = (int(m.actuator_gaintype[a]), int(m.actuator_biastype[a]),
                                      int(m.actuator_dyntype[a]))  # fmt: skip
    gain, bias, dyn = m.actuator_gainprm[a], m.actuator_biasprm[a], m.actuator_dynprm[a]
    cite = model.actuator(a)
    if gain_type == mujoco.mjtGain.mjGAIN_DCMOTOR:
        if bias_type != mujoco.mjtBias.mjBIAS_DCMOTOR or dyn_type != mujoco.mjtDyn.mjDYN_DCMOTOR:
            raise model.refuse(cite, "a DC motor gain with another bias or dynamics")
        if m.actuator_ctrlspec[a] != _voltage_input() or np.any(gain[2:] != 0) or np.any(
                dyn[1:] != 0) or np.any(bias != 0):  # fmt: skip
            raise model.refuse(cite, "a DC motor with a controller, temperature, friction or "
                                     "slew model: the reference models the voltage-driven motor "
                                     "(R, k, L) alone")  # fmt: skip
        resistance, constant, time_constant = float(gain[0]), float(gain[1]), float(dyn[0])
        return {"kind": "dcmotor", "resistance_ohm": resistance,
                "motor_constant_Nm_per_A": constant,
                "inductance_H": time_constant * resistance}  # fmt: skip
    if dyn_type != mujoco.mjtDyn.mjDYN_NONE:
        kind = mujoco.mjtDyn(dyn_type).name.removeprefix("mjDYN_").lower()
        raise model.refuse(cite, f"actuator dynamics '{kind}': the reference models actuators "
                                 "without activation states (dcmotor, motor, velocity)")
    if gain_type != mujoco.mjtGain.mjGAIN_FIXED or np.any(gain[1:] != 0):
        kind = mujoco.mjtGain(gain_type).name.removeprefix("mjGAIN_").lower()
        raise model.refuse(cite, f"an actuator gain of type '{kind}': the reference takes a "
                                 "fixed gain (motor, velocity) or a DC motor")  # fmt: skip
    if bias_type == mujoco.mjtBias.mjBIAS_NONE:
        return {"kind": "motor", "gain": float(gain[0])}
    if bias_type == mujoco.mjtBias.mjBIAS_AFFINE and bias[0] == 0 and bias[1] == 0 and np.all(
            bias[3:] == 0) and bias[2] < 0:  # fmt: skip
        return {"kind": "velocity", "gain": float(gain[0]),
                "damping_gain_Nm_s_per_rad": float(-bias[2])}  # fmt: skip
    raise model.refuse(cite, "an actuator with a position term or another bias (a position "
                             "servo?): the reference takes motor and velocity actuators")


_VOLTAGE_INPUT: list[int] = []


def _voltage_input() -> int:
    """MuJoCo's control-input code of a plain voltage-driven ``dcmotor`` (read off a compiled
    one, once)."""
    if not _VOLTAGE_INPUT:
        probe = mujoco.MjModel.from_xml_string(
            "<mujoco><worldbody><body><joint name='j'/><geom size='1'/></body></worldbody>"
            "<actuator><dcmotor joint='j' resistance='1' motorconst='1'/></actuator></mujoco>")
        _VOLTAGE_INPUT.append(int(probe.actuator_ctrlspec[0]))
    return _VOLTAGE_INPUT[0]


def _alike(first: dict[str, object], second: dict[str, object]) -> bool:
    return not _differences(first, second)


def _differences(first: dict[str, object], second: dict[str, object]) -> str:
    """The keys whose values differ beyond round-off, with both values."""
    different = []
    for key, value in first.items():
        other = second[key]
        if isinstance(value, float) and isinstance(other, float):
            same = math.isclose(value, other, rel_tol=ROUND_TOLERANCE, abs_tol=1e-15)
        else:
            same = value == other
        if not same:
            different.append(f"{key} {value!r} and {other!r}")
    return "; ".join(different)


def _summary(robot: Robot) -> tuple[str, ...]:
    a, w = robot.actuator, robot.wheel
    cm = robot.centre_of_mass_m
    return (
        f"{robot.name}: a {robot.chassis_joint} chassis of {robot.chassis_mass_kg:.4g} kg on "
        f"{len(robot.casters)} caster(s), {robot.mass_kg:.4g} kg in all",
        f"wheels: {w.shape}, radius {w.radius_m * 1e3:.4g} mm, width {w.width_m * 1e3:.4g} mm, "
        f"track {2 * robot.half_track_m * 1e3:.4g} mm",
        f"actuators: {a.kind}, gear {a.gear:g}, control in {a.command_unit}",
        f"centre of mass {cm[0] * 1e3:+.4g} mm ahead of the axle, {cm[1] * 1e3:+.4g} mm to the "
        f"left, {cm[2] * 1e3:+.4g} mm above it; yaw inertia {robot.yaw_inertia_kg_m2:.4g} kg m^2",
        f"contact: condim {robot.contact.condim}, friction "
        f"{' '.join(f'{f:g}' for f in robot.contact.friction)}; MuJoCo "
        f"{robot.mujoco.get('cone')} cone, {robot.mujoco.get('integrator')} at "
        f"{float(robot.mujoco.get('timestep_s', 0.0)) * 1e3:g} ms",  # type: ignore[arg-type]
    )
