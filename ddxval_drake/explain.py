"""The Drake twin's own error budget in the suite: the ``turning`` chain as an ``Explanation``.

For a scenario the chain models (the reference on its ``coulomb`` law, as the reference's run
says of itself in its ``info``: the plugin imports nothing of the reference; any voltage
profiles; a straight run is the turning equations with w_z = 0), the steps walk from the
suite's reference run to Drake's run at its time step (``ddxval.explanation``: each step
moves the gap G = Drake - reference, final (x, y)):

1. ``reference's equations``: the suite's reference run -> the chain's own solve of the same
   equations (its tanh law, tight tolerances): the reference's solver error, near zero;
2. ``creep``, ``rolling radius``, ``side-slip``: the chain's steps
   (``turning.turning_budget``), each an integration of the equations with one more of Drake's
   laws or constants, the last Drake's equations in continuous time;
3. ``SAP's stopping``: the replica of Drake's run (``sap``) with Drake's stopping test minus
   the replica with every step solved to round-off, both at Drake's dt: the straight run's
   freeze, the turning run's leftover;
4. ``Drake time step``: the replica solved to round-off at Drake's dt minus its dt -> 0 limit.
   Its time-step error alone, e(h) = y_exact(h) - y_chain, is first order,
   e(h) = e0 + C h + D h^2, so from the exact replicas at dt, dt/2, dt/4 (Drake's
   ``convergence`` runs them and keeps their final positions)
   e0 = (e(dt) - 6 e(dt/2) + 8 e(dt/4)) / 3, and the step removes e(dt) - e0.

The residual is then e0, the exact replica's dt -> 0 difference from the chain's continuous
equations, plus whatever separates Drake's run from its replica (round-off, 1e-13 m on the
built-in turns); its uncertainty is the size of e0's order-2 correction,
|e0 - (2 e(dt/4) - e(dt/2))|, beside the reference's.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ddxval.explanation import ExplainedStep, Explanation
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence
from ddxval.trajectory import Trajectory
from ddxval_drake.simulate import drake_options
from ddxval_drake.turning import turning_budget

CAUSES = {
    "reference's equations": "the chain's own solve of the reference's equations (coulomb law, "
    "tight tolerances) in place of the suite's run: the reference's solver error",
    "creep": "Drake's regularised friction: slope mu N / v_s at zero slip on each contact's "
    "whole sliding velocity, in place of the reference's mu N tanh(slip / v_ref)",
    "rolling radius": "Drake's contact point sits half-way into the point contact's sink: the "
    "wheel rolls on r - sink/2",
    "side-slip": "the chassis creeps sideways against Drake's lateral friction in the turn",
    "SAP's stopping": "SAP returns the first Newton iterate within its tolerance (1e-6 of the "
    "momentum): the replica of Drake's step with that test minus the replica solved to "
    "round-off, at Drake's dt",
    "Drake time step": "Drake's time stepping at its dt: the replica solved to round-off minus "
    "its limit extrapolated from dt, dt/2, dt/4",
}
"""What each step aligns, in order."""
EXACT_LEVELS = ("exact", "exact_dt2", "exact_dt4")
"""The estimate's final positions of the exact replicas at dt, dt/2, dt/4 (``simulator``)."""


def explains(reference_info: Mapping[str, object]) -> bool:
    """Whether the chain models a scenario whose reference run says ``reference_info`` of
    itself: the coulomb law, with its slip scale."""
    coulomb = reference_info.get("contact_law") == "coulomb"
    return coulomb and isinstance(reference_info.get("slip_scale_m_s"), float)


def _final(estimate: Convergence, label: str) -> np.ndarray:
    return np.array([estimate.info[f"final_x_{label}_m"], estimate.info[f"final_y_{label}_m"]],
                    dtype=float)  # fmt: skip


def explain(
    scenario: Scenario,
    run: Trajectory,
    estimate: Convergence,
    reference: Trajectory,
    reference_estimate: Convergence,
) -> Explanation | None:
    """Drake's divergence from the reference, step by step (module docstring); None where the
    chain does not model the scenario or the exact replicas are not in ``estimate``."""
    if not explains(reference.info) or "final_x_exact_dt4_m" not in estimate.info:
        return None
    p, options = scenario.parameters, drake_options(scenario)
    slip_scale = float(reference.info["slip_scale_m_s"])  # type: ignore[arg-type]
    voltages = (scenario.left_voltage, scenario.right_voltage)
    chain = turning_budget(p, options, voltages, scenario.duration_s, slip_scale)
    e1, e2, e4 = (_final(estimate, label) - chain.drake.position_m for label in EXACT_LEVELS)
    limit = (e1 - 6.0 * e2 + 8.0 * e4) / 3.0
    shifts = [
        chain.reference.position_m - reference.final_position_m,
        chain.creep_m,
        chain.rolling_radius_m,
        chain.side_slip_m,
        chain.sap_stopping_m,
        e1 - limit,
    ]
    steps = tuple(ExplainedStep(name, CAUSES[name], (float(shift[0]), float(shift[1])))
                  for name, shift in zip(CAUSES, shifts, strict=True))  # fmt: skip
    gap = run.final_position_m - reference.final_position_m
    extrapolation = float(np.linalg.norm(limit - (2.0 * e4 - e2)))
    return Explanation(
        simulator=run.simulator,
        method="the turning chain of ddxval_drake.turning, SAP's stopping from the replica of "
        "Drake's step (ddxval_drake.sap), then Drake's time-step error extrapolated from the "
        "replica solved to round-off at dt, dt/2, dt/4",
        divergence_m=(float(gap[0]), float(gap[1])),
        steps=steps,
        uncertainty_m=float(np.hypot(extrapolation, reference_estimate.uncertainty_m)),
    )
