"""Study: whether the error budget closes on the MuJoCo solver settings published models use
(CG, PGS, iteration caps of 5) and on noslip, inside the friction cone and where the wheels
skid.

Each case is a coulomb-law scenario run through the whole suite (``run_suite``: both
simulators, the twin's convergence levels and the budget), one setting changed at a time from
the twin's defaults. Printed per case: the divergence, each budget step's shift (the twin-side
"noslip stopping" and "MuJoCo solver stopping" among them), the residual against the closure
tolerance max(1 um, 10 x uncertainty), and the budget's largest open cause if it does not
close. Noslip in a skid is expected to stay open (its cause names it): the noslip law holds
inside the cone only.

    python benchmarks/study_solver_settings.py [--duration 10] [--skid-duration 4]
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from ddxval.compare.cli import process_settings
from ddxval.compare.inputs.scenario_file import builtin_scenario
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import REFERENCE, TWIN, registered
from ddxval.mjcf.options import MujocoOptions
from ddxval.scenario import Scenario
from ddxval.voltage import Constant

SETTINGS: dict[str, dict[str, object]] = {
    "defaults (Newton)": {},
    "cg": {"solver": "cg"},
    "pgs": {"solver": "pgs"},
    "iterations 5, ls 5": {"iterations": 5, "ls_iterations": 5},
    "noslip 10": {"noslip_iterations": 10},
}
CASES = {
    "inside the cone (10/15 V, mu 0.6)": (10.0, 15.0, 0.6, "duration"),
    "skid (-10/15 V, mu 0.1)": (-10.0, 15.0, 0.1, "skid_duration"),
    "hard skid (-15/7.5 V, mu 0.1)": (-15.0, 7.5, 0.1, "skid_duration"),
}


def _case(left_V: float, right_V: float, mu: float, duration_s: float,
          twin: dict[str, object]) -> Scenario:  # fmt: skip
    base = builtin_scenario("coulomb_10_15")
    scenario = dataclasses.replace(
        base, name="study", duration_s=duration_s, budget="report",
        left_voltage=Constant(left_V), right_voltage=Constant(right_V),
        parameters=base.parameters.replace(friction_coefficient=mu),
    )  # fmt: skip
    return scenario.with_options(TWIN, MujocoOptions(**twin))  # type: ignore[arg-type]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="s inside the cone")
    parser.add_argument("--skid-duration", type=float, default=4.0, help="s of the skids")
    args = parser.parse_args()
    process_settings()
    simulators = [registered()[REFERENCE], registered()[TWIN]]
    for label, (left, right, mu, duration) in CASES.items():
        for setting, twin in SETTINGS.items():
            scenario = _case(left, right, mu, getattr(args, duration), twin)
            start = time.perf_counter()
            result = run_suite([scenario], simulators=simulators)
            wall = time.perf_counter() - start
            budget = result.scenarios[0].budget
            if budget is None:
                print(f"{label}, {setting}: no budget (a run failed)")
                continue
            divergence = 1e6 * (budget.divergence_m[0] ** 2 + budget.divergence_m[1] ** 2) ** 0.5
            print(f"{label}, {setting}, {scenario.duration_s:g} s: divergence {divergence:.1f} "
                  f"um, residual {1e6 * budget.residual_m:.3f} um, tolerance "
                  f"{1e6 * budget.tolerance_m:.2f} um (uncertainty "
                  f"{1e6 * budget.uncertainty_m:.3f} um): "
                  f"{'closed' if budget.closed else 'open: ' + budget.largest_open_cause}; "
                  f"{wall:.1f} s")  # fmt: skip
            for step in budget.steps:
                predicted = ("" if step.predicted_shift_m is None
                             else f", predicted {1e6 * step.predicted_m:.3f} um")  # fmt: skip
                print(f"    {step.name:24s} {1e6 * step.modelled_m:12.3f} um{predicted}")


if __name__ == "__main__":
    main()
