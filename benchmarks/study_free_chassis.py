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
- the sink's lag behind its load while the turn builds up (0.5 to 3 s): MuJoCo's measured
  (static sink of the measured load - measured sink) / (d sink/dt), beside the closed form
  tau_n = B / (R_n dN/ds) (``ddxval.soft_contact.sink_lag_s``);
- where the settled twin starts: its centre of mass' x at t = 0 beside (r - s/2) phi
  (``ddxval.mjcf.support.settled_start_m``);
- on one caster, the pitch load transfer (the budget's "pitch load transfer"): the wheels'
  total load in the steady turn against the pitch balance's m h a_x / x_k, a_x =
  -omega (u + d omega) the centre of mass' longitudinal acceleration;
- on two casters, the roll heave (the budget's "roll heave"): the wheels' total load in the
  steady turn against 2 k_h (N2 - N1)^2 (``ddxval.mjcf.support.roll_heave_1_N``);
- with ``--budget``, the error budget of each scenario (steps, residual, and the residual
  along and across the heading over the run), and of the two-caster one with the impedance
  held constant (``constant_impedance``: its load-following creep and roll heave are then 0,
  the regularisers no longer following the wheels' loads, the sinks linear in them), which
  takes the suite's runs (about a minute here).

    python benchmarks/study_free_chassis.py [--budget]
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import mujoco
import numpy as np

from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.mjcf.build import CASTER_OFFSETS_M, CM_OFFSET_M
from ddxval.mjcf.simulate import mujoco_options, plan_scenario
from ddxval.mjcf.support import resting_twin, roll_heave_1_N, roll_transfer, settled_start_m
from ddxval.scenario import Scenario
from ddxval.soft_contact import WheelSupport, rest_sink_m, sink_lag_s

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
    rows: dict[str, list[float]] = {k: [] for k in ["x", "pitch", "roll", "v", "u", "omega"]}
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
    """The chassis' x, pitch (nose down +), roll (left side up +), v, u (its axle midpoint's
    lateral speed) and yaw rate."""
    free = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "free")
    if free < 0:
        yaw = qpos[model.joint("yaw").qposadr[0]]
        rows["x"].append(qpos[model.joint("x").qposadr[0]])
        velocity = qvel[[model.joint("x").dofadr[0], model.joint("y").dofadr[0]]]
        rows["pitch"].append(0.0)
        rows["roll"].append(0.0)
        rows["omega"].append(qvel[model.joint("yaw").dofadr[0]])
    else:
        a, b = model.jnt_qposadr[free], model.jnt_dofadr[free]
        rows["x"].append(qpos[a])
        matrix = np.zeros(9)
        mujoco.mju_quat2Mat(matrix, qpos[a + 3 : a + 7])
        matrix = matrix.reshape(3, 3)
        yaw = np.arctan2(matrix[1, 0], matrix[0, 0])
        rows["pitch"].append(-np.arcsin(np.clip(matrix[2, 0], -1, 1)))
        rows["roll"].append(np.arctan2(matrix[2, 1], matrix[2, 2]))
        velocity = qvel[b : b + 2]
        rows["omega"].append((matrix @ qvel[b + 3 : b + 6])[2])
    rows["v"].append(velocity @ np.array([np.cos(yaw), np.sin(yaw)]))
    rows["u"].append(velocity @ np.array([-np.sin(yaw), np.cos(yaw)]))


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
    if options.variant == "free":
        _free_findings(scenario, run, steady)
    model = plan_scenario(scenario).model
    for i in range(model.ngeom):
        if model.geom(i).name.startswith("caster"):
            print(
                f"  {model.geom(i).name}: condim {model.geom_condim[i]}, friction "
                f"{model.geom_friction[i]}, priority {model.geom_priority[i]}"
            )


def _free_findings(scenario: Scenario, run: dict[str, np.ndarray], steady: slice) -> None:
    """The free twin's sink lag, settled start and (one caster) pitch load transfer."""
    p, options = scenario.parameters, mujoco_options(scenario)
    rest, constraint = resting_twin(p, options), options.soft_constraint
    support = WheelSupport(rest.wheel_load_N, rest.wheel_inverse_inertia_1_kg)
    t = scenario.sample_times_s[: len(run["v"])]
    build_up = (t > 0.5) & (t < 3.0)
    sink, load = run["sink wheel_right"], run["N wheel_right"]
    static = np.array([rest_sink_m(constraint, n, support.inverse_inertia_1_kg, p.wheel_radius_m)
                       for n in load[build_up]])  # fmt: skip
    rate = np.gradient(sink, t)[build_up]
    measured = np.sum((static - sink[build_up]) * rate) / np.sum(rate * rate)
    print(f"  sink lag (outer wheel, 0.5-3 s): measured {measured * 1e3:.2f} ms, "
          f"tau_n = B / (R_n dN/ds) {sink_lag_s(p, constraint, support) * 1e3:.2f} ms")
    print(f"  settled start: x(0) {run['x'][0] * 1e6 - 1e6 * CM_OFFSET_M[options.casters]:.3f}"
          f" um ahead (the axle), (r - s/2) phi {settled_start_m(p, options) * 1e6:.3f} um")
    if options.casters != 1:
        transfer = run["N wheel_right"][steady] - run["N wheel_left"][steady]
        total = run["N wheel_left"][steady] + run["N wheel_right"][steady]
        heave = 2 * roll_heave_1_N(p, options) * np.mean(transfer**2)
        gained = np.mean(total) - 2 * rest.wheel_load_N
        print(f"  roll heave (steady turn): wheels' total load {gained:+.5f} N from rest, "
              f"2 k_h (N2 - N1)^2 {heave:+.5f} N")
        return
    d, x_k = CM_OFFSET_M[1], CASTER_OFFSETS_M[1][0]
    h, _ = roll_transfer(p, options)
    omega, u = run["omega"][steady], run["u"][steady]
    expected = p.mass_kg * h * np.mean(-omega * (u + d * omega)) / x_k
    total = np.mean(run["N wheel_left"][steady] + run["N wheel_right"][steady])
    moved = total - 2 * rest.wheel_load_N
    print(f"  pitch load transfer (steady turn): wheels' total load {moved:+.4f} N from rest,"
          f" m h a_x / x_k {expected:+.4f} N")


def constant_impedance(scenario: Scenario) -> Scenario:
    """The scenario with MuJoCo's impedance held at the rest wheel's d(s_0) (solimp dmin = dmax
    = d(s_0), timeconst scaled by dmax / d(s_0) so that B = 2 / (dmax tc) and K keep their
    values): the regularisers R = (1 - d)/d A no longer follow each wheel's load, the rest is
    unchanged (on two casters every contact rests at s_0). The reference follows, as it takes
    the twin's settings."""
    options = mujoco_options(scenario)
    rest = resting_twin(scenario.parameters, options)
    d0 = options.soft_constraint.impedance(rest.wheel_sink_m)
    _, dmax, width, mid, power = options.solimp
    timeconst, dampratio = options.solref
    held = replace(options, solimp=(d0, d0, width, mid, power),
                   solref=(timeconst * dmax / d0, dampratio))  # fmt: skip
    return replace(scenario.with_options("mujoco", held), name=f"{scenario.name}_constant_d")


def _budgets() -> None:
    from ddxval.compare.pipeline.suite import run_suite

    scenarios = [builtin_scenario(name) for name in SCENARIOS]
    scenarios.append(constant_impedance(builtin_scenario("free_two_casters_10_15")))
    result = run_suite(scenarios)
    for item in result.scenarios:
        budget = item.budget
        print(
            f"\n{item.scenario.name}: divergence {np.hypot(*budget.divergence_m) * 1e3:.4f} mm,"
            f" residual {budget.residual_m * 1e6:.3f} um (max {budget.residual_max_m * 1e6:.3f}"
            f" um, uncertainty {budget.uncertainty_m * 1e6:.3f} um, closed: {budget.closed})"
        )
        target = item.runs["mujoco"].convergence.converged
        aligned = budget.aligned
        heading = target.theta
        dx, dy = target.x - aligned.x, target.y - aligned.y
        along = dx * np.cos(heading) + dy * np.sin(heading)
        across = dy * np.cos(heading) - dx * np.sin(heading)
        for time in (1.0, 3.0, 5.0, 10.0, 15.0, 20.0):
            k = int(np.argmin(np.abs(aligned.t - time)))
            print(f"  residual at {aligned.t[k]:5.1f} s: along {along[k] * 1e6:+8.3f} um, across "
                  f"{across[k] * 1e6:+8.3f} um")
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
