"""A user's free robot on its own frictionless casters: each free step's coefficient against a
hand computation from the robot file's numbers (and MuJoCo's own settled and turning model),
and a turning DC-motor robot's budget closing with them.

free_dcmotors.xml: chassis 3.5 kg, its centre of mass (0, 0, 0.03) m, inertia diag(0.015,
0.02, 0.03); two sphere wheels r = 0.05 m, 0.3 kg, inertia 0.0003 about every axis, at
y = +-0.13 m; each hinge's armature 2e-5 x 5^2 = 5e-4; two frictionless support spheres of
0.015 m at x = +-0.12 m, z = -0.035 m (their bottoms at the wheels'); solref (0.015, 1), solimp
(0.9, 0.95, 0.001, 0.5, 2) on every contact, g = 9.81.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from ddxval.compare.analysis.budget import unexplained_settings
from ddxval.mjcf.importer import import_mjcf
from ddxval.mjcf.robot_support import (
    cm_ahead_m,
    inverse_weights,
    pitch_arm_m,
    pitch_compliance_rad_per_N_m,
    robot_rest,
    roll_heave_1_N,
    roll_transfer,
    settled_start_m,
    yaw_inertia_at_rest_kg_m2,
)
from ddxval.mjcf.user_model import robot_options
from ddxval.scenario import Scenario
from tests.conftest import closed_budget, ramped_turn

ROBOTS = Path(__file__).resolve().parent / "robots"
FILE = ROBOTS / "free_dcmotors.xml"

M = 3.5 + 2 * 0.3  # the whole robot, kg
Z_CM = 3.5 * 0.03 / M  # its centre of mass above the axle, m
L, R = 0.13, 0.05


def _robot_and_constraint(name: str = "free_dcmotors"):  # type: ignore[no-untyped-def]
    robot = import_mjcf(ROBOTS / f"{name}.xml").robot
    return robot, robot_options(robot, {}).soft_constraint


def _hand_weights() -> tuple[float, float]:
    """(A of a wheel, A of the chassis) from the principal inertias about the robot's centre of
    mass (no products: every centre at x = 0, the wheels mirrored in y), the wheels' spin
    leaving the pitch but for its coupling through the armature, I_s I_a / (I_s + I_a):
    A(p) = 1/m + (a (p_y^2 + p_z^2) + b (p_x^2 + p_z^2) + c (p_x^2 + p_y^2)) / 3."""
    roll = 0.015 + 3.5 * (0.03 - Z_CM) ** 2 + 2 * (0.0003 + 0.3 * (L**2 + Z_CM**2))
    pitch = 0.02 + 3.5 * (0.03 - Z_CM) ** 2 + 2 * 0.3 * Z_CM**2 + 2 * 0.0003 * 5e-4 / 8e-4
    yaw = 0.03 + 2 * (0.0003 + 0.3 * L**2)
    a, b, c = 1 / roll, 1 / pitch, 1 / yaw

    def at(y: float, z: float) -> float:
        return 1 / M + (a * (y * y + z * z) + b * z * z + c * y * y) / 3

    return at(L, -Z_CM), at(0.0, 0.03 - Z_CM)


def _settled() -> tuple[mujoco.MjModel, mujoco.MjData, dict[str, int]]:
    model = mujoco.MjModel.from_xml_path(str(FILE))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=2000)  # 2 s at rest
    names = ("left_tyre", "right_tyre", "front_skid", "rear_skid")
    return model, data, {n: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n) for n in names}


def _contacts(model: mujoco.MjModel, data: mujoco.MjData,
              geoms: dict[str, int]) -> dict[str, tuple[float, float]]:  # fmt: skip
    """Each named geom's (normal force, distance) in MuJoCo's contacts."""
    force, found = np.zeros(6), {}
    for index in range(data.ncon):
        contact = data.contact[index]
        for name, geom in geoms.items():
            if geom in (contact.geom1, contact.geom2):
                mujoco.mj_contactForce(model, data, index, force)
                found[name] = (float(force[0]), float(contact.dist))
    return found


def test_the_free_robots_weights_and_load_split_are_its_inertias() -> None:
    robot, constraint = _robot_and_constraint()
    wheel_a, chassis_a = _hand_weights()
    wheel, chassis, casters = inverse_weights(robot)
    assert (wheel, chassis) == pytest.approx((wheel_a, chassis_a), rel=1e-12)
    assert casters == (chassis, chassis)  # support geoms: the chassis' weight
    # every contact at one sink (the casters' bottoms at the wheels', the centre of mass on the
    # axle's vertical, no pitch): loads in the ratio of their 1/A
    share = (1 / wheel_a) / (2 / wheel_a + 2 / chassis_a)
    rest = robot_rest(robot, constraint)
    assert rest.pitch_rad == 0.0
    assert rest.wheel_load_N == pytest.approx(M * 9.81 * share, rel=1e-9)
    model, data, geoms = _settled()
    settled = _contacts(model, data, geoms)
    assert settled["left_tyre"][0] == pytest.approx(M * 9.81 * share, rel=1e-6)
    assert rest.wheel_sink_m == pytest.approx(-settled["left_tyre"][1], rel=1e-6)


def _impedance_law(s: float, a: float) -> float:
    """MuJoCo's resting force of a contact sunk by s, weight a: K d(s)^2 s / ((1 - d) a),
    K = 1 / (dmax^2 tc^2 zeta^2) (solref 0.015, 1) and d(s) of solimp (0.9, 0.95, 0.001,
    0.5, 2): x = s / width, y = x^2 / 0.5 below the midpoint, 1 - (1 - x)^2 / 0.5 above."""
    dmin, dmax, width = 0.9, 0.95, 0.001
    x = min(s / width, 1.0)
    y = x * x / 0.5 if x <= 0.5 else 1 - (1 - x) ** 2 / 0.5
    d = dmin + y * (dmax - dmin)
    return d * d * s / ((1 - d) * a) / (dmax**2 * 0.015**2)


def test_the_free_robots_roll_transfer_and_heave_hold_in_mujocos_turn() -> None:
    robot, constraint = _robot_and_constraint()
    model, data, geoms = _settled()
    sink = -_contacts(model, data, geoms)["left_tyre"][1]
    # h: the centre of mass above the wheels' contact points, half-way into the sink;
    # I_spin: the wheel body's own 0.0003 (the armature has no angular momentum in the world)
    height = R - sink / 2 + Z_CM
    lever, spin = roll_transfer(robot, constraint)
    assert (lever, spin) == pytest.approx((height, 0.0003), rel=1e-9)
    # k_h = -G_e s'' / (8 (2 + G_e s')), G_e = 2 G_c (two casters alike, S_1 = 0); at one sink
    # s' = A_w / g', s'' = -A_w^2 g'' / g'^3, G_c = g' / A_c for g(s) = A f(s), so
    # k_h = A_w^2 g'' / (8 g'^2 (A_w + A_c)), g', g'' by differences of MuJoCo's law
    wheel_a, chassis_a = _hand_weights()
    step = 1e-3 * sink
    g = [_impedance_law(sink + k * step, 1.0) for k in (-1, 0, 1)]
    first, second = (g[2] - g[0]) / (2 * step), (g[2] - 2 * g[1] + g[0]) / step**2
    heave = wheel_a**2 * second / (8 * first**2 * (wheel_a + chassis_a))
    assert roll_heave_1_N(robot, constraint) == pytest.approx(heave, rel=1e-4)
    # MuJoCo's own turn at 2 V / 3 V after 10 s: the outer wheel carries
    # dN = (m h v + I_spin (w1 + w2)) omega / l more than the inner, and both k_h dN^2 more
    # on average (0.53 mN)
    data.ctrl[:] = [2.0, 3.0]
    mujoco.mj_step(model, data, nstep=10000)
    loads = _contacts(model, data, geoms)
    rotation = data.xmat[1].reshape(3, 3)
    v = float((rotation.T @ data.qvel[:3])[0])
    omega = float(data.qvel[5])
    wheels = float(data.qvel[6] + data.qvel[7])
    transfer = (M * height * v + 0.0003 * wheels) * omega / L
    outer, inner = loads["right_tyre"][0], loads["left_tyre"][0]
    assert outer - inner == pytest.approx(transfer, rel=3e-3)
    rest_load = _contacts(*_settled())["left_tyre"][0]
    assert (outer + inner) / 2 - rest_load == pytest.approx(heave * (outer - inner) ** 2, rel=2e-2)


def test_the_pitch_arm_is_the_casters_stiffness_ahead_of_the_axle() -> None:
    # two casters alike at +-0.12 m: S_1 = G_c (0.12 - 0.12) = 0, the casters share a pitch
    # moment and the wheels carry none; settled level, the robot starts where the reference
    robot, constraint = _robot_and_constraint()
    assert pitch_arm_m(robot, constraint) == 0.0
    assert settled_start_m(robot, constraint) == 0.0
    # one caster (geared_spheres: its ball's centre (0.19, 0, -0.0675), radius 0.03): the
    # moments alone, x_e = its contact point's arm on the pitched chassis,
    # 0.19 cos(phi) + (-0.0675 - 0.03) sin(phi), phi the settled pitch (nose down positive)
    # MuJoCo's settled quaternion gives; settling, the wheels roll it (r - s/2) phi forward
    robot, constraint = _robot_and_constraint("geared_spheres")
    model = mujoco.MjModel.from_xml_path(str(ROBOTS / "geared_spheres.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=round(3.0 / model.opt.timestep))
    w, _, y, _ = data.qpos[3:7]
    phi = 2 * math.atan2(y, w)
    arm = 0.19 * math.cos(phi) - 0.0975 * math.sin(phi)
    assert pitch_arm_m(robot, constraint) == pytest.approx(arm, rel=1e-6)
    wheel_sink = 0.0975 - data.qpos[2]  # the axle's height above the floor: r - s_w
    assert settled_start_m(robot, constraint) == pytest.approx(
        (0.0975 - wheel_sink / 2) * phi, rel=2e-3)  # fmt: skip
    # one caster behind the axle (the centre of mass behind it too): a negative arm, -0.12 m
    # to 1e-3 (the pitch's cosine and sine), which the reference cannot take
    robot, constraint = _robot_and_constraint()
    behind = replace(robot, casters=robot.casters[1:], chassis_centre_of_mass_m=(-0.02, 0.0, 0.03))
    assert pitch_arm_m(behind, constraint) == pytest.approx(-0.12, rel=1e-2)


def test_on_two_casters_the_chassis_pitches_by_their_stiffness() -> None:
    # A torque T about the axle (nose down) on the settled chassis: the contacts take it, the
    # rigid chassis heaving by u and pitching by dphi, each caster's sink moving u + a_k dphi,
    # so that 2 G_w u + sum G_k (u + a_k dphi) = 0 and sum a_k G_k (u + a_k dphi) = T. Two
    # casters alike at +-0.12 m: S_1 = 0, u = 0, dphi = T / (2 G_c 0.12^2) = T / S_2. MuJoCo's
    # chassis, settled, then given T = 0.05 N m and settled again, pitches that much within
    # 0.5% (4e-4 here); on one caster the compliance is 0 (the attitude takes its own sink).
    robot, constraint = _robot_and_constraint()
    compliance = pitch_compliance_rad_per_N_m(robot, constraint)
    model = mujoco.MjModel.from_xml_path(str(FILE))
    data = mujoco.MjData(model)
    chassis = import_mjcf(FILE).parts.chassis_body

    def pitch() -> float:  # nose down positive: the chassis' x axis tilting to -z
        frame = data.xmat[chassis].reshape(3, 3)
        return math.atan2(-frame[2, 0], frame[0, 0])

    mujoco.mj_step(model, data, nstep=4000)
    settled = pitch()
    data.xfrc_applied[chassis, 4] = 0.05  # about the world's y axis, the axle's
    mujoco.mj_step(model, data, nstep=4000)
    assert pitch() - settled == pytest.approx(0.05 * compliance, rel=5e-3)
    rest = robot_rest(robot, constraint)
    assert rest.caster_arms_m == pytest.approx((0.12, -0.12), rel=1e-3)
    one, one_constraint = _robot_and_constraint("geared_spheres")
    assert pitch_compliance_rad_per_N_m(one, one_constraint) == 0.0


def _turn(robot: str, folder: Path = ROBOTS, budget: str = "check") -> Scenario:
    """10 s, the voltages ramped to 2 V and 3 V over 2 s (the wheels well inside the cone)."""
    return ramped_turn(folder, robot, 2.0, 3.0, budget=budget)


PLANAR_STEPS = ["reference solver", "linear creep", "rolling radius", "side-slip",
                "contact inertia"]  # fmt: skip
LAG_STEPS = ["sink lag", "lever rate", "load-following creep"]


@pytest.mark.parametrize(("robot", "free_steps"), [
    # two casters alike: the roll heave, no pitch transfer (x_e = 0), settled level
    # and the chassis' roll on the wheels' sinks (and its pitch on the casters') moving the
    # centre of mass, and their rates
    ("free_dcmotors", ["roll load transfer", *LAG_STEPS, "roll heave", "chassis attitude",
                       "attitude rates", "settled start"]),
    # one caster 0.12 m ahead, the centre of mass 3.5 x 0.05 / 4.1 = 42.7 mm ahead and
    # 25.6 mm above the axle: settled pitched (nose up, the wheels sinking deeper than the
    # caster), which moves the centre of mass z sin(phi) = -24 um back along the axle's
    # forward axis (the centre of mass offset), the pitch load transfer on x_e = 0.12 m, the
    # offset centre of mass' lateral force, the chassis' pitch and roll moving the centre of
    # mass, the pitch and roll rates, and the start where the twin settled
    ("free_one_skid", ["roll load transfer", "centre of mass offset", *LAG_STEPS,
                       "pitch load transfer", "offset lateral force", "chassis attitude",
                       "attitude rates", "settled start"]),
])  # fmt: skip
def test_a_turning_free_dc_motor_robots_budget_closes(robot: str, free_steps: list[str]) -> None:
    # its reference starts at the robot's rest (its wheels' loads and A), and the free steps
    # explain the roll (free_dcmotors: a 0.79 N load transfer in the steady turn), the sinks'
    # lag, the lever rate, the load-following creep and the rest
    budget = closed_budget(_turn(robot))
    steps = {step.name: step for step in budget.steps}
    assert list(steps) == [*PLANAR_STEPS, *free_steps, "MuJoCo solver stopping",
                           "MuJoCo dt -> 0"]  # fmt: skip
    assert budget.uncertainty_m <= 100e-6
    assert budget.residual_m <= max(1e-6, 10.0 * budget.uncertainty_m)
    # without the roll load transfer it could not close: its step is 40 tolerances
    assert steps["roll load transfer"].modelled_m > 40.0 * budget.tolerance_m
    # the attitude's rates (the DC motors' back-EMF on the pitch rate among them: 1.4 and
    # 2.2 um) are predicted within 5%
    assert steps["attitude rates"].modelled_m > 1e-6
    assert steps["attitude rates"].prediction_error <= 0.05
    assert np.hypot(*budget.divergence_m) > 1e-3


def test_a_free_robot_names_what_its_steps_do_not_model(tmp_path: Path) -> None:
    # two casters with the centre of mass ahead: S_1 != 0 and k_h != 0 at once
    text = FILE.read_text().replace('<inertial pos="0 0 0.03"', '<inertial pos="0.05 0 0.03"')
    (tmp_path / "variant.xml").write_text(text)
    (line,) = unexplained_settings(_turn("variant", tmp_path, budget="report"))
    assert "roll heave and pitch load transfer act together" in line


def _settled_one_skid() -> tuple[mujoco.MjModel, mujoco.MjData, float]:
    """free_one_skid settled in MuJoCo for 3 s, and its chassis' pitch there (nose down
    positive), rad."""
    model = mujoco.MjModel.from_xml_path(str(ROBOTS / "free_one_skid.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=3000)
    w, _, y, _ = data.qpos[3:7]
    return model, data, 2 * math.atan2(y, w)


def test_a_pitched_robots_centre_of_mass_offset_is_its_lever_at_rest() -> None:
    # x_cm cos(phi) + z_cm sin(phi), phi MuJoCo's settled pitch (nose down positive)
    robot, constraint = _robot_and_constraint("free_one_skid")
    *_, phi = _settled_one_skid()
    x, z = 3.5 * 0.05 / M, Z_CM
    # (the 24 um shift to 1e-3: the balance's pitch is MuJoCo's settled one to 2e-4)
    shift = cm_ahead_m(robot, constraint) - x
    assert shift == pytest.approx(x * (math.cos(phi) - 1) + z * math.sin(phi), rel=1e-3)
    assert shift == pytest.approx(-24e-6, rel=2e-2)
    assert cm_ahead_m(*_robot_and_constraint()) == 0.0  # level on two casters alike


def _level_and_pitched_yaw_inertia(phi: float) -> tuple[float, float]:
    """free_one_skid's Iz about its centre of mass, level and on its chassis pitched nose down
    by phi about the axle: the chassis (3.5 kg at (0.05, 0.03), own Ixx 0.015, Izz 0.03)
    moves its centre ahead to x' = 0.05 cos(phi) + 0.03 sin(phi) and turns its own inertia
    to Izz cos^2 + Ixx sin^2 about the vertical; the wheels (0.3 kg, I_d 0.0003 at (0, +-L))
    stay. With X = 3.5 x' / M the whole robot's centre ahead of the axle,
    Iz = Izz_own + 3.5 (x' - X)^2 + 2 (I_d + 0.3 (L^2 + X^2))."""

    def about_centre(x: float, own: float) -> float:
        ahead = 3.5 * x / M
        return own + 3.5 * (x - ahead) ** 2 + 2 * (0.0003 + 0.3 * (L**2 + ahead**2))

    pitched_x = 0.05 * math.cos(phi) + 0.03 * math.sin(phi)
    own = 0.03 * math.cos(phi) ** 2 + 0.015 * math.sin(phi) ** 2
    return about_centre(0.05, 0.03), about_centre(pitched_x, own)


def test_a_pitched_robots_yaw_inertia_is_about_its_centre_of_mass_at_rest() -> None:
    # The pitch at rest moves the centre of mass ahead by -24 um (above), so the wheels' masses
    # stand further from it: Iz about it differs from the level robot's by ~1e-6 kg m^2, which
    # a 10 s turn's heading feels (on geared_spheres 1.6 um across). Checked against the hand
    # form at MuJoCo's own settled pitch and against MuJoCo's composite inertia there.
    robot, constraint = _robot_and_constraint("free_one_skid")
    model, data, phi = _settled_one_skid()
    level, at_rest = _level_and_pitched_yaw_inertia(phi)
    assert robot.yaw_inertia_kg_m2 == pytest.approx(level, rel=1e-12)
    assert level - at_rest == pytest.approx(1.4e-6, rel=0.1)  # the pitch's part is resolved
    assert yaw_inertia_at_rest_kg_m2(robot, constraint) == pytest.approx(at_rest, abs=2e-9)
    centre = data.subtree_com[1]
    composite = 0.0
    for body in range(1, model.nbody):
        frame = data.ximat[body].reshape(3, 3)
        own = (frame @ np.diag(model.body_inertia[body]) @ frame.T)[2, 2]
        arm = data.xipos[body] - centre
        composite += own + model.body_mass[body] * (arm[0] ** 2 + arm[1] ** 2)
    assert yaw_inertia_at_rest_kg_m2(robot, constraint) == pytest.approx(composite, abs=2e-9)
    # a chassis level at rest (two casters) or planar keeps the robot file's Iz
    level_robot, level_constraint = _robot_and_constraint()
    assert yaw_inertia_at_rest_kg_m2(level_robot, level_constraint) == pytest.approx(
        level_robot.yaw_inertia_kg_m2, rel=1e-15)  # fmt: skip


def _pyramidal(tmp_path: Path, robot: str) -> Path:
    """A copy of a test robot's file with MuJoCo's default cone, pyramidal."""
    text = (ROBOTS / f"{robot}.xml").read_text()
    assert text.count('cone="elliptic"') == 1
    (tmp_path / f"{robot}.xml").write_text(text.replace('cone="elliptic"', 'cone="pyramidal"'))
    return tmp_path


def test_on_the_pyramidal_cone_a_free_robot_sinks_by_its_edges(tmp_path: Path) -> None:
    # On the pyramid a wheel's normal force is its four edges' (J_n +- mu J_t), each of
    # regulariser R_e = 2 mu^2 (1 + mu^2) (1 - d)/d A (impratio 1): the normal's R_e / 4 =
    # 0.5248 (1 - d)/d A at mu = 0.8, so at rest a wheel pushes G(s) / (0.5248 A) and sinks
    # less than on the elliptic cone. One caster: its load is the moments' whatever the cone
    # (the caster's frictionless condim-1 contact has its own normal row), and the wheels'
    # sinks are MuJoCo's settled ones within 1e-4 (1.3e-5 here; on the elliptic cone's law
    # they would be 84% deeper).
    folder = _pyramidal(tmp_path, "free_one_skid")
    robot = import_mjcf(folder / "free_one_skid.xml").robot
    constraint = robot_options(robot, {}).soft_constraint
    assert constraint.cone == "pyramidal"
    rest = robot_rest(robot, constraint)
    elliptic = robot_rest(robot, replace(constraint, cone="elliptic"))
    model = mujoco.MjModel.from_xml_path(str(folder / "free_one_skid.xml"))
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=3000)
    wheels = [-c.dist for c in data.contact[:data.ncon]
              if model.geom_size[c.geom2 if model.geom_bodyid[c.geom1] == 0 else c.geom1, 0]
              == pytest.approx(0.05)]  # fmt: skip
    assert len(wheels) == 2
    assert wheels[0] == pytest.approx(rest.wheel_sink_m, rel=1e-4)
    assert abs(elliptic.wheel_sink_m / rest.wheel_sink_m - 1.0) > 0.2
    assert rest.wheel_load_N == pytest.approx(elliptic.wheel_load_N, rel=1e-3)


def test_a_free_robot_on_the_pyramidal_cone_closes(tmp_path: Path) -> None:
    # free_one_skid at MuJoCo's default cone: the free steps take the pyramid's coefficients
    # (its rest on the edges' normal, its creep R_f = R_e / (2 mu^2)), and its turn closes
    folder = _pyramidal(tmp_path, "free_one_skid")
    assert np.hypot(*closed_budget(_turn("free_one_skid", folder)).divergence_m) > 1e-3


def test_a_free_robot_on_a_caster_behind_its_axle_closes(tmp_path: Path) -> None:
    # free_one_skid turned round: its caster 0.12 m behind the axle and its centre of mass
    # 50 mm behind it. The moments about the axle give the caster m g x_cm / x_k again, and the
    # pitch load transfer's arm is the caster's, now negative (x_e = -0.12 m: accelerating, the
    # nose rises and the caster behind takes load from the wheels)
    text = (ROBOTS / "free_one_skid.xml").read_text()
    for old, new in (('<inertial pos="0.05 0 0.03"', '<inertial pos="-0.05 0 0.03"'),
                     ('class="skid" pos="0.12 0 -0.035"', 'class="skid" pos="-0.12 0 -0.035"')):
        assert text.count(old) == 1
        text = text.replace(old, new)
    (tmp_path / "rear_skid.xml").write_text(text)
    robot = import_mjcf(tmp_path / "rear_skid.xml").robot
    constraint = robot_options(robot, {}).soft_constraint
    assert pitch_arm_m(robot, constraint) == pytest.approx(-0.12, rel=2e-3)  # pitched at rest
    steps = {step.name: step for step in closed_budget(_turn("rear_skid", tmp_path)).steps}
    assert steps["pitch load transfer"].modelled_m > 10e-6
