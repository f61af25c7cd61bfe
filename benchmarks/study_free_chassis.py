"""What the free chassis changes, measured from MuJoCo's own runs beside the closed forms.

For the built-in ``free_two_casters_10_15`` and ``free_one_caster_10_15`` (and the planar
``coulomb_10_15`` they change one assumption of), this steps the MuJoCo twin itself and prints,
at rest (t = 0, after the settling) and in the steady turn (the mean over the last half of the
run):

- every contact's normal load and sink (wheels N1, N2; each caster), and each caster's condim
  and friction (frictionless: condim 1, no tangential rows);
- the chassis' pitch and roll;
- beside them, the hand-derived rest (``ddxval.mjcf.support.resting_twin``: loads in the ratio
  of the contacts' 1/A, the wheel A from the free body's inverse inertia) and the sink and
  rolling radius r - s/2 that follow from each wheel's load (``ddxval.soft_contact``);
- the steady turn's roll load transfer, N2 - N1 against m a_lat h / l (the centripetal force
  at the floor, the CM at the axle's height h = r - s above it, only the wheels resisting roll);
- with ``--budget``, the error budget of each scenario (steps, residual), which takes the
  suite's runs (about a minute here).

    python benchmarks/study_free_chassis.py [--budget]
"""

from __future__ import annotations

import argparse

import mujoco
import numpy as np

from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.mjcf.simulate import mujoco_options, plan_scenario
from ddxval.mjcf.support import resting_twin
from ddxval.scenario import Scenario
from ddxval.soft_contact import rest_sink_m

SCENARIOS = ("coulomb_10_15", "free_two_casters_10_15", "free_one_caster_10_15")
FULL = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _run(scenario: Scenario) -> dict[str, np.ndarray]:
    """Per sample: each named contact's normal load and sink, pitch, roll, v, omega."""
    plan = plan_scenario(scenario)
    model = plan.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, plan.initial_state, FULL)
    controls = plan.controls()
    geoms = [model.geom(i).name for i in range(model.ngeom)]
    contacts = [g for g in geoms if g.startswith(("wheel", "caster"))]
    rows: dict[str, list[float]] = {k: [] for k in ["pitch", "roll", "v", "omega"]}
    for name in contacts:
        rows[f"N {name}"], rows[f"sink {name}"] = [], []
    samples = set(plan.sample_steps.tolist())
    force = np.zeros(6)
    for j in range(plan.n_steps):
        data.ctrl[:] = controls[j]
        qpos, qvel = data.qpos.copy(), data.qvel.copy()
        mujoco.mj_step(model, data)  # contacts, forces of the step's start state
        if j not in samples:
            continue
        seen = {name: (0.0, 0.0) for name in contacts}
        for i in range(data.ncon):
            contact = data.contact[i]
            name = geoms[contact.geom2] if geoms[contact.geom1] == "floor" else geoms[contact.geom1]
            mujoco.mj_contactForce(model, data, i, force)
            seen[name] = (seen[name][0] + abs(force[0]), -contact.dist)
        for name, (load, sink) in seen.items():
            rows[f"N {name}"].append(load)
            rows[f"sink {name}"].append(sink)
        _tilt(model, qpos, qvel, rows)
    return {k: np.array(v) for k, v in rows.items()}


def _tilt(model: mujoco.MjModel, qpos: np.ndarray, qvel: np.ndarray, rows: dict) -> None:
    """Pitch (nose down +) and roll (left side up +) of the chassis, v and yaw rate."""
    free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "free")
    if free < 0:
        yaw = qpos[model.joint("yaw").qposadr[0]]
        velocity = qvel[[model.joint("x").dofadr[0], model.joint("y").dofadr[0]]]
        rows["pitch"].append(0.0)
        rows["roll"].append(0.0)
        rows["omega"].append(qvel[model.joint("yaw").dofadr[0]])
    else:
        a, b = model.jnt_qposadr[free], model.jnt_dofadr[free]
        matrix = np.zeros(9)
        mujoco.mju_quat2Mat(matrix, qpos[a + 3 : a + 7])
        matrix = matrix.reshape(3, 3)
        yaw = np.arctan2(matrix[1, 0], matrix[0, 0])
        rows["pitch"].append(-np.arcsin(np.clip(matrix[2, 0], -1, 1)))
        rows["roll"].append(np.arctan2(matrix[2, 1], matrix[2, 2]))
        velocity = qvel[b : b + 2]
        rows["omega"].append((matrix @ qvel[b + 3 : b + 6])[2])
    rows["v"].append(velocity @ np.array([np.cos(yaw), np.sin(yaw)]))


def _report(name: str) -> None:
    scenario = builtin_scenario(name)
    options = mujoco_options(scenario)
    p = scenario.parameters
    rest = resting_twin(p, options)
    run = _run(scenario)
    steady = slice(len(run["v"]) // 2, None)
    print(f"\n== {name}: MuJoCo {options.variant}"
          + (f", {options.casters} caster(s)" if options.variant == "free" else ""))  # fmt: skip
    print(
        f"  hand: wheel load {rest.wheel_load_N:.4f} N, sink {rest.wheel_sink_m * 1e3:.5f} mm,"
        f" A_w {rest.wheel_inverse_inertia_1_kg:.6f} 1/kg; caster loads "
        f"{[round(f, 4) for f in rest.caster_loads_N]} N, sinks "
        f"{[round(s * 1e3, 5) for s in rest.caster_sinks_m]} mm; pitch {rest.pitch_rad:.3e} rad"
    )
    print(f"  {'quantity':22s} {'rest (t=0)':>12s} {'steady turn':>12s}")
    for key, values in run.items():
        scale, unit = (1e3, "mm") if key.startswith("sink") else (1.0, "")
        print(
            f"  {key:22s} {values[0] * scale:12.6f} {np.mean(values[steady]) * scale:12.6f} {unit}"
        )
    constraint = options.soft_constraint
    for side in ("left", "right"):
        load = float(np.mean(run[f"N wheel_{side}"][steady]))
        sink = rest_sink_m(constraint, load, rest.wheel_inverse_inertia_1_kg, p.wheel_radius_m)
        print(
            f"  {side} wheel in the turn: its load {load:.4f} N -> sink {sink * 1e3:.5f} mm, "
            f"rolling radius {(p.wheel_radius_m - sink / 2) * 1e3:.5f} mm (measured sink "
            f"{np.mean(run[f'sink wheel_{side}'][steady]) * 1e3:.5f} mm)"
        )
    v, omega = np.mean(run["v"][steady]), np.mean(run["omega"][steady])
    height = p.wheel_radius_m - rest.wheel_sink_m
    transfer = p.mass_kg * v * omega * height / p.half_axle_m
    measured = np.mean(run["N wheel_right"][steady] - run["N wheel_left"][steady])
    print(
        f"  roll load transfer N2 - N1: measured {measured:.4f} N, m v omega h / l "
        f"{transfer:.4f} N (v {v:.4f} m/s, omega {omega:.4f} rad/s)"
    )
    model = plan_scenario(scenario).model
    for i in range(model.ngeom):
        if model.geom(i).name.startswith("caster"):
            print(
                f"  {model.geom(i).name}: condim {model.geom_condim[i]}, friction "
                f"{model.geom_friction[i]}, priority {model.geom_priority[i]}"
            )


def _budgets() -> None:
    from ddxval.compare.pipeline.suite import run_suite

    result = run_suite([builtin_scenario(name) for name in SCENARIOS])
    for item in result.scenarios:
        budget = item.budget
        print(
            f"\n{item.scenario.name}: divergence {np.hypot(*budget.divergence_m) * 1e3:.4f} mm,"
            f" residual {budget.residual_m * 1e3:.4f} mm (uncertainty "
            f"{budget.uncertainty_m * 1e3:.2e} mm, closed: {budget.closed})"
        )
        for step in budget.steps:
            print(
                f"  {step.name:25s} modelled {step.modelled_m * 1e3:10.4f} mm  predicted "
                f"{step.predicted_m * 1e3:10.4f} mm  remaining {step.remaining_norm_m * 1e3:10.4f}"
                f" mm  heading gap {step.heading_gap_rad:+.3e} rad"
            )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--budget", action="store_true", help="also each scenario's budget")
    args = parser.parse_args()
    for name in SCENARIOS:
        _report(name)
    if args.budget:
        _budgets()


if __name__ == "__main__":
    main()
