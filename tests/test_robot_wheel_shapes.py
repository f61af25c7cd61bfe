"""A robot's shaped wheels: a cylinder's or capsule's two contact points on the rolling
chassis, against hand derivations and MuJoCo's own contacts, and the budgets they close (on a
planar chassis too, or name the cone they reach).

velocity_cylinders.xml: a free chassis on one ball caster, cylinder wheels r = 0.033 m of
half-length 0.009 m (their two contact points +-0.009 m from each wheel's centre plane) at
y = +-0.08 m on velocity servos, MuJoCo's default pyramidal cone and Euler at 2 ms.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from ddxval.compare.analysis.budget import budget_stages, unexplained_settings
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import registered
from ddxval.parameters import PAPER_PARAMETERS
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.robot import roll_share
from ddxval.reference.simulator import reference_options, simulate_reference
from ddxval.scenario import Scenario
from tests.conftest import closed_budget, heading_frame, ramped_turn

ROBOTS = Path(__file__).resolve().parent / "robots"
HALF_TRACK_M, HALF_WIDTH_M = 0.08, 0.009


def _turn(folder: Path, name: str, duration_s: float = 10.0, budget: str = "check") -> Scenario:
    """The robot's turn, its servos' speeds ramped to 3 and 4 rad/s over 2 s."""
    return ramped_turn(folder, name, 3.0, 4.0, duration_s, budget)


def test_a_wheels_own_width_takes_a_share_of_the_roll_by_hand() -> None:
    # Rolled by psi, the rigid chassis sinks its point at y by y psi more, each point alike
    # stiff k: its load changes k y psi. Two points per wheel at l -+ w/2: the moment
    # k psi (2 (l - w/2)^2 + 2 (l + w/2)^2) = k psi (4 l^2 + w^2) = M moves 2 k psi 2 l
    # between the wheels, dN = (M / l) 4 l^2 / (4 l^2 + w^2): velocity_cylinders' 0.9875
    p = PAPER_PARAMETERS.replace(half_axle_m=HALF_TRACK_M)
    options = ReferenceOptions(contact_law="soft",
                               contact_offsets_m=(-HALF_WIDTH_M, HALF_WIDTH_M))  # fmt: skip
    expected = 4 * HALF_TRACK_M**2 / (4 * HALF_TRACK_M**2 + (2 * HALF_WIDTH_M) ** 2)
    assert roll_share(p, options) == pytest.approx(expected, rel=1e-14)
    assert roll_share(p, ReferenceOptions()) == 1.0  # one point at the centre plane


@given(st.lists(st.floats(0.0, 0.07), min_size=1, max_size=4))
def test_symmetric_points_share_the_roll_by_their_spread(spread: list[float]) -> None:
    # points in pairs +-o_k: sum (l + o) = n l, sum (l + o)^2 = n l^2 + sum o^2, so the share
    # is 1 / (1 + mean(o^2) / l^2), never above 1
    p = PAPER_PARAMETERS.replace(half_axle_m=HALF_TRACK_M)
    offsets = tuple(sign * o for o in spread for sign in (-1.0, 1.0))
    options = ReferenceOptions(contact_law="soft", contact_offsets_m=offsets)
    mean_square = sum(o * o for o in offsets) / len(offsets)
    assert roll_share(p, options) == pytest.approx(1.0 / (1.0 + mean_square / HALF_TRACK_M**2),
                                                   rel=1e-12)  # fmt: skip


def _mujoco_points(timestep_s: float, seconds: float) -> dict[float, tuple[float, float]]:
    """MuJoCo's velocity_cylinders at ``timestep_s``, settled for 4 s and started at rest, after
    ``seconds`` of the turn: each wheel contact point's (forward force, normal force), N, in the
    chassis' heading frame, by its lateral place y in the chassis frame (m, rounded to 0.1 mm)."""
    text = (ROBOTS / "velocity_cylinders.xml").read_text().replace(
        "<worldbody>", f'<option timestep="{timestep_s}"/><worldbody>', 1)  # fmt: skip
    model = mujoco.MjModel.from_xml_string(text)
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data, nstep=round(4.0 / timestep_s))
    data.qvel[:] = 0.0
    for step in range(round(seconds / timestep_s)):
        ramp = min(step * timestep_s / 2.0, 1.0)
        data.ctrl[:] = (3.0 * ramp, 4.0 * ramp)
        mujoco.mj_step(model, data)
    frame, base = heading_frame(model, data, "base")
    rotation = data.xmat[base].reshape(3, 3)
    points, force = {}, np.zeros(6)
    for index in range(data.ncon):
        contact = data.contact[index]
        if model.geom(contact.geom2).name not in ("wl", "wr"):
            continue
        mujoco.mj_contactForce(model, data, index, force)
        world = contact.frame.reshape(3, 3).T @ force[:3]
        local = frame @ world
        y = (rotation.T @ (contact.pos - data.xpos[base]))[1]
        points[round(float(y), 4)] = (float(local[0]), float(local[2]))
    return points


def test_mujocos_contact_points_load_as_the_rigid_chassis_rolls() -> None:
    # Turning, the chassis rolls on its four contact points' sinks: every point's load is
    # linear in its place y across the axle (one stiffness, one plane), so the slope between
    # a wheel's own two points is the slope between the two wheels' centre planes
    points = _mujoco_points(0.002, 8.0)
    assert sorted(points) == [-0.089, -0.071, 0.071, 0.089]
    normal = {y: n for y, (_, n) in points.items()}
    within = [(normal[0.089] - normal[0.071]) / 0.018, (normal[-0.071] - normal[-0.089]) / 0.018]
    between = ((normal[0.089] + normal[0.071]) - (normal[-0.089] + normal[-0.071])) / (2 * 0.16)
    assert between < 0.0  # a left turn loads the right (outer) wheel
    for slope in within:
        assert slope == pytest.approx(between, rel=0.02)


def test_each_contact_points_force_is_mujocos_on_the_rolling_chassis() -> None:
    # The reference after the wheel scrub step, 8 s into the turn, against MuJoCo's forces
    # extrapolated to dt -> 0 (explicit Euler: first order, 2 f(dt/2) - f(dt) from 1 ms and
    # 0.5 ms, which differ by up to 3e-7 N): every point's forward force (0.38-0.48 N, the
    # scrub's) within 1.2e-6 N (8e-7 N here). Each point rolls on its own lever,
    # rho_j + lateral psi / 2: without it the four differ from MuJoCo's by 1.5-2e-5 N.
    stages = dict(budget_stages(_turn(ROBOTS, "velocity_cylinders", duration_s=8.0,
                                      budget="report")))  # fmt: skip
    stage = stages["wheel scrub"]
    assert reference_options(stage).contact_offsets_m == (-HALF_WIDTH_M, HALF_WIDTH_M)
    extras = simulate_reference(stage).extras
    coarse, fine = _mujoco_points(0.001, 8.0), _mujoco_points(0.0005, 8.0)
    places = {"1a": 0.071, "1b": 0.089, "2a": -0.071, "2b": -0.089}  # offsets -+ outwards
    for label, y in places.items():
        ours = float(extras[f"point{label}_forward_N"][-1])
        assert abs(ours) > 0.3
        assert abs(fine[y][0] - coarse[y][0]) < 1e-6
        assert ours == pytest.approx(2.0 * fine[y][0] - coarse[y][0], abs=1.2e-6), label


def test_a_free_robot_on_cylinder_wheels_closes() -> None:
    # velocity_cylinders' 10 s turn at MuJoCo's defaults: its contact points (each wheel's
    # load on two points, each sunk by its share: the wheel rolls on a larger r - s/2) and
    # their scrub (the points sliding -+(w/2) omega, their creep resisting the turn) are
    # predicted within 5%, and so are the attitude's rates (0.2 um, on velocity servos, each
    # point's lateral rows sliding as the chassis rolls), and the 17 mm divergence closes
    # (0.30 um)
    budget = closed_budget(_turn(ROBOTS, "velocity_cylinders"))
    steps = {step.name: step for step in budget.steps}
    assert steps["wheel scrub"].modelled_m > 10e-3
    assert steps["contact points"].modelled_m > 1e-3
    assert steps["attitude rates"].modelled_m > 0.1e-6
    assert steps["attitude rates"].prediction_error <= 0.05
    assert np.hypot(*budget.divergence_m) > 10e-3


@pytest.mark.parametrize(("shape", "size", "steps"), [
    ("capsule", "0.033 0.009", {"contact points", "wheel scrub"}),  # its end spheres' points
    ("ellipsoid", "0.033 0.033 0.009", set()),  # one point below its centre, as a sphere's
])  # fmt: skip
def test_a_free_robot_on_other_round_wheels_closes(tmp_path: Path, shape: str, size: str,
                                                   steps: set[str]) -> None:  # fmt: skip
    text = (ROBOTS / "velocity_cylinders.xml").read_text()
    old = 'type="cylinder" size="0.033 0.009"'
    assert text.count(old) == 2
    (tmp_path / "shaped.xml").write_text(text.replace(old, f'type="{shape}" size="{size}"'))
    budget = closed_budget(_turn(tmp_path, "shaped", duration_s=3.0))
    assert steps <= {step.name for step in budget.steps}


def test_a_planar_robot_on_cylinder_wheels_closes(tmp_path: Path) -> None:
    # planar_torque (its centre of mass on the axle) on cylinder wheels of its radius, 20 mm
    # wide: the points' scrub stays inside the cone in this gentle turn, and it takes the
    # robot 3.6 m from the sphere-wheeled reference's path; the budget's shape steps, each
    # predicted, close it (to 0.001 um)
    text = (ROBOTS / "planar_torque.xml").read_text()
    old = 'type="sphere" size="0.05" mass="0.15"'
    assert text.count(old) == 2
    (tmp_path / "rollers.xml").write_text(
        text.replace(old, 'type="cylinder" size="0.05 0.01" zaxis="0 1 0" mass="0.15"'))
    budget = closed_budget(ramped_turn(tmp_path, "rollers", 0.012, 0.008))
    steps = {step.name: step for step in budget.steps}
    assert steps["wheel scrub"].modelled_m > 1.0 and steps["contact points"].modelled_m > 1e-3


ROLLERS = {  # a test robot's wheels made cylinders: (file, its wheel geom, the cylinder)
    "planar_dcmotors": ('type="ellipsoid" size="0.04 0.01 0.04"',
                        'type="cylinder" size="0.04 0.01" zaxis="0 1 0"'),
    "planar_torque": ('type="sphere" size="0.05" mass="0.15"',
                      'type="cylinder" size="0.05 0.01" zaxis="0 1 0" mass="0.15"'),
}


@pytest.mark.parametrize(("robot", "cone", "commands", "why"), [
    # its centre of mass 10 mm ahead of the axle, spinning on 6 V / -4 V
    ("planar_dcmotors", "elliptic", (6.0, -4.0), "the cone law models a chassis whose centre"),
    # spinning on torque motors on the pyramid (the cone law's drive is the DC motor's, and on
    # the pyramid it has one point per wheel)
    ("planar_torque", "pyramidal", (0.05, -0.05), "the cone law drives DC motors, not a motor"),
])  # fmt: skip
def test_a_planar_robots_scrub_on_the_cone_names_it(tmp_path: Path, robot: str, cone: str,
                                                    commands: tuple[float, float],
                                                    why: str) -> None:  # fmt: skip
    # The points' scrub reaches the cone, whose law cannot model this robot: the budget runs
    # its steps on the linear law and names the cone as what it leaves out
    text = (ROBOTS / f"{robot}.xml").read_text()
    old, new = ROLLERS[robot]
    assert text.count(old) in (1, 2) and text.count('cone="elliptic"') == 1
    text = text.replace(old, new).replace('cone="elliptic"', f'cone="{cone}"')
    (tmp_path / "rollers.xml").write_text(text)
    scenario = ramped_turn(tmp_path, "rollers", *commands, duration_s=2.0, budget="report")
    assert unexplained_settings(scenario) == ()
    simulators = [registered()[name] for name in ("reference", "mujoco")]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None
    (line,) = [line for line in budget.unexplained if "the friction cone on robot" in line]
    assert why in line
    assert "wheel scrub" in [step.name for step in budget.steps]
