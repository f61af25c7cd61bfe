"""The MuJoCo twin as a simulator of the suite, and its numerical uncertainty.

MuJoCo's integrators step with a fixed dt and are first order here (the dcmotor current is
integrated by Euler whatever the integrator), so the trajectory at dt is
y(dt) = y0 + C dt + D dt^2 + O(dt^3). ``convergence`` runs every scenario again at dt/2 and
dt/4 (batched on rollout threads) and eliminates both terms, Richardson's extrapolation with
the orders 1 and 2 of that expansion:

    y0 ~ (8 y(dt/4) - 6 y(dt/2) + y(dt)) / 3.

The observed order p = log2(|y(dt) - y(dt/2)| / |y(dt/2) - y(dt/4)|), reported beside it, is
close to but not exactly 1 because of the D term (0.998 at the paper's 10/15 V case); a
one-term extrapolation with that order leaves the D term in. That one-term error of the run at
dt, (y(dt) - y(dt/2)) / (1 - 2^-p) (2 (y(dt) - y(dt/2)) at p = 1; order 1 where p is outside
``POWER_LAW_ORDERS``), is reported (``leading_error_x_m``, ``_y_m``) as an estimate of what
extrapolating does, independent of the two-term one: where a wheel chatters p drifts from 1,
and 2 (y(dt) - y(dt/2)) alone then misses by 5% on ``low_friction_step``. The estimate's own
uncertainty is taken as the size of its second-order correction, |y0 - (2 y(dt/4) - y(dt/2))|
at the final position: the neglected O(dt^3) remainder is smaller than that by a further
factor of order dt.

Two things keep that estimate honest where friction gives out:

- MuJoCo's solver stops a step before its problem is solved: the Newton solver once its cost
  improves by less than ``opt.tolerance`` (1e-8 by default), any solver at its iteration cap
  (``iterations``, and ``ls_iterations`` for the line search), and CG or PGS wherever they
  converge more slowly than Newton. Inside the friction cone one Newton iteration solves the
  step's problem exactly, but in a skid the early stop leaves an error of its own (0.37 um on
  ``low_friction_step`` at 1 ms), which is not a time-step error and does not extrapolate. So
  every level of the estimate runs the Newton solver at ``EXACT_TOLERANCE`` with at least
  MuJoCo's default caps (``exact_solver``: every step's problem solved to round-off; its
  problem is convex and, its constraints being soft, has one solution, whichever solver finds
  it), the twin's own run at dt included when it was run otherwise; the shift from the twin's
  solver settings to the exact solve at dt is reported (``solver_shift_x_m``, ``_y_m``), for the
  budget's "MuJoCo solver stopping" step.
- MuJoCo's noslip sweeps (``noslip_iterations`` > 0) stop at ``noslip_tolerance`` (1e-6 by
  default) or at their cap before the friction rows are hard: on a 10/15 V turn with a cap of 10
  they stop after 2 (the steady turn, its longitudinal forces small) to 10 sweeps a step, each
  shrinking the longitudinal rows' error by (b/a)^2 = 0.66
  (``ddxval.noslip.NoslipRows.sweep_contraction``), which leaves 0.32 mm of the final position
  at 10 s. So the exact levels also iterate the noslip to round-off (``exact_noslip``: sweeps to
  ``EXACT_NOSLIP_TOLERANCE``), and the shift from the twin as run to the same twin with only
  its noslip converged is reported (``noslip_shift_x_m``, ``_y_m``: one more run at dt where
  the main solver is not exact either), for the budget's "noslip stopping" step; the solver
  shift is then the rest, from that run to the exact solve.
- When a wheel chatters on and off the floor, the error is no longer a smooth series in dt
  (observed orders drift from 1, to 0.8-0.9 or 1.05), and the size of the second-order term
  no longer bounds the estimate's error: on a skid at -15/7.5 V, mu = 0.1, the three-level
  estimates from dt ... dt/4 and from dt/2 ... dt/8 differ by 6.4 um, 17 times that size. So
  where the twin's run at dt has any step off the floor, the estimate takes a fourth level
  (dt/8) and its uncertainty is the larger of that size and the ``drift`` between the
  estimates of the finest two triples (reported as ``estimate_drift_m``). While the
  uncertainty exceeds ``TARGET_UNCERTAINTY_M``, one more level at half the finest step is run
  and the estimate taken from the finest three, down to dt / ``MAX_REFINEMENT`` at most. The
  levels run and every successive observed order are reported in ``info``; a chattering
  scenario's estimate costs 15 runs at dt instead of 7.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.readout import SIMULATOR as NAME
from ddxval.mjcf.simulate import mujoco_options, simulate, simulate_batch
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence, Failure, Simulator, observed_order
from ddxval.trajectory import Trajectory, combine

REFINEMENTS = (2, 4)
"""The convergence runs use dt / 2 and dt / 4 at least ..."""
CHATTER_REFINEMENT = 8
"""... dt / 8 as well where the twin leaves the floor (module docstring) ..."""
MAX_REFINEMENT = 64
"""... and halve the finest step while the uncertainty is above target, down to dt / 64: a hard
skid (-15/7.5 V, mu = 0.1, 10 s) stops at dt / 32 with 197 um and reaches 32 um at dt / 64, its
levels then 127 runs' worth at dt (14 s on this machine, against 5 s to dt / 32)."""
TARGET_UNCERTAINTY_M = 1e-4
"""The extrapolation's uncertainty it refines towards (a budget's closure needs it below)."""
EXACT_TOLERANCE = 1e-15
"""MuJoCo's solver tolerance of every convergence level: each step's problem solved to round-off.

Newton stops once its cost improves by less than this relative amount, a few units of double
precision's 2.2e-16. At 0 it would stop only on no improvement at all, which round-off may
never give: on a skid (-15/7.5 V, mu = 0.1, 10 s) some steps then ran all 100 iterations
(mean 2.83 a step, against 1.56 and at most 3 at 1e-15), twice the time, for trajectories that
end 46 pm apart."""
EXACT_ITERATIONS = 100
"""The iteration cap of the exact solves (MuJoCo's default; Newton at ``EXACT_TOLERANCE`` needs at
most a few a step here) ..."""
EXACT_LS_ITERATIONS = 50
"""... and of their line search (MuJoCo's default)."""
EXACT_NOSLIP_TOLERANCE = 1e-20
"""The noslip's tolerance in the exact solves: its sweeps go on until one improves the rows' cost
by less than this. The cost being quadratic in the forces' error, that leaves them about 1e-9 of
themselves from converged; on a 10/15 V turn (10 s) the final position is 3e-11 m from 1000
sweeps a step at tolerance 0 and 1e-8 m from 1e-15, for 48 sweeps a step (median; in a skid at
mu = 0.1 at most 253). Much lower, the improvements' round-off keeps the sweeps going to their
cap (at 1e-30, 1000 sweeps on most steps of the turn)."""
EXACT_NOSLIP_ITERATIONS = 1000
"""The noslip's sweep cap in the exact solves, far above what ``EXACT_NOSLIP_TOLERANCE`` needs."""
RICHARDSON_WEIGHTS = (1.0 / 3.0, -2.0, 8.0 / 3.0)
"""Weights of y(h), y(h/2), y(h/4) that cancel the h and h^2 error terms (they sum to 1)."""


POWER_LAW_ORDERS = (0.5, 2.0)
"""Observed orders taken for a power law in dt by the one-term error estimate."""


def leading_error(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> np.ndarray:
    """The one-term error estimate of ``coarse``'s final position (module docstring), m."""
    order = observed_order(coarse, middle, fine)
    low, high = POWER_LAW_ORDERS
    factor = 1.0 / (1.0 - 2.0**-order) if low <= order <= high else 2.0
    return factor * (coarse.final_position_m - middle.final_position_m)


def exact_solver(options: MujocoOptions) -> MujocoOptions:
    """``options`` with every step's constraint problem solved to round-off: Newton at
    ``EXACT_TOLERANCE``, its caps at least MuJoCo's defaults, and a noslip the twin runs
    iterated to round-off too (``exact_noslip``; module docstring)."""
    return exact_noslip(dataclasses.replace(
        options,
        solver="newton",
        tolerance=EXACT_TOLERANCE,
        iterations=max(options.iterations, EXACT_ITERATIONS),
        ls_iterations=max(options.ls_iterations, EXACT_LS_ITERATIONS),
    ))  # fmt: skip


def exact_noslip(options: MujocoOptions) -> MujocoOptions:
    """``options`` with its noslip (if on) swept to round-off: ``EXACT_NOSLIP_TOLERANCE``, at
    least ``EXACT_NOSLIP_ITERATIONS`` sweeps; the main solver as it is."""
    if options.noslip_iterations == 0:
        return options
    return dataclasses.replace(
        options,
        noslip_iterations=max(options.noslip_iterations, EXACT_NOSLIP_ITERATIONS),
        noslip_tolerance=EXACT_NOSLIP_TOLERANCE,
    )


def solves_exactly(options: MujocoOptions) -> bool:
    """Whether a twin with ``options`` already solves every step to round-off: Newton at
    ``EXACT_TOLERANCE`` or below, with at least ``exact_solver``'s caps, and its noslip (if on)
    as ``exact_noslip`` runs it."""
    return (options.solver == "newton" and options.tolerance <= EXACT_TOLERANCE
            and options.iterations >= EXACT_ITERATIONS
            and options.ls_iterations >= EXACT_LS_ITERATIONS
            and exact_noslip(options) == options)  # fmt: skip


def refined(scenario: Scenario, factor: int) -> Scenario:
    """The scenario with MuJoCo's timestep divided by ``factor``, solved exactly
    (``exact_solver``)."""
    options = exact_solver(mujoco_options(scenario))
    finer = dataclasses.replace(options, timestep_s=options.timestep_s / factor)
    return scenario.with_options(NAME, finer)


def richardson(coarse: Trajectory, middle: Trajectory, fine: Trajectory) -> Convergence:
    """The h -> 0 estimate from runs at h, h/2, h/4 (module docstring)."""
    levels = (coarse, middle, fine)
    timesteps = [float(level.info["timestep_s"]) for level in levels]
    order = observed_order(*levels)
    leading = leading_error(coarse, middle, fine)
    info: dict[str, float | int | str] = {
        "timesteps_s": ", ".join(f"{dt:g}" for dt in timesteps),
        "observed_order": order,
        "leading_error_x_m": float(leading[0]),
        "leading_error_y_m": float(leading[1]),
    }
    converged = combine(levels, RICHARDSON_WEIGHTS, simulator=NAME, info={**coarse.info, **info})
    one_term = 2.0 * fine.final_position_m - middle.final_position_m
    return Convergence(
        method="Richardson extrapolation of dt, dt/2, dt/4 (error terms of order 1 and 2)",
        converged=converged,
        uncertainty_m=float(np.linalg.norm(converged.final_position_m - one_term)),
        info=info,
    )


def refined_estimate(levels: Sequence[Trajectory], twin: Trajectory,
                     converged_noslip: Trajectory | None = None) -> Convergence:  # fmt: skip
    """The estimate from the finest three of ``levels`` (runs at dt, dt/2, dt/4, ... solved
    exactly), with the whole refinement and the twin's solver shift in its info (and, given
    ``converged_noslip``, its noslip shift, the solver shift then counted from that run).

    Args:
        levels: the exact-solve runs at dt / 2^j, j = 0, 1, ..., at least three.
        twin: the twin's own run at dt, with its configured solver settings.
        converged_noslip: for a twin with noslip, the same twin at dt with its noslip alone
            swept to round-off (``exact_noslip``), or None without noslip.
    """
    estimate = richardson(*levels[-3:])
    uncertainty = estimate.uncertainty_m
    drift: dict[str, float] = {}
    if len(levels) > 3:  # the estimate's drift from the triple one level coarser
        coarser = richardson(*levels[-4:-1]).converged.final_position_m
        drift["estimate_drift_m"] = float(np.linalg.norm(estimate.converged.final_position_m
                                                         - coarser))  # fmt: skip
        uncertainty = max(uncertainty, drift["estimate_drift_m"])
    orders = [observed_order(*levels[j : j + 3]) for j in range(len(levels) - 2)]
    solved = twin if converged_noslip is None else converged_noslip
    shift = solved.final_position_m - levels[0].final_position_m
    noslip: dict[str, float] = {}
    if converged_noslip is not None:
        moved = twin.final_position_m - converged_noslip.final_position_m
        noslip = {"noslip_shift_x_m": float(moved[0]), "noslip_shift_y_m": float(moved[1]),
                  "noslip_shift_theta_rad": float(twin.theta[-1] - converged_noslip.theta[-1])}
    leading = leading_error(*levels[:3])
    info: dict[str, float | int | str] = {
        **estimate.info,
        "timesteps_s": ", ".join(f"{float(run.info['timestep_s']):g}" for run in levels),
        "observed_orders": ", ".join(f"{order:.3f}" for order in orders),
        "leading_error_x_m": float(leading[0]),
        "leading_error_y_m": float(leading[1]),
        "solver_shift_x_m": float(shift[0]),
        "solver_shift_y_m": float(shift[1]),
        "solver_shift_theta_rad": float(solved.theta[-1] - levels[0].theta[-1]),
        **noslip,
        **drift,
    }
    finest = 2 ** (len(levels) - 1)
    method = (
        f"Richardson extrapolation of the finest three of dt ... dt/{finest} (error terms of "
        "order 1 and 2), every step solved exactly"
    )
    if drift:
        method += ", uncertain by the drift from the coarser triple's estimate"
    return Convergence(method, estimate.converged, uncertainty, info)


class MujocoSimulator(Simulator):
    """The MuJoCo twin (``mjcf``): planar or free chassis, dcmotor wheels."""

    name = NAME
    label = "MuJoCo twin"
    options_type = MujocoOptions
    models_robots = True

    def simulate(self, scenario: Scenario) -> Trajectory:
        return simulate(scenario)

    def simulate_batch(self, scenarios: Sequence[Scenario]) -> list[Trajectory | Failure]:
        return simulate_batch(scenarios)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        exact = [_solved_exactly(s, t) for s, t in zip(scenarios, trajectories, strict=True)]
        finest = [CHATTER_REFINEMENT if _leaves_the_floor(t) else REFINEMENTS[-1]
                  for t in trajectories]  # fmt: skip
        noslip = [_noslip_run(s) for s in scenarios]
        # Every level in one batch, so that its threads share out all the work at once.
        first = [(i, 1) for i, run in enumerate(exact) if run is None]
        first += [(i, f) for i in range(len(scenarios)) for f in _factors(finest[i])]
        first += [(i, NOSLIP_RUN) for i, run in enumerate(noslip) if run is not None]
        planned = [noslip[i] if f == NOSLIP_RUN else refined(scenarios[i], f) for i, f in first]
        runs: dict[tuple[int, int], Trajectory | Failure] = dict(
            zip(first, simulate_batch(planned), strict=True)  # type: ignore[arg-type]
        )
        for i, run in enumerate(exact):
            if run is not None:
                runs[i, 1] = run
        converged = [_converged_noslip(runs, i, scenarios[i], trajectories[i])
                     for i in range(len(scenarios))]  # fmt: skip
        while True:
            estimates = [_estimate(runs, i, finest[i], trajectories[i], converged[i])
                         for i in range(len(exact))]  # fmt: skip
            wanted = [i for i, e in enumerate(estimates)
                      if _needs_refinement(e) and finest[i] < MAX_REFINEMENT]  # fmt: skip
            if not wanted:
                return estimates
            for i in wanted:
                finest[i] *= 2
            finer = simulate_batch([refined(scenarios[i], finest[i]) for i in wanted])
            runs.update(((i, finest[i]), run) for i, run in zip(wanted, finer, strict=True))


NOSLIP_RUN = 0
"""The key (in place of a refinement factor) of a scenario's run at dt with only its noslip
converged (``_noslip_run``)."""


def _noslip_run(scenario: Scenario) -> Scenario | None:
    """The twin at dt with its noslip alone swept to round-off (``exact_noslip``), where that
    is neither the twin itself (no noslip, or already converged) nor its exact solve (a main
    solver that already solves exactly); else None."""
    options = mujoco_options(scenario)
    converged = exact_noslip(options)
    if converged == options or solves_exactly(converged):
        return None
    return scenario.with_options(NAME, converged)


def _converged_noslip(
    runs: dict[tuple[int, int], Trajectory | Failure], index: int, scenario: Scenario,
    twin: Trajectory,
) -> Trajectory | Failure | None:
    """The twin at dt with its noslip converged (``refined_estimate``): its own run where
    its noslip already converges, the exact solve where its main solver is exact, else the run
    ``_noslip_run`` planned; None without noslip."""
    options = mujoco_options(scenario)
    if options.noslip_iterations == 0:
        return None
    if exact_noslip(options) == options:
        return twin
    return runs.get((index, NOSLIP_RUN), runs[index, 1])


def _factors(finest: int) -> list[int]:
    """The refinement factors 2, 4, ... up to ``finest``."""
    return [2**j for j in range(1, finest.bit_length())]


def _leaves_the_floor(trajectory: Trajectory) -> bool:
    """Whether any wheel of the twin's run spends any step off the floor."""
    return any(np.any(trajectory.extras.get(key, np.zeros(1)) > 0.0)
               for key in ("off_contact1", "off_contact2"))  # fmt: skip


def _solved_exactly(scenario: Scenario, trajectory: Trajectory) -> Trajectory | None:
    """The twin's own run, if it already solved every step exactly (else None: run it so)."""
    return trajectory if solves_exactly(mujoco_options(scenario)) else None


def _estimate(
    runs: dict[tuple[int, int], Trajectory | Failure], index: int, finest: int, twin: Trajectory,
    converged_noslip: Trajectory | Failure | None = None,
) -> Convergence | Failure:
    """Scenario ``index``'s estimate from its levels dt ... dt/``finest`` run so far (and its
    run with the noslip converged, ``_converged_noslip``)."""
    levels = []
    factor = 1
    while factor <= finest and (index, factor) in runs:
        levels.append(runs[index, factor])
        factor *= 2
    failed = [run for run in [*levels, converged_noslip] if isinstance(run, Failure)]
    if failed:
        return failed[0]
    return refined_estimate(levels, twin, converged_noslip)  # type: ignore[arg-type]


def _needs_refinement(estimate: Convergence | Failure) -> bool:
    return isinstance(estimate, Convergence) and estimate.uncertainty_m > TARGET_UNCERTAINTY_M


SIMULATOR = MujocoSimulator()
