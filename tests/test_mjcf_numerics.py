"""Numerical behaviour of the twin: timestep convergence and the energy balance."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ddxval import PAPER_PARAMETERS, RobotParameters, paper_scenario
from ddxval.mjcf import prepare, simulate
from ddxval.mjcf.options import MujocoOptions


@pytest.mark.parametrize("integrator", ["implicitfast", "rk4"])
def test_timestep_convergence_is_first_order_for_every_integrator(integrator: str) -> None:
    # Richardson: with e(h) = C h^p, p = log2 |q(h) - q(h/2)| / |q(h/2) - q(h/4)| and the error
    # of q(h/4) is |q(h/2) - q(h/4)| / (2^p - 1). The dcmotor's current update holds the wheel
    # speed fixed over a step (an explicit coupling of the electrical and mechanical states), so
    # the scheme is first order whatever the integrator: p = 1, RK4 included.
    scenario = paper_scenario("turn", 10.0, 15.0, duration_s=3.0).with_options(
        "mujoco", MujocoOptions(integrator=integrator, timestep_s=0.002)
    )
    runs = [simulate(scenario, timestep_s=h) for h in (0.002, 0.001, 0.0005)]
    for name in ("x", "theta", "w1", "i1"):
        coarse, mid, fine = (getattr(run, name)[-1] for run in runs)
        order = np.log2(abs(coarse - mid) / abs(mid - fine))
        assert order == pytest.approx(1.0, abs=0.1), name
        error = abs(mid - fine) / (2.0**order - 1.0)
        assert error < 1e-3 * max(1.0, abs(fine)), name


def _energy_terms(parameters: RobotParameters, voltages: tuple[float, float], duration_s: float):
    """Step the twin and integrate each power over every step (rectangle rule, start of step).

    Returns (electrical input, resistive, viscous, contact dissipation, stored-energy change),
    J. Stored energy: MuJoCo's potential + kinetic energy (mjENBL_ENERGY; the kinetic energy
    includes the rotor armature) plus the inductors' L i^2 / 2. Contact dissipation is minus
    the power of the constraint forces, -qfrc_constraint . qvel.
    """
    model, initial = prepare(parameters, MujocoOptions())
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, initial, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    wheels = [model.joint(f"wheel_{side}").dofadr[0] for side in ("left", "right")]
    dt = model.opt.timestep
    p = parameters
    data.ctrl[:] = voltages
    totals = np.zeros(4)
    stored = []
    for step in range(round(duration_s / dt) + 1):
        current, qvel = data.act.copy(), data.qvel.copy()
        mujoco.mj_step(model, data)  # data.energy and qfrc_constraint: of the state before it
        stored.append(data.energy.sum() + 0.5 * p.inductance_H * np.sum(current**2))
        if step == round(duration_s / dt):
            break
        totals += dt * np.array([
            np.dot(voltages, current),
            p.resistance_ohm * np.sum(current**2),
            p.viscous_friction_Nm_s_per_rad * np.sum(qvel[wheels] ** 2),
            -np.dot(data.qfrc_constraint, qvel),
        ])  # fmt: skip
    return (*totals, stored[-1] - stored[0])


@pytest.mark.parametrize(
    ("mu", "voltages"), [(0.6, (10.0, 15.0)), (0.05, (-10.0, 10.0))], ids=["turn", "icy-spin"]
)
def test_energy_balance_closes(mu: float, voltages: tuple[float, float]) -> None:
    # Energy conservation: U i = R i^2 + L i di/dt + k i w per motor, and the mechanical power
    # k i w goes into kinetic + potential energy, the shaft's B w^2 and the contact. Summed over
    # 3 s, the residual is the integrator's O(dt) error: stated tolerance 2e-4 of the input.
    parameters = PAPER_PARAMETERS.replace(friction_coefficient=mu)
    energy_in, resistive, viscous, contact, stored = _energy_terms(parameters, voltages, 3.0)
    assert contact >= 0.0  # contacts only dissipate
    residual = energy_in - resistive - viscous - contact - stored
    assert abs(residual) < 2e-4 * energy_in
