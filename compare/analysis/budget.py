"""The error budget: the divergence between the reference and the MuJoCo twin, cause by cause.

For a scenario with ``budget = "check"`` or ``"report"``, the budget walks from the reference as
configured to MuJoCo's equations one modelling difference at a time. Each step re-simulates the
bond-graph reference with one more thing aligned to what MuJoCo computes (the ``soft`` law of
``ddxval.reference.robot`` and its effects), or moves the twin's side from its time step to
dt -> 0:

1. ``reference solver``: the reference at its tolerances -> the same law solved to ``BUDGET_RTOL``;
2. ``linear creep``: the configured contact law -> MuJoCo's friction as a linear damper B/R_f;
3. ``rolling radius``: the nominal r -> r - sink/2, the lever arm of MuJoCo's contact point;
4. ``side-slip``: no lateral motion -> lateral creep B/R_f and the rotating chassis frame;
5. ``contact inertia``: MuJoCo's friction rows also resist J qacc, J-dot v omitted (the
   outward creep -v omega / B of a turning wheel);
6. ``chassis load split`` (a free twin only): each wheel's rest load and MuJoCo's contact
   weight A on the free chassis on its casters (``mjcf.support``) -> the soft law's sink,
   rolling radius, creep and contact mass (the planar twin's m g / 2 and A before); the cone
   law models the planar chassis, so a free twin's budget has no cone steps;
   ``roll load transfer`` (a free twin only): turning, the outer wheel carries more, the
   inner less (``mjcf.support``), each wheel's rolling radius following its own load;
   ``centre of mass offset`` (a free twin whose centre of mass is off the axle: one caster):
   the reference's chassis with its centre of mass d ahead of the axle
   (``reference.robot.chassis``); ``sink lag`` (a free twin): each wheel's sink follows its
   moving load through the normal row's damping, tau_n = B / (R_n dN/ds); ``lever rate``
   (a free twin with contact inertia): the contact inertia resists rho dw/dt alone, as
   MuJoCo's J qacc (J-dot v omitted), not the graph's d(rho w)/dt; ``load-following creep``
   (a free twin): each wheel's creep B/R_f and contact mass 1/R_f at its current (lagged)
   sink, as MuJoCo's impedance d(s) makes them; ``roll heave`` (two casters): each wheel
   carries k_h dN^2 more, the load its curved sink takes back from the casters;
   ``pitch load transfer`` (one caster): each
   wheel's load also carries the pitch balance's (h (F1 + F2) + I_spin (dw1/dt + dw2/dt)) /
   (2 x_k); ``offset lateral force`` (one caster): the roll transfer from the wheels'
   lateral ground forces themselves, which carry m d theta_ddot with the centre of mass
   d ahead; ``settled start`` (a free
   twin): the reference moved to where the twin settled, pitched, before the run;
7. ``friction cone``: MuJoCo's elliptic-cone projection (``reference.cone``), height held;
8. ``normal dynamics``: the chassis' height, contact loss and the chatter's sliding mode;
9. ``MuJoCo solver stopping``: the twin as run (its solver stopping a step before its problem
   is solved: Newton at ``opt.tolerance``, any solver at its iteration caps, CG or PGS where
   they converge slowly) -> the twin with every step's problem solved exactly
   (``mjcf.simulator.exact_solver``, which it runs for its estimate), at the same timestep;
10. ``MuJoCo dt -> 0``: the exactly solved twin at its timestep -> its Richardson-extrapolated
   limit.

A step the reference already takes (a soft law with that effect) is left out. A twin setting
that no step models yet (``unexplained_settings``) is named by the budget, which cannot close
for a cause it leaves out: the scenario files refuse ``budget = "check"`` on such a scenario.
Every step records its shift of the gap (MuJoCo - reference final position) as modelled
(re-simulated) and as predicted beforehand: for the physics steps by ``predict``'s closed-form
solution, for the MuJoCo step by the one-term error of dt against dt/2 at the observed order
(``ddxval.mjcf.simulator.leading_error``), for the reference's solver step by the reference's
own convergence estimate (so a reference that is not the model the budget re-simulates shows up
there, as a prediction that fails). The shifts of a budget add up, as vectors, to the
divergence minus the residual; ``remaining`` is the gap after the step, also along and across
MuJoCo's final heading. The budget is closed when the final residual is within
max(``CLOSURE_FLOOR_M``, ``CLOSURE_FACTOR`` x the uncertainty of the comparison itself: MuJoCo's
extrapolation and the reference's solve).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Hashable, Iterator
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from ddxval.compare.analysis.matching import (
    twin_cm_offset_m,
    twin_pitch_arm_m,
    twin_roll_heave_1_N,
    twin_roll_transfer,
    twin_settled_start_m,
    twin_sink_lag_s,
    twin_support,
    with_matched_soft_law,
)
from ddxval.compare.analysis.predict import ContactModel, contact_model, predicted_path
from ddxval.compare.analysis.robot_budget import (
    cone_law_applies,
    cone_unexplained,
    explained_wheel_shape,
    robot_unexplained,
)
from ddxval.explanation import CLOSURE_FACTOR, CLOSURE_FLOOR_M
from ddxval.mjcf.simulate import mujoco_options
from ddxval.mjcf.simulator import TARGET_UNCERTAINTY_M
from ddxval.reference.options import CONE_EFFECTS, SOFT_EFFECTS, ReferenceOptions, SoftEffect
from ddxval.reference.simulator import NAME as REFERENCE
from ddxval.reference.simulator import reference_options, simulate_reference
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence
from ddxval.trajectory import Array, Trajectory

BUDGET_RTOL = 1e-10
"""Tolerances of the budget's reference solves: their own error stays near a nanometre."""
BUDGET_ATOL = 1e-12
PREDICTION_TOLERANCE = 0.05
"""A step's prediction must be within this fraction of its modelled shift ..."""
PREDICTION_FLOOR_M = 1e-4
"""... where the modelled shift exceeds this (smaller steps are reported, not checked)."""

STEP_CAUSES: dict[str, str] = {
    "reference solver": "the reference's own solver error, at its tolerances",
    "linear creep": "MuJoCo's friction is a linear damper B/R_f on the contact point's sliding",
    "rolling radius": "MuJoCo's contact point sits half-way into the sink: the wheel rolls on "
    "r - sink/2",
    "side-slip": "the chassis creeps sideways against lateral friction B/R_f in its turning frame",
    "contact inertia": "MuJoCo's friction rows resist J qacc, which (without J-dot v) carries "
    "the turn's centripetal v omega: the wheels creep outwards",
    "chassis load split": "the free chassis rests on its casters too: each wheel carries its "
    "share of m g (the contacts' 1/A) and MuJoCo's contact weight A of the free body, which set "
    "its sink, rolling radius, creep and contact mass",
    "roll load transfer": "turning, the free chassis' centripetal force at the floor and the "
    "wheels' gyroscopic torque shift load to the outer wheel, whose rolling radius shrinks as "
    "the inner wheel's grows",
    "centre of mass offset": "the free chassis on one caster has its centre of mass ahead of "
    "the axle: it swings outwards in the turn, and the robot's position is the centre of mass'",
    "sink lag": "MuJoCo's normal rows damp the sink's rate: each wheel's sink, and its rolling "
    "radius, follows its moving load through a lag tau_n = B / (R_n dN/ds)",
    "lever rate": "MuJoCo's J qacc has no J-dot v: its contact inertia resists rho dw/dt, not "
    "the lever's rate of change d(rho w)/dt that the graph's slip derivative carries",
    "load-following creep": "MuJoCo's regularisers R = (1 - d)/d A take the impedance d at "
    "each contact's current sink: a wheel's creep B/R_f and contact mass 1/R_f follow its "
    "(lagged) load, larger on the loaded wheel",
    "roll heave": "on two casters the chassis stands on four contacts: turning, the wheels' "
    "curved sinks lift it, and the casters hand load back to the wheels, whose levers shrink",
    "pitch load transfer": "on one caster the chassis pitches against it: accelerating along "
    "its heading, the inertial force at the centre of mass and the wheels' spin moment move "
    "load between the caster and the wheels, whose levers follow",
    "offset lateral force": "with the centre of mass ahead of the axle, the lateral "
    "ground force that rolls the chassis is m times the centre of mass' lateral acceleration, "
    "d theta_ddot more than the axle's: the roll transfer takes the wheels' lateral forces "
    "themselves",
    "friction cone": "MuJoCo's elliptic cone: a sliding wheel's friction is capped at mu f_n, "
    "and the cone's projection raises f_n with the sliding",
    "normal dynamics": "the chassis moves vertically: sliding wheels lift it to the floor's "
    "surface and MuJoCo chatters on and off the floor, transmitting only its share of friction",
    "settled start": "the free twin settles pitched on its casters before the run: its wheels "
    "turned with the chassis and rolled it forward, (r - s/2) phi",
    "MuJoCo solver stopping": "MuJoCo's solver stops a step before its constraint problem is "
    "solved: Newton once its cost improves by less than opt.tolerance, any solver at its "
    "iteration caps, CG and PGS where they converge slowly",
    "MuJoCo dt -> 0": "MuJoCo's first-order time stepping at its timestep",
}
"""What each step aligns, one line each, in budget order."""

UNPREDICTED: dict[str, str] = {
    "friction cone": "a sliding wheel's force moves between the cone's zones along the run, and "
    "the predictor's linear solution holds only inside the cone (the steady skid's closed forms "
    "(ddxval.soft_contact.straight_skid) are held to MuJoCo by the tests instead)",
    "normal dynamics": "contact is lost and regained along the run (flights and a sliding mode "
    "on the floor), events no closed-form solution of the planar equations has",
    "MuJoCo solver stopping": "where MuJoCo's solver stops depends on the path of its "
    "iterations, not on a law of the robot",
}
"""Why a step has no closed-form prediction (steps not named here have one) ..."""
NOT_CONVERGED = (
    "the predictor's iteration on the configured law's saturating part did not converge: "
    "friction saturates along the run (a skid), where only the cone steps below explain it"
)
"""... and why another step has none: its closed-form solution did not converge."""


@dataclass(frozen=True)
class BudgetStep:
    """One alignment step of a budget (vectors are final (x, y) positions, m).

    Attributes:
        name: a key of ``STEP_CAUSES``.
        predicted_shift_m: the change of the gap predicted before re-simulating, or None.
        modelled_shift_m: the re-simulated change of the gap.
        remaining_m: the gap MuJoCo - reference after this step.
        remaining_along_m, remaining_cross_m: ``remaining_m`` along and across (to the left
            of) MuJoCo's final heading.
        heading_gap_rad: MuJoCo's final heading minus the reference's, wrapped, after it.
    """

    name: str
    predicted_shift_m: tuple[float, float] | None
    modelled_shift_m: tuple[float, float]
    remaining_m: tuple[float, float]
    remaining_along_m: float
    remaining_cross_m: float
    heading_gap_rad: float

    @property
    def cause(self) -> str:
        return STEP_CAUSES[self.name]

    @property
    def unpredicted_because(self) -> str | None:
        """Why this step has no closed-form prediction, or None if it has one."""
        if self.predicted_shift_m is not None:
            return None
        return UNPREDICTED.get(self.name, NOT_CONVERGED)

    @property
    def modelled_m(self) -> float:
        return float(np.hypot(*self.modelled_shift_m))

    @property
    def predicted_m(self) -> float:
        if self.predicted_shift_m is None:
            return math.nan
        return float(np.hypot(*self.predicted_shift_m))

    @property
    def remaining_norm_m(self) -> float:
        return float(np.hypot(*self.remaining_m))

    @property
    def prediction_error(self) -> float:
        """|predicted - modelled| / |modelled| (NaN without a prediction or a shift)."""
        if self.predicted_shift_m is None or self.modelled_m == 0.0:
            return math.nan
        miss = np.subtract(self.predicted_shift_m, self.modelled_shift_m)
        return float(np.hypot(*miss) / self.modelled_m)

    @property
    def prediction_checked(self) -> bool:
        """Whether this step is large enough for its prediction to be held to the tolerance."""
        return self.predicted_shift_m is not None and self.modelled_m > PREDICTION_FLOOR_M

    @property
    def prediction_holds(self) -> bool:
        return not self.prediction_checked or self.prediction_error <= PREDICTION_TOLERANCE

    @property
    def unverified_m(self) -> float:
        """How much of this step's shift nothing checks, m: all of it without a prediction, the
        miss where the prediction is off by more than ``PREDICTION_TOLERANCE``, else 0."""
        if self.predicted_shift_m is None:
            return self.modelled_m
        miss = float(np.hypot(*np.subtract(self.predicted_shift_m, self.modelled_shift_m)))
        return miss if miss > PREDICTION_TOLERANCE * self.modelled_m else 0.0


@dataclass(frozen=True)
class Budget:
    """A scenario's divergence explained step by step.

    Attributes:
        scenario: its name.
        role: ``check`` (must close) or ``report`` (shown for how far it gets).
        divergence_m: the gap MuJoCo - reference at the start, final position, (x, y).
        steps: in budget order.
        residual_max_m: the largest residual distance over the whole run, m.
        uncertainty_m: the comparison's own uncertainty (extrapolation and reference solve).
        aligned: the fully aligned reference's trajectory.
        unexplained: the twin's settings that no step models (``unexplained_settings``).
    """

    scenario: str
    role: str
    divergence_m: tuple[float, float]
    steps: tuple[BudgetStep, ...]
    residual_max_m: float
    uncertainty_m: float
    aligned: Trajectory
    unexplained: tuple[str, ...] = ()

    @property
    def residual_m(self) -> float:
        """The final-position gap left after every step."""
        return (
            self.steps[-1].remaining_norm_m if self.steps else float(np.hypot(*self.divergence_m))
        )

    @property
    def tolerance_m(self) -> float:
        """The residual a closed budget may leave: max(floor, factor x uncertainty)."""
        return max(CLOSURE_FLOOR_M, CLOSURE_FACTOR * self.uncertainty_m)

    @property
    def closed(self) -> bool:
        return self.residual_m <= self.tolerance_m

    @property
    def largest_open_cause(self) -> str:
        """Why an open budget is open, in one line ("" when closed): its largest remaining cause.

        The residual is, by definition, what no step explains; what it most likely comes from
        is, in this order: a twin setting that no step models; a comparison too uncertain to
        resolve it (the uncertainty above the
        ``TARGET_UNCERTAINTY_M`` the twin's estimate refines towards); else the step with the
        most unverified shift (``BudgetStep.unverified_m``) if that could be at least
        ``CAUSE_SHARE`` of the residual; else a cause that no step models.
        """
        if self.closed:
            return ""
        if self.unexplained:
            return "a setting no step models: " + ", ".join(self.unexplained)
        if self.uncertainty_m > TARGET_UNCERTAINTY_M:
            return (f"numerical uncertainty: {self.uncertainty_m:.3g} m, above the "
                    f"{TARGET_UNCERTAINTY_M:.3g} m the estimate refines towards")  # fmt: skip
        step = max(self.steps, key=lambda s: s.unverified_m, default=None)
        if step is None or step.unverified_m < CAUSE_SHARE * self.residual_m:
            return "a cause no step models: every step's shift is predicted, and holds"
        why = ("its prediction misses by that much" if step.predicted_shift_m is not None
               else "no closed-form prediction checks it")  # fmt: skip
        return f"{step.name}: {step.unverified_m:.3g} m of its shift unverified ({why})"


def unexplained_settings(scenario: Scenario) -> tuple[str, ...]:
    """The twin's settings of ``scenario`` that no budget step models yet, each as
    ``mujoco.<option> = <value>``: the budget leaves their effect in its residual."""
    options = mujoco_options(scenario)
    unmodelled = {
        "cone": options.cone != "elliptic",
        "wheel_geometry": options.wheel_geometry != "sphere" and not explained_wheel_shape(
            scenario),
        "condim": options.condim != 3,
        "noslip_iterations": options.noslip_iterations != 0,
    }
    return tuple(f"mujoco.{name} = {getattr(options, name)!r}"
                 for name, unmodelled_here in unmodelled.items()
                 if unmodelled_here) + robot_unexplained(scenario)  # fmt: skip


CAUSE_SHARE = 0.5
"""A step is named an open budget's cause only if its unverified shift is at least this share
of the residual: a smaller one cannot account for most of it."""


def _key(scenario: Scenario, options: ReferenceOptions | None) -> Hashable:
    return (scenario.parameters, scenario.left_voltage, scenario.right_voltage,
            scenario.duration_s, scenario.sample_period_s, options)  # fmt: skip


_RUNS: dict[Hashable, Trajectory] = {}
MAX_CACHED_RUNS = 256


def _reference_run(scenario: Scenario) -> Trajectory:
    """The reference on ``scenario``, computed once per distinct physics and options (the
    stages of budgets that differ only in the reference's configured law coincide)."""
    key = _key(scenario, reference_options(scenario))
    if key not in _RUNS:
        if len(_RUNS) >= MAX_CACHED_RUNS:
            _RUNS.clear()
        _RUNS[key] = simulate_reference(scenario)
    return replace(_RUNS[key], scenario=scenario.name)


EFFECT_STEPS: dict[str, str] = {
    "rolling_radius": "rolling radius",
    "side_slip": "side-slip",
    "contact_inertia": "contact inertia",
    "friction_cone": "friction cone",
    "normal_dynamics": "normal dynamics",
}
"""The budget step that adds each effect of the reference's soft law."""


def budget_stages(scenario: Scenario) -> list[tuple[str, Scenario]]:
    """(step name, scenario of the reference after that step), in budget order."""
    options = reference_options(scenario)
    tight = scenario.with_options(REFERENCE, replace(options, rtol=BUDGET_RTOL, atol=BUDGET_ATOL))
    stages: list[tuple[str, Scenario]] = [("reference solver", tight)]
    effects: tuple[SoftEffect, ...] = ()
    if options.contact_law == "soft":
        effects = options.soft_effects
    else:
        stages.append(("linear creep", with_matched_soft_law(tight, ())))
    support = twin_support(scenario)
    for effect in SOFT_EFFECTS:
        if (support is not None or not cone_law_applies(options)) and effect in CONE_EFFECTS:
            break  # the cone law models the planar chassis
        if effect not in effects:
            effects = tuple(e for e in SOFT_EFFECTS if e in effects or e == effect)
            stages.append((EFFECT_STEPS[effect], with_matched_soft_law(tight, effects)))
    cone = any(e in CONE_EFFECTS for e in effects)
    if support is not None and options.wheel_support is None and not cone:
        stages += _free_stages(scenario, tight, effects)
    return stages


def _free_stages(scenario: Scenario, tight: Scenario,
                 effects: tuple[SoftEffect, ...]) -> list[tuple[str, Scenario]]:  # fmt: skip
    """The free twin's steps (``budget_stages``): its load split, then with the rolling radius
    its roll load transfer, centre of mass offset, sink lag, (with contact inertia) the
    lever rate and the load-following creep, on two casters the roll heave, on one caster
    the pitch load transfer and
    the offset centre of mass' lateral force, each on the stage before it."""
    support = twin_support(scenario)
    stages = [("chassis load split", with_matched_soft_law(tight, effects, support=support))]
    if "rolling_radius" not in effects:
        return stages
    match = partial(with_matched_soft_law, tight, effects, support=support,
                    roll=twin_roll_transfer(scenario))  # fmt: skip
    stages.append(("roll load transfer", match()))
    offset = twin_cm_offset_m(scenario)
    if offset != reference_options(scenario).cm_ahead_of_axle_m:
        match = partial(match, cm_offset_m=offset)
        stages.append(("centre of mass offset", match()))
    match = partial(match, sink_lag_s=twin_sink_lag_s(scenario))
    stages.append(("sink lag", match()))
    if "contact_inertia" in effects:
        match = partial(match, lever_rate=False)
        stages.append(("lever rate", match()))
    match = partial(match, load_following_creep=True)
    stages.append(("load-following creep", match()))
    heave = twin_roll_heave_1_N(scenario)
    if heave != 0.0:
        match = partial(match, roll_heave_1_N=heave)
        stages.append(("roll heave", match()))
    arm = twin_pitch_arm_m(scenario)
    if arm > 0.0:
        match = partial(match, pitch_arm_m=arm)
        stages.append(("pitch load transfer", match()))
    if offset != 0.0:
        stages.append(("offset lateral force", match(roll_lateral_force=True)))
    return stages


def _model_of(scenario: Scenario) -> ContactModel:
    return contact_model(scenario.parameters, reference_options(scenario))


_PREDICTIONS: dict[Hashable, Array] = {}


def _predicted_final_position(scenario: Scenario, model: ContactModel) -> Array:
    """``predicted_path``'s final position, computed once per distinct physics and model."""
    key = (_key(scenario, None), model)  # type: ignore[arg-type]
    if key not in _PREDICTIONS:
        if len(_PREDICTIONS) >= MAX_CACHED_RUNS:
            _PREDICTIONS.clear()
        path = predicted_path(scenario, model)
        _PREDICTIONS[key] = path.final_position_m if path.converged else np.full(2, np.nan)
    return _PREDICTIONS[key]


def clear_caches() -> None:
    """Forget the budget's cached reference runs and predictions (a benchmark's every round
    pays for them)."""
    _RUNS.clear()
    _PREDICTIONS.clear()


def _wrapped(angle: float) -> float:
    return float((angle + np.pi) % (2.0 * np.pi) - np.pi)


def prepare_budget(scenario: Scenario) -> None:
    """Compute ahead, into this module's caches, the reference runs and predictions that
    :func:`compute_budget` of ``scenario`` will ask for: all its work but what needs the
    suite's own runs, so that it can be done while a simulator is still running.

    Speed only: it takes the same steps as ``compute_budget`` (which computes whatever is not
    cached), and a step that fails here is left for ``compute_budget`` to fail on, if the
    budget is still wanted (it is not when a simulator failed on the scenario).
    """
    with contextlib.suppress(Exception):  # compute_budget meets (and raises) it again
        model = _model_of(scenario)
        _predicted_final_position(scenario, model)
        for name, stage, run in _stage_runs(scenario):
            stage_model = _model_of(stage)
            if run is not None and name != "reference solver" and stage_model != model:
                _predicted_final_position(stage, stage_model)
                model = stage_model


def _stage_runs(scenario: Scenario) -> Iterator[tuple[str, Scenario, Trajectory | None]]:
    """Each budget stage (``budget_stages``) with the reference's run on it, or None for a cone
    step that the run before it never needs (``CONE_MARGIN``): the stages run as they are met."""
    mu = scenario.parameters.friction_coefficient
    previous: Trajectory | None = None
    for name, stage in budget_stages(scenario):
        if name in CONE_STEPS and previous is not None:
            if friction_share_of_cone(previous, mu) <= CONE_MARGIN:
                yield name, stage, None
                continue
        previous = _reference_run(stage)
        yield name, stage, previous


def _step(name: str, predicted: Array | None, modelled: Array, gap: Array,
          gap_heading: float, heading: float) -> BudgetStep:  # fmt: skip
    """A step's record, its gap left also split along and across the final ``heading``."""
    along = np.array([np.cos(heading), np.sin(heading)])
    across = np.array([-np.sin(heading), np.cos(heading)])
    return BudgetStep(
        name=name,
        predicted_shift_m=None if predicted is None else (float(predicted[0]), float(predicted[1])),
        modelled_shift_m=(float(modelled[0]), float(modelled[1])),
        remaining_m=(float(gap[0]), float(gap[1])),
        remaining_along_m=float(gap @ along),
        remaining_cross_m=float(gap @ across),
        heading_gap_rad=_wrapped(gap_heading),
    )


CONE_MARGIN = 0.9
"""A stage whose every wheel's friction stays below this share of mu N at every sample never
reaches MuJoCo's cone, where the cone law is the linear law of the stage before it (the cone
tests hold the two equal to round-off): its cone steps are then zero by that identity, recorded
as predicted and modelled 0, and not re-simulated. The margin covers the samples' spacing."""
CONE_STEPS = ("friction cone", "normal dynamics")


def friction_share_of_cone(trajectory: Trajectory, mu: float) -> float:
    """The largest |friction| / (mu N) of any wheel at any sample (forward and lateral force;
    inf where a wheel carries no load), or NaN if the trajectory has no lateral forces."""
    if "lateral1_N" not in trajectory.extras:
        return math.nan
    shares = []
    for side, normal in (("1", trajectory.N1), ("2", trajectory.N2)):
        friction = np.hypot(getattr(trajectory, f"F{side}"), trajectory.extras[f"lateral{side}_N"])
        with np.errstate(divide="ignore", invalid="ignore"):
            shares.append(np.max(np.where(normal > 0, friction / (mu * normal), np.inf)))
    return float(max(shares))


def _reference_steps(
    scenario: Scenario,
    reference: Trajectory,
    reference_convergence: Convergence,
    mujoco: Trajectory,
    heading: float,
) -> tuple[list[BudgetStep], Trajectory]:
    """The steps that re-simulate the reference, and the reference after the last of them."""
    steps: list[BudgetStep] = []
    aligned = reference
    model = _model_of(scenario)
    prediction = _predicted_final_position(scenario, model)
    for name, stage, trajectory in _stage_runs(scenario):
        if trajectory is None:  # a cone step inside the cone: the same law, nothing moves
            steps.append(_step(name, np.zeros(2), np.zeros(2), mujoco.final_position_m
                               - aligned.final_position_m, mujoco.theta[-1] - aligned.theta[-1],
                               heading))  # fmt: skip
            continue
        stage_model = _model_of(stage)
        if name == "reference solver":  # the reference's own estimate of its solver error
            converged = reference_convergence.converged.final_position_m
            predicted = converged - reference.final_position_m
        elif name in UNPREDICTED:
            predicted = None
        elif stage_model != model:
            later = _predicted_final_position(stage, stage_model)
            predicted, prediction, model = later - prediction, later, stage_model
            predicted = predicted if np.all(np.isfinite(predicted)) else None
        else:
            predicted = np.zeros(2)
        modelled = trajectory.final_position_m - aligned.final_position_m
        aligned = trajectory
        gap = mujoco.final_position_m - aligned.final_position_m
        steps.append(_step(name, predicted, modelled, gap, mujoco.theta[-1] - aligned.theta[-1],
                           heading))  # fmt: skip
    return steps, aligned


def _settled_start(
    scenario: Scenario, aligned: Trajectory, target: Trajectory, mujoco: Trajectory,
    heading: float,
) -> tuple[BudgetStep, Trajectory]:
    """The free twin's start where it settled: the aligned reference moved by the twin's own
    start offset (the dynamics do not depend on where the robot stands), predicted as
    ``twin_settled_start_m`` along the initial heading."""
    shift = np.array([target.x[0] - aligned.x[0], target.y[0] - aligned.y[0]])
    ahead = twin_settled_start_m(scenario)
    predicted = ahead * np.array([np.cos(aligned.theta[0]), np.sin(aligned.theta[0])])
    moved = replace(aligned, x=aligned.x + shift[0], y=aligned.y + shift[1])
    gap = mujoco.final_position_m - moved.final_position_m
    step = _step("settled start", predicted, shift, gap, mujoco.theta[-1] - moved.theta[-1],
                 heading)  # fmt: skip
    return step, moved


def compute_budget(
    scenario: Scenario,
    reference: Trajectory,
    reference_convergence: Convergence,
    mujoco: Trajectory,
    mujoco_convergence: Convergence,
) -> Budget:
    """The budget of ``scenario`` (module docstring), from the suite's runs of both simulators.

    Args:
        scenario: the scenario as configured (its reference options, its MuJoCo options).
        reference: the reference's trajectory at its tolerances.
        reference_convergence: its converged estimate (its uncertainty enters the closure).
        mujoco: the twin's trajectory at its timestep.
        mujoco_convergence: the twin's Richardson estimate (``ddxval.mjcf.simulator``).
    """
    target = mujoco_convergence.converged
    heading = float(target.theta[-1])
    start_gap = mujoco.final_position_m - reference.final_position_m
    steps, aligned = _reference_steps(scenario, reference, reference_convergence, mujoco, heading)
    if twin_support(scenario) is not None:
        start, aligned = _settled_start(scenario, aligned, target, mujoco, heading)
        steps.append(start)
    info = mujoco_convergence.info
    solved = mujoco.final_position_m
    solved_theta = float(mujoco.theta[-1])
    if "solver_shift_x_m" in info:  # the twin as run -> every step solved exactly
        shift = np.array([info["solver_shift_x_m"], info["solver_shift_y_m"]], dtype=float)
        solved = solved - shift
        solved_theta -= float(info["solver_shift_theta_rad"])
        gap = solved - aligned.final_position_m
        steps.append(_step("MuJoCo solver stopping", None, shift, gap,
                           solved_theta - aligned.theta[-1], heading))  # fmt: skip
    leading = (info.get("leading_error_x_m"), info.get("leading_error_y_m"))
    predicted_dt = None if None in leading else np.array(leading, dtype=float)
    modelled_dt = solved - target.final_position_m
    gap = target.final_position_m - aligned.final_position_m
    steps.append(_step("MuJoCo dt -> 0", predicted_dt, modelled_dt, gap,
                       target.theta[-1] - aligned.theta[-1], heading))  # fmt: skip
    residual_path = np.hypot(target.x - aligned.x, target.y - aligned.y)
    uncertainty = math.hypot(mujoco_convergence.uncertainty_m, reference_convergence.uncertainty_m)
    return Budget(
        scenario=scenario.name,
        role=scenario.budget or "report",
        divergence_m=(float(start_gap[0]), float(start_gap[1])),
        steps=tuple(steps),
        residual_max_m=float(np.max(residual_path)),
        uncertainty_m=uncertainty,
        aligned=replace(aligned, simulator="reference_aligned"),
        unexplained=unexplained_settings(scenario) + _cone_left_out(scenario, aligned),
    )


def _cone_left_out(scenario: Scenario, aligned: Trajectory) -> tuple[str, ...]:
    """The friction cone, where the budget left its steps out on a robot whose run needed them
    (``robot_budget.cone_unexplained``)."""
    options = reference_options(scenario)
    share = friction_share_of_cone(aligned, scenario.parameters.friction_coefficient)
    if not share > CONE_MARGIN:
        return ()
    reason = cone_unexplained(scenario, options, share)
    return (reason,) if reason else ()
