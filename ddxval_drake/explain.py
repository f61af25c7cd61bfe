"""The Drake twin's own error budget in the suite: ``turning`` chain as an ``Explanation``.

For a scenario the chain models (constant voltages, the reference on its ``coulomb`` law, as
the reference's run says of itself in its ``info``: the plugin imports nothing of the reference;
a straight run is the turning equations with w_z = 0), the steps walk from the suite's reference
run to Drake's run at its time step (``ddxval.explanation``: each step moves the gap
G = Drake - reference, final (x, y)):

1. ``reference's equations``: the suite's reference run -> the chain's own solve of the same
   equations (its tanh law, tight tolerances): the reference's solver error, near zero;
2. ``creep``, ``rolling radius``, ``side-slip``, ``SAP tolerance``: the chain's steps
   (``turning.turning_budget``), each an integration of the equations with one more of Drake's
   laws or constants;
3. ``Drake time step``: what separates Drake's run from the chain's end is Drake's time
   stepping, e(h) = y_Drake(h) - y_chain(h) at its step h (the chain's SAP freeze taken at the
   same h, so that the step-dependent solver error is the chain's, not e's), first order in h:
   e(h) = e0 + C h + D h^2. From Drake's runs at dt, dt/2, dt/4 (its convergence runs, whose
   final positions ``simulator.richardson`` keeps) and the chain at the same steps,
   e0 = (8 e(dt/4) - 6 e(dt/2) + e(dt)) / 3 (Richardson with the orders 1 and 2, as the MuJoCo
   twin's), and the step removes e(dt) - e0. Drake's own fit of y(h) = y0 + C h + S / h does not
   serve here: on a straight run the freeze is not S / h from the start (it sets in at a time
   that moves with h), and the fit puts 4.6 mm into C dt where the runs show 0.35 mm.

The residual is then e0, Drake's dt -> 0 difference from the chain, and its uncertainty the size
of e0's second-order correction, |e0 - (2 e(dt/4) - e(dt/2))|, beside the reference's. On a
turning run e(h) includes SAP's leftover, which no step models and which grows as h shrinks
(``turning``'s docstring: it sets in near ``turning.leftover_onset_s``); ``left_out`` says so.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ddxval.explanation import ExplainedStep, Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence
from ddxval.trajectory import Trajectory
from ddxval.voltage import Constant
from ddxval_drake.simulate import drake_options
from ddxval_drake.turning import leftover_onset_s, turning_budget, turning_run

CAUSES = {
    "reference's equations": "the chain's own solve of the reference's equations (coulomb law, "
    "tight tolerances) in place of the suite's run: the reference's solver error",
    "creep": "Drake's regularised friction: slope mu N / v_s at zero slip on each contact's "
    "whole sliding velocity, in place of the reference's mu N tanh(slip / v_ref)",
    "rolling radius": "Drake's contact point sits half-way into the point contact's sink: the "
    "wheel rolls on r - sink/2",
    "side-slip": "the chassis creeps sideways against Drake's lateral friction in the turn",
    "SAP tolerance": "SAP returns the previous step's velocities once the step's momentum "
    "change is within its relative tolerance: a straight run freezes at that speed",
    "Drake time step": "Drake's time stepping at its dt: its run minus the chain's end, "
    "extrapolated to dt -> 0 from dt, dt/2, dt/4",
}
"""What each step aligns, in order."""


def explains(scenario: Scenario, reference_info: Mapping[str, object]) -> bool:
    """Whether the chain models ``scenario``: constant voltages, and a reference run (its
    ``info``) on the coulomb law with its slip scale."""
    constant = isinstance(scenario.left_voltage, Constant) and isinstance(
        scenario.right_voltage, Constant
    )
    coulomb = reference_info.get("contact_law") == "coulomb"
    return constant and coulomb and isinstance(reference_info.get("slip_scale_m_s"), float)


def explain(
    scenario: Scenario,
    run: Trajectory,
    estimate: Convergence,
    reference: Trajectory,
    reference_estimate: Convergence,
) -> Explanation | None:
    """Drake's divergence from the reference, step by step (module docstring); None where the
    chain does not model the scenario or Drake's finer runs are not in ``estimate``."""
    if not explains(scenario, reference.info) or "final_x_dt4_m" not in estimate.info:
        return None
    p, options = scenario.parameters, drake_options(scenario)
    slip_scale = float(reference.info["slip_scale_m_s"])  # type: ignore[arg-type]
    voltages = (scenario.left_voltage.voltage_V, scenario.right_voltage.voltage_V)  # type: ignore[attr-defined]
    chain = turning_budget(p, options, voltages, scenario.duration_s, slip_scale)
    errors = [run.final_position_m - chain.drake.position_m]  # e(h) at h = dt, dt/2, dt/4
    for factor in (2, 4):
        finer = chain.models[-1].with_time_step(options.time_step_s / factor)
        drake = np.array([estimate.info[f"final_x_dt{factor}_m"],
                          estimate.info[f"final_y_dt{factor}_m"]], dtype=float)  # fmt: skip
        errors.append(drake - turning_run(p, voltages, scenario.duration_s, finer).position_m)
    limit = (8.0 * errors[2] - 6.0 * errors[1] + errors[0]) / 3.0
    shifts = [
        chain.reference.position_m - reference.final_position_m,
        chain.creep_m,
        chain.rolling_radius_m,
        chain.side_slip_m,
        chain.sap_tolerance_m,
        errors[0] - limit,
    ]
    steps = tuple(ExplainedStep(name, CAUSES[name], (float(shift[0]), float(shift[1])))
                  for name, shift in zip(CAUSES, shifts, strict=True))  # fmt: skip
    gap = run.final_position_m - reference.final_position_m
    extrapolation = float(np.linalg.norm(limit - (2.0 * errors[2] - errors[1])))
    return Explanation(
        simulator=run.simulator,
        method="the turning chain of ddxval_drake.turning, then Drake's time-step error "
        "extrapolated from its runs at dt, dt/2, dt/4 beside the chain's",
        divergence_m=(float(gap[0]), float(gap[1])),
        steps=steps,
        uncertainty_m=float(np.hypot(extrapolation, reference_estimate.uncertainty_m)),
        left_out=_left_out(scenario, voltages),
    )


def _left_out(scenario: Scenario, voltages: tuple[float, float]) -> str:
    """What a turning run's steps leave out, one line ("" on a straight run)."""
    onset = leftover_onset_s(scenario.parameters, drake_options(scenario), voltages,
                             scenario.duration_s)  # fmt: skip
    if voltages[0] == voltages[1] or onset >= scenario.duration_s:
        return ""
    return (
        "SAP's turning leftover (its Newton iterates stop anywhere below its tolerance, an error "
        f"that grows as dt shrinks), predicted to set in at {onset:.3g} s of this "
        f"{scenario.duration_s:g} s run"
    )
