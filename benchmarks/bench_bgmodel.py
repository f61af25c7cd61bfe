"""Speed of the bond-graph engine: deriving equations, one robot run, a batch of 1,000 runs.

Usage: python benchmarks/bench_bgmodel.py [--repeat 9] [--batch-repeat 3] [--baseline DIR]

Prints medians (wall time, s) of
1. ``derive_equations`` + ``compile_model`` on R-L-C ladders of 10, 20, 40 and 80 states and on
   the robot's graph for each contact law (with ``--baseline DIR``, also another checkout's,
   e.g. main's, in alternating rounds, and the ratio);
2. the robot's 20 s paper scenario (10/15 V, paper contact law, rtol 1e-8) through
   ``bgmodel.simulate.simulate`` against a hand-written numpy right-hand side of the same
   equations in momenta with ``scipy.integrate.solve_ivp`` (same method, tolerances, output
   times);
3. the same scenario as the suite runs it (rtol 1e-8, atol 1e-10, output every 10 ms, the
   trajectory's signals included) against a hand-written numpy right-hand side in flows
   (i, w, v, omega, theta, x, y) given to the same ``solve_ivp`` call: ``simulate_reference``
   as the robot code calls the engine today, and the engine called as the robot can call it
   (the graph from ``ddxval.reference.robot.build_robot_graph``, co-energy states, constant inputs);
4. 1,000 scenarios (25 voltage pairs x 40 friction coefficients) in one batched solve, with
   one batch member checked against its own solve.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

from bgmodel.elements import C, I, OneJunction, R, Se, ZeroJunction
from bgmodel.equations import derive_equations
from bgmodel.graph import BondGraph
from bgmodel.simulate import Model, compile_model, simulate
from ddxval import PAPER_PARAMETERS, paper_scenario
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.robot import GraphStructure, build_robot_graph, parameter_values, robot_model
from ddxval.reference.simulator import TRAJECTORY_SIGNALS, reference_options, simulate_reference

Array = np.ndarray
DURATION_S = 20.0
T_EVAL = np.linspace(0.0, DURATION_S, 2001)
ROBOT_STATES = ["p_chassis.m", "p_chassis.Iz", "p_left.L", "p_left.J", "p_right.L", "p_right.J",
                "chassis.theta", "chassis.x", "chassis.y"]  # fmt: skip
INPUTS = {"left.U": 10.0, "right.U": 15.0}


def median_times(repeat: int, *runs: Callable[[], object]) -> list[float]:
    """Median wall time of ``repeat`` calls of each run, s; runs take turns, so a change in
    machine load hits them alike."""
    times: list[list[float]] = [[] for _ in runs]
    for _ in range(repeat):
        for run, spent in zip(runs, times, strict=True):
            start = time.perf_counter()
            run()
            spent.append(time.perf_counter() - start)
    return [statistics.median(spent) for spent in times]


def median_time(repeat: int, run: Callable[[], object]) -> float:
    """Median wall time of ``repeat`` calls, s."""
    return median_times(repeat, run)[0]


def ladder(n_states: int) -> BondGraph:
    """Se -> 1(R_k, I_k) -> 0(C_k) -> 1(R_k+1, I_k+1) -> ...: n_states / 2 sections."""
    g = BondGraph(f"RLC ladder, {n_states} states")
    g.add(Se("U", 1.0))
    previous = "U"
    for k in range(1, n_states // 2 + 1):
        g.add(OneJunction(f"1_{k}"), R(f"R{k}", 1.0), I(f"L{k}", 0.1), ZeroJunction(f"0_{k}"),
              C(f"C{k}", 0.01))  # fmt: skip
        g.bond(previous, f"1_{k}")
        g.bond(f"1_{k}", f"R{k}")
        g.bond(f"1_{k}", f"L{k}")
        g.bond(f"1_{k}", f"0_{k}")
        g.bond(f"0_{k}", f"C{k}")
        previous = f"0_{k}"
    return g


def derive_and_compile(graph: BondGraph) -> Model:
    return compile_model(derive_equations(graph))


def derivation_times(repeat: int) -> dict[str, float]:
    """Median derive + compile time, s, of each ladder and of the robot for each contact law."""
    times: dict[str, float] = {}
    for n in (10, 20, 40, 80):
        graph = ladder(n)
        count = len(derive_equations(graph).derivatives)
        assert count == n, f"ladder of {n} states gave {count} equations"
        times[f"ladder {n}"] = median_time(repeat, lambda g=graph: derive_and_compile(g))
    for law in ("paper", "coulomb", "rigid"):
        graph = build_robot_graph(GraphStructure(law))
        times[f"robot {law}"] = median_time(repeat, lambda g=graph: derive_and_compile(g))
    return times


def baseline_times(baseline: str, repeat: int) -> dict[str, float]:
    """``derivation_times`` of another checkout's engine (its ``bgmodel`` and robot first on
    the path), measured by this script in a subprocess."""
    path = os.pathsep.join([baseline, os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path}
    out = subprocess.run([sys.executable, __file__, "--derivation-json", "--repeat", str(repeat)],
                         env=env, cwd=baseline, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def bench_derivation(repeat: int, baseline: str | None, rounds: int = 3) -> None:
    print("\n1. derive_equations + compile_model, R-L-C ladder and robot (median of", repeat,
          "runs" + (f"; median of {rounds} alternating rounds against {baseline}" if baseline
                    else "") + ")")  # fmt: skip
    ours: list[dict[str, float]] = []
    theirs: list[dict[str, float]] = []
    for _ in range(rounds if baseline else 1):
        ours.append(derivation_times(repeat))
        if baseline:
            theirs.append(baseline_times(baseline, repeat))
    print(f"{'graph':>16} {'time, s':>10}" + (f" {'baseline, s':>12} {'ratio':>6}" if baseline
                                                  else ""))  # fmt: skip
    for key in ours[0]:
        mine = statistics.median(t[key] for t in ours)
        line = f"{key:>16} {mine:>10.4f}"
        if baseline:
            base = statistics.median(t[key] for t in theirs)
            line += f" {base:>12.4f} {mine / base:>6.2f}"
        print(line)
    t40 = statistics.median(t["ladder 40"] for t in ours)
    t80 = statistics.median(t["ladder 80"] for t in ours)
    print(f"time(40) = {t40:.4f} s (target < 0.1 s); time(80)/time(40) = {t80 / t40:.2f} "
          "(linear: 2); target against the baseline: within 1.3x")


def hand_written_rhs(u1: float, u2: float) -> Callable[[float, Array], Array]:
    """The paper's robot equations (paper contact law) written out, states ``ROBOT_STATES``."""
    p = PAPER_PARAMETERS
    m, Iz, L, Rw = p.mass_kg, p.yaw_inertia_kg_m2, p.inductance_H, p.resistance_ohm
    k, J, B = p.motor_constant_Nm_per_A, p.rotor_inertia_kg_m2, p.viscous_friction_Nm_s_per_rad
    r, l_, S = p.wheel_radius_m, p.half_axle_m, p.paper_contact_coefficient

    def rhs(t: float, x: Array) -> Array:
        p_m, p_Iz, p_L1, p_J1, p_L2, p_J2, theta = x[:7]
        v, wz = p_m / m, p_Iz / Iz
        i1, i2, w1, w2 = p_L1 / L, p_L2 / L, p_J1 / J, p_J2 / J
        F1 = S * (r * w1 - v + l_ * wz)
        F2 = S * (r * w2 - v - l_ * wz)
        return np.array([F1 + F2, l_ * (F2 - F1), u1 - Rw * i1 - k * w1, k * i1 - B * w1 - r * F1,
                         u2 - Rw * i2 - k * w2, k * i2 - B * w2 - r * F2, wz, v * np.cos(theta),
                         v * np.sin(theta)])  # fmt: skip

    return rhs


def bench_robot(repeat: int) -> None:
    model = compile_model(derive_equations(build_robot_graph()))  # momenta as states
    assert model.state_names == ROBOT_STATES, model.state_names
    values = parameter_values(PAPER_PARAMETERS, ReferenceOptions())
    inputs = INPUTS
    hand = hand_written_rhs(10.0, 15.0)
    y0 = np.zeros(len(ROBOT_STATES))
    print(f"\n2. robot, 20 s, U1 = 10 V, U2 = 15 V, paper law, rtol 1e-8, atol 1e-10, "
          f"{T_EVAL.size} output times (median of {repeat} runs)")  # fmt: skip
    print(f"{'method':>8} {'engine, s':>10} {'hand, s':>10} {'ratio':>7} {'nfev':>7} "
          f"{'max |dy|':>9}")  # fmt: skip
    for method in ("RK45", "DOP853", "LSODA"):
        options = {"method": method, "rtol": 1e-8, "atol": 1e-10, "t_eval": T_EVAL}

        def engine(o: dict = options) -> object:
            return simulate(model, (0.0, DURATION_S), parameters=values, inputs=inputs, **o)

        def by_hand(o: dict = options) -> object:
            return solve_ivp(hand, (0.0, DURATION_S), y0, **o)

        ours, theirs = engine(), by_hand()
        assert ours.success and theirs.success
        difference = float(np.max(np.abs(ours.y - theirs.y)))
        t_engine, t_hand = median_times(repeat, engine, by_hand)
        print(f"{method:>8} {t_engine:>10.4f} {t_hand:>10.4f} {t_engine / t_hand:>7.2f} "
              f"{ours.nfev:>7} {difference:>9.1e}")  # fmt: skip
    scenario = paper_scenario("bench", 10.0, 15.0, duration_s=DURATION_S)
    t_ref = median_time(repeat, lambda: simulate_reference(scenario))
    options = reference_options(scenario)
    print(f"simulate_reference(paper_scenario(10 V, 15 V)) end to end ({options.method}"
          f", rtol {options.rtol:g}): {t_ref:.4f} s")  # fmt: skip
    print("targets: engine/hand within 1.5x, engine under 0.05 s")


FLOW_STATES = ("i1", "w1", "i2", "w2", "v", "omega", "theta", "x", "y")


def hand_written_flows(u1: float, u2: float) -> Callable[[float, Array], Array]:
    """The paper's robot equations (paper contact law) in flows ``FLOW_STATES``:
    L di/dt = U - R i - k w, J dw/dt = k i - B w - r F, m dv/dt = F1 + F2,
    Iz domega/dt = l (F2 - F1), with F1 = S (r w1 - v + l omega), F2 = S (r w2 - v - l omega)."""
    p = PAPER_PARAMETERS
    m, Iz, L, Rw = p.mass_kg, p.yaw_inertia_kg_m2, p.inductance_H, p.resistance_ohm
    k, J, B = p.motor_constant_Nm_per_A, p.rotor_inertia_kg_m2, p.viscous_friction_Nm_s_per_rad
    r, l_, S = p.wheel_radius_m, p.half_axle_m, p.paper_contact_coefficient

    def rhs(t: float, x: Array) -> Array:
        i1, w1, i2, w2, v, wz, theta = x[:7]
        F1 = S * (r * w1 - v + l_ * wz)
        F2 = S * (r * w2 - v - l_ * wz)
        return np.array([(u1 - Rw * i1 - k * w1) / L, (k * i1 - B * w1 - r * F1) / J,
                         (u2 - Rw * i2 - k * w2) / L, (k * i2 - B * w2 - r * F2) / J,
                         (F1 + F2) / m, l_ * (F2 - F1) / Iz, wz, v * np.cos(theta),
                         v * np.sin(theta)])  # fmt: skip

    return rhs


def hand_trajectory(sol: object) -> dict[str, Array]:
    """The trajectory's signals from the hand solve (flows are states; forces computed)."""
    p = PAPER_PARAMETERS
    r, l_, S = p.wheel_radius_m, p.half_axle_m, p.paper_contact_coefficient
    i1, w1, i2, w2, v, wz, theta, x, y = sol.y  # type: ignore[attr-defined]
    F1, F2 = S * (r * w1 - v + l_ * wz), S * (r * w2 - v - l_ * wz)
    return {"x": x, "y": y, "theta": theta, "v": v, "theta_dot": wz, "w1": w1, "w2": w2,
            "i1": i1, "i2": i2, "F1": F1, "F2": F2}  # fmt: skip


def engine_trajectory(model: Model, values: dict[str, float], t: Array, method: str) -> object:
    """The robot through the engine as its code can call it: constant inputs, the
    trajectory's signals evaluated on the output grid."""
    eq = model.equations
    result = simulate(model, (0.0, DURATION_S), parameters=values, inputs=INPUTS, t_eval=t,
                      method=method, rtol=1e-8, atol=1e-10)  # fmt: skip
    result.raise_for_status()
    signals = result.evaluate([eq.signals[name] for name in TRAJECTORY_SIGNALS.values()])
    return result, dict(zip(TRAJECTORY_SIGNALS, signals, strict=True))


def bench_reference(repeat: int) -> None:
    scenario = paper_scenario("bench", 10.0, 15.0, duration_s=DURATION_S)
    t = scenario.sample_times_s
    values = parameter_values(PAPER_PARAMETERS, ReferenceOptions())
    model = robot_model(GraphStructure())  # co-energy states, as the reference runs
    hand = hand_written_flows(10.0, 15.0)
    y0 = np.zeros(len(FLOW_STATES))
    print(f"\n3. robot as the suite runs it: 20 s, 10/15 V, paper law, rtol 1e-8, atol 1e-10, "
          f"{t.size} output times, trajectory included (median of {repeat} runs); hand: "
          "numpy RHS in flows")  # fmt: skip
    print(f"{'method':>8} {'hand, s':>8} {'reference, s':>13} {'ratio':>6} {'engine, s':>10} "
          f"{'ratio':>6} {'nfev hand/ref/engine':>21} {'max |dx|':>9}")  # fmt: skip
    for method in ("LSODA", "RK45", "DOP853"):
        options = ReferenceOptions(contact_law="paper", method=method)
        case = scenario.with_options("reference", options)

        def by_hand(m: str = method) -> object:
            sol = solve_ivp(hand, (0.0, DURATION_S), y0, method=m, t_eval=t, rtol=1e-8,
                            atol=1e-10)  # fmt: skip
            return sol, hand_trajectory(sol)

        def reference(c: object = case) -> object:
            return simulate_reference(c)  # type: ignore[arg-type]

        def engine(m: str = method) -> object:
            return engine_trajectory(model, values, t, m)

        (sol, traj), ref, (ours, _) = by_hand(), reference(), engine()
        difference = float(np.max(np.abs(ref.x - traj["x"])))
        difference = max(difference, float(np.max(np.abs(ours.state("chassis.x") - traj["x"]))))
        t_hand, t_ref, t_engine = median_times(repeat, by_hand, reference, engine)
        counts = f"{sol.nfev}/{ref.info['nfev']}/{ours.nfev}"
        print(f"{method:>8} {t_hand:>8.4f} {t_ref:>13.4f} {t_ref / t_hand:>6.2f} "
              f"{t_engine:>10.4f} {t_engine / t_hand:>6.2f} {counts:>21} "
              f"{difference:>9.1e}")  # fmt: skip
    first = compile_model(model.equations)
    start = time.perf_counter()
    engine_trajectory(first, values, t, "LSODA")
    once = time.perf_counter() - start
    again = median_time(repeat, lambda: engine_trajectory(first, values, t, "LSODA"))
    print(f"LSODA on a fresh model (Jacobian compiled in the first call): first {once:.4f} s, "
          f"then {again:.4f} s; target: engine/hand within 1.2x")  # fmt: skip


def batch_grid() -> tuple[Array, Array, Array]:
    """U1 = 10 V, U2 in [5, 20] V (25 values) x mu in [0.3, 0.9] (40 values), shape (1000,)."""
    u2, mu = np.meshgrid(np.linspace(5.0, 20.0, 25), np.linspace(0.3, 0.9, 40), indexing="ij")
    return np.full(u2.size, 10.0), u2.ravel(), mu.ravel()


def bench_batch(repeat: int) -> None:
    model = robot_model(GraphStructure())
    u1, u2, mu = batch_grid()
    values = parameter_values(PAPER_PARAMETERS, ReferenceOptions()) | {"mu": mu}
    member = 617
    single = parameter_values(
        PAPER_PARAMETERS.replace(friction_coefficient=mu[member]), ReferenceOptions()
    )
    member_inputs = {"left.U": u1[member], "right.U": u2[member]}

    def alone(**options: object) -> Array:
        result = simulate(model, (0.0, DURATION_S), parameters=single, inputs=member_inputs,
                          t_eval=T_EVAL, **options)  # fmt: skip
        assert result.success
        return result.y

    exact = alone(method="DOP853", rtol=1e-12, atol=1e-12)
    print(f"\n4. {mu.size} scenarios in one batched solve, 20 s, paper law, {T_EVAL.size} output "
          f"times (median of {repeat} runs); member {member} (U2 = {u2[member]:g} V, "
          f"mu = {mu[member]:.4f}) against its own solve at the same settings and against a "
          "DOP853 rtol 1e-12 solve")  # fmt: skip
    print(f"{'method':>8} {'rtol':>6} {'time, s':>8} {'nfev':>6} {'|batch-own|':>12} "
          f"{'|batch-exact|':>14} {'|own-exact|':>12}")  # fmt: skip
    settings = (("RK45", 1e-6), ("RK45", 1e-8), ("DOP853", 1e-6), ("DOP853", 1e-8),
                ("RK23", 1e-4), ("BDF", 1e-6))  # fmt: skip
    for method, rtol in settings:
        options = {"method": method, "rtol": rtol, "atol": 1e-9}

        def batch(o: dict = options) -> object:
            return simulate(model, (0.0, DURATION_S), parameters=values,
                            inputs={"left.U": u1, "right.U": u2}, t_eval=T_EVAL, **o)  # fmt: skip

        result = batch()
        assert result.success and result.y.shape == (9, mu.size, T_EVAL.size)
        own = alone(**options)
        pairs = ((result.y[:, member], own), (result.y[:, member], exact), (own, exact))
        errors = [float(np.max(np.abs(a - b))) for a, b in pairs]
        elapsed = median_time(repeat, batch)
        print(f"{method:>8} {rtol:>6.0e} {elapsed:>8.3f} {result.nfev:>6} {errors[0]:>12.1e} "
              f"{errors[1]:>14.1e} {errors[2]:>12.1e}")  # fmt: skip
    print("target: under 5 s; |.| is the largest state difference over all output times")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="runs per median (parts 1, 2)")
    parser.add_argument("--batch-repeat", type=int, default=3, help="runs per median (part 3)")
    parser.add_argument("--baseline", help="another checkout (e.g. main) whose derive + compile "
                        "times part 1 measures alongside, in alternating rounds")  # fmt: skip
    parser.add_argument("--derivation-json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.derivation_json:  # a baseline's part 1, for the parent run
        print(json.dumps(derivation_times(args.repeat)))
        return
    print(f"cores: {os.cpu_count()}")
    bench_derivation(args.repeat, args.baseline)
    bench_robot(args.repeat)
    bench_reference(args.repeat)
    bench_batch(args.batch_repeat)


if __name__ == "__main__":
    main()
