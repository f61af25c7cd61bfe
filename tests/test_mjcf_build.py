"""The MuJoCo twin is the same machine as the paper's: masses, inertias, motors, friction."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from ddxval import PAPER_PARAMETERS, ParameterError
from ddxval.mjcf import build_model, mass_properties, robot_xml_path
from ddxval.mjcf.build import WHEEL_WIDTH_M
from ddxval.mjcf.options import MujocoOptions

P = PAPER_PARAMETERS


def _forward(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return data


def _mass_matrix(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    dense = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, dense)
    return dense


def test_robot_xml_loads_on_its_own_at_the_paper_numbers() -> None:
    model = mujoco.MjModel.from_xml_path(robot_xml_path())
    built = build_model(P, MujocoOptions())
    # Same structure and the same physical numbers as the built model at the paper's parameters
    # (the file's header derives them by hand; rounding of 1.3167e-4 allowed).
    assert (model.nq, model.nv, model.nu, model.na) == (built.nq, built.nv, built.nu, built.na)
    np.testing.assert_allclose(model.body_mass, built.body_mass, rtol=1e-12)
    np.testing.assert_allclose(model.body_inertia, built.body_inertia, rtol=1e-4)
    np.testing.assert_allclose(model.actuator_armature, built.actuator_armature, rtol=1e-12)


def test_planar_mass_matrix_is_m_iz_and_j() -> None:
    # In the planar variant the generalised coordinates are x, y, z, yaw, wheel angles, so the
    # mass matrix diagonal is the total mass m on each slide, the total yaw inertia about the
    # axle midpoint (= CM) on the yaw hinge, and rotor armature + wheel spin inertia = J on each
    # wheel hinge; wheel spin couples to nothing at qpos0.
    model = build_model(P, MujocoOptions())
    data = _forward(model)
    diag = np.diag(_mass_matrix(model, data))
    dof = {name: model.joint(name).dofadr[0] for name in ("x", "y", "z", "yaw")}
    for name in ("x", "y", "z"):
        assert diag[dof[name]] == pytest.approx(5.0, rel=1e-12)
    assert diag[dof["yaw"]] == pytest.approx(1.5, rel=1e-12)
    for side in ("left", "right"):
        assert diag[model.joint(f"wheel_{side}").dofadr[0]] == pytest.approx(0.2, rel=1e-12)
    # CM on the axle midpoint, at wheel-centre height r = 0.05 m.
    np.testing.assert_allclose(data.subtree_com[model.body("chassis").id], [0, 0, 0.05], atol=1e-15)


@settings(max_examples=15, deadline=None)
@given(
    mass=st.floats(1.0, 50.0),
    yaw_inertia=st.floats(0.2, 5.0),
    rotor_inertia=st.floats(0.01, 1.0),
    radius=st.floats(0.02, 0.2),
    half_axle=st.floats(0.05, 0.4),
)
def test_bookkeeping_holds_for_any_parameter_set(
    mass: float, yaw_inertia: float, rotor_inertia: float, radius: float, half_axle: float
) -> None:
    # Whatever the parameters, the mass matrix diagonal is (m, m, m, Iz, J, J) as above.
    p = P.replace(
        mass_kg=mass, yaw_inertia_kg_m2=yaw_inertia, rotor_inertia_kg_m2=rotor_inertia,
        wheel_radius_m=radius, half_axle_m=half_axle,
    )  # fmt: skip
    try:
        model = build_model(p, MujocoOptions())
    except ParameterError:
        assume(False)  # wheels alone heavier in yaw or spin than Iz or J: rejected, tested below
        return
    diag = np.diag(_mass_matrix(model, _forward(model)))
    np.testing.assert_allclose(diag, [mass] * 3 + [yaw_inertia] + [rotor_inertia] * 2, rtol=1e-9)


def test_free_variant_with_one_caster_keeps_m_and_iz_about_the_shifted_cm() -> None:
    model = build_model(P, MujocoOptions(variant="free", casters=1))
    data = _forward(model)
    chassis = model.body("chassis").id
    assert model.body_subtreemass[chassis] == pytest.approx(5.0, rel=1e-12)
    # CM half-way (0.1 m) towards the caster at x = 0.2 m (ddxval.mjcf.build.CM_OFFSET_M).
    np.testing.assert_allclose(data.subtree_com[chassis], [0.1, 0, 0.05], atol=1e-12)
    # Yaw inertia about the CM by parallel axes, summed by hand over the three bodies.
    iz = 0.0
    for body in range(1, model.nbody):
        rot = data.ximat[body].reshape(3, 3)
        inertia = rot @ np.diag(model.body_inertia[body]) @ rot.T
        dx, dy = (data.xipos[body] - data.subtree_com[chassis])[:2]
        iz += inertia[2, 2] + model.body_mass[body] * (dx * dx + dy * dy)
    assert iz == pytest.approx(1.5, rel=1e-12)


def test_motor_parameters_come_from_the_parameter_source() -> None:
    p = P.replace(
        resistance_ohm=0.7, motor_constant_Nm_per_A=0.2, inductance_H=0.02,
        viscous_friction_Nm_s_per_rad=0.3, rotor_inertia_kg_m2=0.4,
    )  # fmt: skip
    model = build_model(p, MujocoOptions())
    np.testing.assert_allclose(model.actuator_gainprm[:, :2], [[0.7, 0.2], [0.7, 0.2]])
    np.testing.assert_allclose(model.actuator_dynprm[:, 0], [0.02 / 0.7] * 2)  # L / R, s
    np.testing.assert_allclose(model.actuator_damping, [0.3, 0.3])
    # armature = J - m_w r^2 / 2 with m_w = 0.04 m = 0.2 kg, r = 0.05 m: 0.4 - 2.5e-4.
    np.testing.assert_allclose(model.actuator_armature, [0.39975, 0.39975], rtol=1e-12)
    assert model.na == 2  # one current state per motor


@pytest.mark.parametrize("variant", ["planar", "free"])
@pytest.mark.parametrize("geometry", ["sphere", "cylinder"])
def test_contact_friction_is_exactly_mu_and_casters_are_frictionless(
    variant: str, geometry: str
) -> None:
    model = build_model(
        P.replace(friction_coefficient=0.37),
        MujocoOptions(variant=variant, wheel_geometry=geometry),
    )
    data = _forward(model)
    assert data.ncon > 0
    wheels = {model.geom("wheel_left").id, model.geom("wheel_right").id}
    for contact in data.contact:
        if wheels & {contact.geom1, contact.geom2}:
            assert contact.dim == 3
            assert contact.friction[0] == 0.37
        else:
            assert contact.dim == 1  # a caster: normal force only


def test_options_are_applied() -> None:
    options = MujocoOptions(
        timestep_s=0.0005, integrator="rk4", solref=(0.01, 0.8),
        solimp=(0.8, 0.9, 0.002, 0.4, 3.0), impratio=2.0, noslip_iterations=3,
        noslip_tolerance=1e-9,
    )  # fmt: skip
    model = build_model(P, options)
    assert model.opt.timestep == 0.0005
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert model.opt.impratio == 2.0
    assert model.opt.noslip_iterations == 3
    assert model.opt.noslip_tolerance == 1e-9
    wheel = model.geom("wheel_left")
    np.testing.assert_allclose(wheel.solref, [0.01, 0.8])
    np.testing.assert_allclose(wheel.solimp, [0.8, 0.9, 0.002, 0.4, 3.0])


def test_mujoco_settings_reach_the_compiled_model_and_its_contacts() -> None:
    """Cone, solver and caps on mjOption; condim and the three friction coefficients on each
    wheel's contact (the wheel has the higher priority: its values are the contact's, MuJoCo
    unpacking friction (slide, torsion, roll) to (mu, mu, torsion, roll, roll))."""
    options = MujocoOptions(cone="pyramidal", solver="cg", iterations=5, ls_iterations=4,
                            condim=6, torsional_friction_m=0.01, rolling_friction_m=0.002)
    model = build_model(P.replace(friction_coefficient=0.4), options)
    assert model.opt.cone == mujoco.mjtCone.mjCONE_PYRAMIDAL
    assert model.opt.solver == mujoco.mjtSolver.mjSOL_CG
    assert (model.opt.iterations, model.opt.ls_iterations) == (5, 4)
    data = _forward(model)
    wheels = [c for c in data.contact if c.geom2 in {model.geom("wheel_left").id,
                                                        model.geom("wheel_right").id}]
    assert len(wheels) == 2
    for contact in wheels:
        assert contact.dim == 6
        np.testing.assert_array_equal(contact.friction, [0.4, 0.4, 0.01, 0.002, 0.002])


@pytest.mark.parametrize(("geometry", "points"),
                         [("sphere", 1), ("ellipsoid", 1), ("cylinder", 2), ("capsule", 2)])
def test_wheel_shapes_touch_the_floor_where_their_geometry_says(geometry: str,
                                                                points: int) -> None:
    """At the rest pose (wheel centres at height r, before any sink) a sphere or an ellipsoid of
    semi-axes (r, w/2, r) touches the floor at one point below the wheel centre; a cylinder of
    radius r and half-width w/2 with its axis along y, or a capsule of radius r and half-length
    w/2, at the two ends of its bottom line, y = +-w/2 from the wheel centre. Every point at
    distance 0 from the floor, x = 0."""
    model = build_model(P, MujocoOptions(wheel_geometry=geometry))
    data = _forward(model)
    for side, sign in (("left", 1.0), ("right", -1.0)):
        geom = model.geom(f"wheel_{side}").id
        contacts = [c for c in data.contact if geom in (c.geom1, c.geom2)]
        assert len(contacts) == points
        offsets = sorted(c.pos[1] - sign * P.half_axle_m for c in contacts)
        expected = [0.0] if points == 1 else [-WHEEL_WIDTH_M / 2, WHEEL_WIDTH_M / 2]
        np.testing.assert_allclose(offsets, expected, atol=1e-12)
        for contact in contacts:
            assert contact.pos[0] == pytest.approx(0.0, abs=1e-12)
            assert contact.dist == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(("field", "value"), [
    ("cone", "round"), ("solver", "newton2"), ("wheel_geometry", "box"), ("condim", 5),
    ("condim", True), ("torsional_friction_m", -1e-3), ("rolling_friction_m", float("nan")),
    ("iterations", 0), ("ls_iterations", 2.5), ("noslip_iterations", -1),
    ("noslip_tolerance", -1e-6), ("noslip_tolerance", float("inf")), ("noslip_tolerance", True),
])  # fmt: skip
def test_bad_mujoco_settings_are_refused_naming_the_field(field: str, value: object) -> None:
    with pytest.raises(ParameterError, match=field):
        MujocoOptions(**{field: value})


def test_mass_properties_reject_impossible_splits() -> None:
    # The wheel body alone spins with m_w r^2 / 2 = 0.2 * 0.05^2 / 2 = 2.5e-4 kg m^2 > J.
    with pytest.raises(ParameterError, match="rotor_inertia_kg_m2"):
        mass_properties(P.replace(rotor_inertia_kg_m2=1e-4))
    # Two 0.2 kg wheels at l = 0.15 m already have 2 * 0.2 * 0.15^2 = 9e-3 kg m^2 > Iz.
    with pytest.raises(ParameterError, match="yaw_inertia_kg_m2"):
        mass_properties(P.replace(yaw_inertia_kg_m2=5e-3))
