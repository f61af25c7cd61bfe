"""MuJoCo's noslip on the twin against hand derivations (``ddxval.noslip``): converged, it makes
the friction rows hard; after k sweeps it leaves (b/a)^(2k) of the longitudinal rows' error; the
convergence estimate reports the shift of its stopping."""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import pytest

from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.mjcf import simulate
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import prepare
from ddxval.mjcf.simulator import (
    EXACT_NOSLIP_ITERATIONS,
    EXACT_NOSLIP_TOLERANCE,
    SIMULATOR,
    exact_noslip,
    exact_solver,
    solves_exactly,
)
from ddxval.noslip import noslip_leftover, noslip_rows
from ddxval.soft_contact import SoftConstraint, soft_contact

P = PAPER_PARAMETERS
CONTACT = soft_contact(P, SoftConstraint())
ROWS = noslip_rows(P, SoftConstraint())
B = CONTACT.damping_1_s  # 2 / (dmax timeconst) = 105.26 /s
STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS.value | mujoco.mjtState.mjSTATE_WARMSTART.value
CONVERGED = {"noslip_iterations": EXACT_NOSLIP_ITERATIONS,
             "noslip_tolerance": EXACT_NOSLIP_TOLERANCE}  # fmt: skip


def _sliding(options: MujocoOptions) -> tuple[mujoco.MjModel, mujoco.MjData]:
    """The twin at rest on the floor (settled), its chassis then moving 1 mm/s along +x while
    the wheels stand still and the motors carry no current: both contact points slide at
    1 mm/s, no force but friction's acting along the floor."""
    model, rest = prepare(P, options)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, rest, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data.qvel[0] = 1e-3
    mujoco.mj_forward(model, data)
    return model, data


def _friction_rows(model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
    """The indices of the contacts' friction rows (each contact's rows 1 and 2)."""
    return np.array([data.contact[j].efc_address + k for j in range(data.ncon) for k in (1, 2)])


@pytest.mark.parametrize("noslip", [False, True])
def test_converged_noslip_makes_the_sliding_decay_at_the_reference_rate(noslip: bool) -> None:
    """Both wheels slide alike along x at v_p, nothing else acting along the floor.

    Soft rows (MuJoCo's main solver): each longitudinal row's force solves
    (A + R) f = aref - J qacc_smooth = -B v_p, A = [[a, b], [b, a]] over the two wheels, so
    f = -B v_p / (a + b + R) on each and J qacc = (a + b) f = -B v_p (a + b) / (a + b + R):
    R slows the decay (a + b = 2/m + rho^2/J: both wheels push the chassis). Hard rows (noslip
    converged, R = 0): J qacc = aref = -B v_p. One Euler step then takes v_p to
    (1 - rate dt) v_p, to within the wheels' implicitly integrated hinge damping (its relative
    dt b/J = 5e-4 of the wheels' 3% share of the decrement: 1.6e-6).
    """
    options = MujocoOptions(integrator="euler", tolerance=1e-15, **(CONVERGED if noslip else {}))
    model, data = _sliding(options)
    rows = _friction_rows(model, data)
    jacobian = data.efc_J.reshape(data.nefc, model.nv)[rows]
    sliding = jacobian @ data.qvel
    pair = ROWS.longitudinal_diagonal_1_kg + ROWS.longitudinal_coupling_1_kg
    rate = B if noslip else B * pair / (pair + CONTACT.friction_regulariser_1_kg)
    moving = np.abs(sliding) > 1e-6  # the rows along x (the others see 3e-14 m/s of settling)
    assert moving.sum() == 2
    np.testing.assert_allclose((jacobian @ data.qacc)[moving], -rate * sliding[moving],
                               rtol=1e-8)  # fmt: skip
    mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    after = data.efc_J.reshape(data.nefc, model.nv)[rows] @ data.qvel
    np.testing.assert_allclose(after[moving] / sliding[moving],
                               1.0 - rate * options.timestep_s, rtol=0, atol=1e-5)  # fmt: skip


def _turning_state() -> tuple[mujoco.MjModel, np.ndarray]:
    """The twin 0.3 s into a 10/15 V turn from rest (accelerating: the wheels pull), on a copy
    of the cached model (``_chassis_forces`` changes its noslip settings)."""
    cached, rest = prepare(P, MujocoOptions(tolerance=1e-15))
    model = copy.copy(cached)
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, rest, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    data.ctrl[:] = (10.0, 15.0)
    mujoco.mj_step(model, data, nstep=300)
    state = np.empty(mujoco.mj_stateSize(model, STATE))
    mujoco.mj_getState(model, data, state, STATE)
    return model, state


def _chassis_forces(model: mujoco.MjModel, state: np.ndarray, iterations: int,
                    tolerance: float) -> tuple[np.ndarray, mujoco.MjData]:  # fmt: skip
    """Each contact's friction (forward, left) in chassis axes, N, after mj_forward with the
    given noslip settings written into ``model`` (contacts in MuJoCo's order; rows 1, 2 along
    the contact frame's tangents)."""
    model.opt.noslip_iterations, model.opt.noslip_tolerance = iterations, tolerance
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, state, STATE)
    mujoco.mj_forward(model, data)
    theta = data.qpos[model.joint("yaw").qposadr[0]]
    ahead, left = (np.cos(theta), np.sin(theta), 0.0), (-np.sin(theta), np.cos(theta), 0.0)
    forces = []
    for j in range(data.ncon):
        frame, adr = data.contact[j].frame.reshape(3, 3), data.contact[j].efc_address
        world = frame[1] * data.efc_force[adr + 1] + frame[2] * data.efc_force[adr + 2]
        forces.append((world @ ahead, world @ left))
    return np.array(forces), data


def test_noslip_takes_the_soft_rows_creep_out_of_a_pulling_turn() -> None:
    """0.3 s into the turn the wheels pull (about 1 to 5 N each): MuJoCo's soft rows hold
    J qacc - aref = -R f, the creep R f / B of each contact point's sliding beyond the lag's;
    converged noslip holds J qacc - aref = 0 on every friction row (R = 0)."""
    model, state = _turning_state()
    for iterations, tolerance, soft in ((0, 1e-6, True),
                                        (EXACT_NOSLIP_ITERATIONS, EXACT_NOSLIP_TOLERANCE, False)):
        _, data = _chassis_forces(model, state, iterations, tolerance)
        rows = _friction_rows(model, data)
        jacobian = data.efc_J.reshape(data.nefc, model.nv)[rows]
        residual = jacobian @ data.qacc - data.efc_aref[rows]
        creep = -data.efc_R[rows] * data.efc_force[rows] if soft else np.zeros(rows.size)
        assert np.max(np.abs(data.efc_R[rows] * data.efc_force[rows])) > 0.01  # m/s^2
        np.testing.assert_allclose(residual, creep, rtol=0, atol=1e-9)


@pytest.mark.parametrize("sweeps", [1, 3])
def test_each_noslip_sweep_leaves_the_closed_form_share_of_the_creep(sweeps: int) -> None:
    """Gauss-Seidel over the two contacts, from the main solver's (soft) forces, with the rows'
    A in chassis axes (``ddxval.noslip``): the longitudinal errors e = f - f_hard after k sweeps
    are (-(b/a)^(2k-1), (b/a)^(2k)) times the last-swept wheel's start error, b/a =
    (1/m - l^2/Iz) / (1/m + l^2/Iz + rho^2/J) = 0.813 here; the lateral rows, one row twice,
    have their sum hard after the first block. From the second sweep on, each sweep's cost
    improvement is (b/a)^4 of the one before (quadratic in the error). Tolerance 0: exactly k
    sweeps."""
    model, state = _turning_state()
    soft, _ = _chassis_forces(model, state, 0, 1e-6)
    hard, _ = _chassis_forces(model, state, EXACT_NOSLIP_ITERATIONS, EXACT_NOSLIP_TOLERANCE)
    swept, data = _chassis_forces(model, state, sweeps, 0.0)
    wheels = [model.geom(f"wheel_{side}").id for side in ("left", "right")]
    assert [int(data.contact[j].geom[1]) for j in range(2)] == wheels  # swept left, then right
    start = soft[:, 0] - hard[:, 0]
    assert np.hypot(*start) > 0.5  # the soft rows' creep is worth half a newton here
    np.testing.assert_allclose(swept[:, 0] - hard[:, 0], noslip_leftover(ROWS, start, sweeps),
                               rtol=1e-6, atol=1e-9)  # fmt: skip
    assert swept[:, 1].sum() == pytest.approx(hard[:, 1].sum(), abs=1e-12)
    assert data.solver_niter[0] == 1 + sweeps  # one Newton iteration solves the soft rows
    improvements = np.array([data.solver[i].improvement for i in range(1, 1 + sweeps)])
    np.testing.assert_allclose(improvements[2:] / improvements[1:-1], ROWS.ratio**4, rtol=1e-6)


def test_the_exact_solves_iterate_the_noslip_to_round_off() -> None:
    options = MujocoOptions(noslip_iterations=10)
    assert exact_noslip(MujocoOptions()) == MujocoOptions()  # no noslip: nothing to converge
    converged = exact_noslip(options)
    assert (converged.noslip_iterations, converged.noslip_tolerance) == (
        EXACT_NOSLIP_ITERATIONS, EXACT_NOSLIP_TOLERANCE)  # fmt: skip
    assert converged.solver == options.solver and converged.tolerance == options.tolerance
    assert exact_solver(options).noslip_tolerance == EXACT_NOSLIP_TOLERANCE
    assert solves_exactly(exact_solver(options))
    assert not solves_exactly(dataclasses.replace(exact_solver(options), noslip_iterations=10))


def test_the_estimate_reports_the_noslip_shift_then_the_solver_shift() -> None:
    """The twin as run (noslip 10 sweeps at 1e-6, Newton at 1e-8) -> the same twin with its
    noslip converged (run here directly) -> every step solved exactly: the two shifts add up to
    the twin minus the exact solve."""
    scenario = paper_scenario("noslip", 10.0, 15.0, duration_s=0.3)
    twin_options = MujocoOptions(noslip_iterations=10)
    as_run = scenario.with_options("mujoco", twin_options)
    twin = simulate(as_run)
    converged = simulate(scenario.with_options("mujoco", exact_noslip(twin_options)))
    exact = simulate(scenario.with_options("mujoco", exact_solver(twin_options)))
    (estimate,) = SIMULATOR.convergence([as_run], [twin])
    info = estimate.info
    noslip = np.array([info["noslip_shift_x_m"], info["noslip_shift_y_m"]])
    solver = np.array([info["solver_shift_x_m"], info["solver_shift_y_m"]])
    np.testing.assert_allclose(noslip, twin.final_position_m - converged.final_position_m,
                               rtol=0, atol=1e-15)  # fmt: skip
    np.testing.assert_allclose(solver, converged.final_position_m - exact.final_position_m,
                               rtol=0, atol=1e-15)  # fmt: skip
    assert np.hypot(*noslip) > 1e-7  # ten sweeps at 1e-6 leave some creep
    (plain,) = SIMULATOR.convergence([scenario], [simulate(scenario)])
    assert "noslip_shift_x_m" not in plain.info
