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
   (``reference.robot.chassis``; a user's robot pitched at rest: where the pitch carries it,
   with the yaw inertia about it there); ``sink lag`` (a free twin): each wheel's sink follows its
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
   twin): the reference moved to where the twin settled, pitched, before the run. A user's
   free robot takes these steps but the load split (its reference starts at its rest), each
   from its own geometry (``mjcf.robot_support``), and after them: ``ball rolling radius``
   (ball casters: the reference's rigid balls' rolling masses I_b / r_b^2, which it starts
   with, ``reference.casters``, on MuJoCo's rolling radius r_b - s_b / 2 and at their pitched
   centres), ``ball creep`` (the balls' contacts creeping as MuJoCo's soft rows without J-dot v
   let them), ``chassis attitude`` (a free robot: its pitch and roll on the contacts' sinks
   moving its inertial centre over the axle, ``reference.attitude``), ``ball load`` (on one
   ball caster: its rolling mass and its spin following its load's rolling radius,
   ``reference.casters.ball_load``), ``attitude rates`` (a free robot: what the pitch and roll
   rates do, ``reference.attitude_rates``: the inertial centre's own motion, the wheels'
   tilted spin, the joints turning at the wheel's rate less the pitch rate, the contact
   points sliding across as the chassis rolls);
   ``noslip`` (a planar twin with noslip): MuJoCo's noslip sweeps, converged, make the friction
   rows hard (``reference.noslip_rows``, ``ddxval.noslip``): no creep B/R_f and no contact mass
   1/R_f, each contact point's sliding a lag of rate B driven by the turn's J qacc terms; the
   cone law models soft rows, so such a budget has no cone steps, and explains the run only
   while its friction stays inside the cone (``noslip_outside_cone``);
7. ``friction cone``: MuJoCo's cone projection (``reference.cone``: its elliptic cone, or the
   pyramidal's four edges per wheel along the world-fixed contact frame), height held;
8. ``normal dynamics``: the chassis' height, contact loss and the chatter's sliding mode;
   ``contact points`` (a planar twin's cylinder or capsule wheels): each wheel on the two
   points MuJoCo's collision gives it (``mjcf.contact_points``), at its centre plane: they
   share its load, each sunk by its share, with its own creep and contact inertia rows (the
   wheel's rows together: twice a point's) and rolling radius r - s/2;
   ``wheel scrub``: the points at their offsets +-w/2 along the axle: a turning wheel's points
   slide forward and back by +-(w/2) omega against its centre line, and their friction resists
   the turn. Each runs on the linear law where every point stays inside the friction cone
   (``CONE_MARGIN``), where the cone law is that law, else on the cone law with its points. A
   user's robot on cylinder or capsule wheels takes the two steps last (a free one after its
   attitude, each point on the rolling chassis with its own load, lever and creep:
   ``reference.robot``), its run's friction inside the cone or on the cone law, else the
   cone named (``_cone_left_out``);
   ``torsional friction`` (a planar twin of condim 4 or 6 on sphere wheels, elliptic cone): each
   wheel's torsional row (``ddxval.rotational_friction``), a damper on the yaw rate sharing the
   elliptic cone with the wheel's sliding friction; ``rolling friction`` (condim 6): each
   wheel's rolling row, a damper on its spin in the same cone. Each is the cone law with the
   row, or, where the run before it and its linear law (the row a damper, ``reference.robot``)
   both stay inside the cone (``CONE_MARGIN``), that linear law, which the cone law equals
   there and ``predict`` solves;
9. ``noslip stopping`` (a twin with noslip): the twin as run (its noslip sweeps stopping at
   ``noslip_tolerance`` or ``noslip_iterations``) -> the same twin with its noslip swept to
   round-off (``mjcf.simulator.exact_noslip``), at the same timestep;
   ``MuJoCo solver stopping``: the twin as run (with its noslip converged, if any: its solver
   stopping a step before its problem is solved: Newton at ``opt.tolerance``, any solver at
   its iteration caps, CG or PGS where they converge slowly) -> the twin with every step's
   problem solved exactly (``mjcf.simulator.exact_solver``, which it runs for its estimate), at
   the same timestep;
10. ``MuJoCo dt -> 0``: the exactly solved twin at its timestep -> its Richardson-extrapolated
   limit.

The soft law's coefficients are those of the twin's cone (``ddxval.soft_contact``): on the
pyramidal cone the linear steps take the pyramid's sink, rolling radius, creep and contact mass
(every edge active), and a stage's cone steps are skipped only while every wheel's friction
stays inside that zone (``CONE_MARGIN``). A step the reference already takes (a soft law with
that effect) is left out. A twin setting
that no step models yet (``unexplained_settings``) is named by the budget, which cannot close
for a cause it leaves out: the scenario files refuse ``budget = "check"`` on such a scenario.
Every step records its shift of the gap (MuJoCo - reference final position) as modelled
(re-simulated) and as predicted beforehand: for the physics steps by ``predict``'s closed-form
solution, for the MuJoCo step by the one-term error of dt against dt/2 at the observed order
(``ddxval.mjcf.simulator.leading_error``, where the error is a power law in dt:
``power_law_in_dt``), for the reference's solver step by the reference's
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
from collections.abc import Callable, Hashable, Iterator, Sequence
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from ddxval.compare.analysis.matching import (
    free_robot,
    twin_attitude,
    twin_ball_casters,
    twin_ball_rolling_radius_m,
    twin_cm_offset_m,
    twin_contact_offsets_m,
    twin_noslip,
    twin_pitch_arm_m,
    twin_pitch_compliance_rad_per_N_m,
    twin_roll_heave_1_N,
    twin_roll_transfer,
    twin_rotational_friction_m,
    twin_settled_start_m,
    twin_sink_lag_s,
    twin_support,
    twin_yaw_inertia_kg_m2,
    with_matched_soft_law,
)
from ddxval.compare.analysis.predict import (
    ContactModel,
    contact_model,
    drive_law,
    predicted_path,
)
from ddxval.compare.analysis.robot_budget import (
    cone_law_misses,
    cone_unexplained,
    robot_unexplained,
)
from ddxval.explanation import CLOSURE_FACTOR, CLOSURE_FLOOR_M
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import mujoco_options
from ddxval.mjcf.simulator import POWER_LAW_ORDERS, TARGET_UNCERTAINTY_M
from ddxval.reference.options import CONE_EFFECTS, SOFT_EFFECTS, ReferenceOptions, SoftEffect
from ddxval.reference.robot import uses_cone_law
from ddxval.reference.simulator import NAME as REFERENCE
from ddxval.reference.simulator import reference_options, simulate_reference
from ddxval.scenario import Scenario
from ddxval.simulator import Convergence
from ddxval.soft_contact import Cone, frame_forces, pyramid_active_limit_N
from ddxval.trajectory import Array, Trajectory

BUDGET_RTOL = 1e-10
"""Tolerances of the budget's reference solves: their own error stays near a nanometre."""
BUDGET_ATOL = 1e-12
BUDGET_JACOBIAN = "estimated"
"""The Jacobian of the budget's reference solves (``ReferenceOptions.jacobian``): the solver's
own finite differences. A free robot's stage graphs (its loads, attitude and casters) are
large and each solved once, and differentiating and compiling their equations cost more than
their solves (half of such a budget, ``benchmarks/bench_robot.py``); the planar robot's small
graphs, shared by many scenarios, cost the same either way (the built-in suite's 37 budgets:
10.9 s on finite differences, 10.3 s on the analytic Jacobian, medians of 4 within the
machine's noise). A step is a difference of runs far above either one's share of the solver's
error."""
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
    "the axle: it swings outwards in the turn, and the robot's position is the centre of mass'; "
    "a user's robot pitched at rest carries it, and its yaw inertia about it, where the pitch "
    "turns them",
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
    "noslip": "MuJoCo's noslip sweeps make the friction rows hard: no creep B/R_f and no "
    "contact mass 1/R_f, each contact point's sliding a lag of rate B, the turn's centripetal "
    "v omega (J-dot v omitted) still creeping the wheels outwards at v omega / B",
    "friction cone": "MuJoCo's friction cone: a sliding wheel's friction is capped at mu f_n "
    "(on the pyramidal cone, on its four edges along a contact frame fixed in the world, "
    "|f_t1| + |f_t2| <= mu f_n), and the cone's projection raises f_n with the sliding",
    "normal dynamics": "the chassis moves vertically: sliding wheels lift it to the floor's "
    "surface and MuJoCo chatters on and off the floor, transmitting only its share of friction",
    "contact points": "MuJoCo's cylinder or capsule wheel touches the floor at the two ends of "
    "its line contact, which share its load: each sinks by its share, so the wheel rolls on a "
    "larger r - s/2, and has its own creep and contact inertia rows, the wheel's rows together",
    "wheel scrub": "a wheel's two contact points sit +-w/2 along the axle: turning, they slide "
    "forward and back by +-(w/2) omega against the wheel's centre line, and their friction "
    "resists the turn (scrub torque)",
    "torsional friction": "condim 4 and 6: each wheel's torsional row resists its turning "
    "about the floor's normal, the chassis' yaw rate, as a damper B/R_s (R_s = R_f mu^2 / "
    "mu_s^2) up to mu_s f_n, and the torque it carries shares the elliptic cone with the "
    "wheel's sliding friction, (f_t / mu)^2 + (f_s / mu_s)^2 <= f_n^2",
    "rolling friction": "condim 6: each wheel's rolling row resists its spin as a damper B/R_r "
    "(R_r = R_f mu^2 / mu_r^2) up to mu_r f_n, in the same elliptic cone as its sliding and "
    "torsional friction",
    "ball rolling radius": "MuJoCo's ball caster rolls on its contact point, half-way into its "
    "sink: its rolling mass is I_b / (r_b - s_b / 2)^2, more than the rigid ball's I_b / r_b^2, "
    "and its centre stands where the chassis' rest pitch carries it",
    "ball creep": "MuJoCo's ball caster rolls on soft friction rows without their J-dot v: "
    "turning, its contact creeps at (about) omega v / B in the turning frame, and the floor "
    "pushes the ball by its rolling mass times the creep's rate, m_r omega^2 v / B forward in a "
    "steady turn",
    "chassis attitude": "the free chassis rolls and pitches on its contacts' sinks as its loads "
    "move: its inertial centre, L above the axle, swings sideways by -L psi and, on one caster, "
    "ahead by L dphi, and the turn's lateral and the acceleration's longitudinal inertial "
    "forces act there",
    "ball load": "MuJoCo's ball caster rolls on its contact point half-way into its sink, which "
    "follows the caster's load: as the robot accelerates the pitch load transfer unloads the "
    "ball ahead, its sink shrinks and its rolling mass I_b / (r_b - s_b / 2)^2 with it, and "
    "its spin v / rho follows the growing radius rho, the floor pushing it by m_r v (drho/dt) "
    "/ rho",
    "attitude rates": "as the free chassis pitches and rolls, the floor's forces move its "
    "inertial centre over the axle, each wheel's spin momentum tilts with the roll and turns "
    "the chassis, the wheels' joints (their damping and actuators) turn at the wheel's rate "
    "less the pitch rate, and the rolling chassis slides its contact points across at "
    "rho psi'",
    "settled start": "the free twin settles pitched on its casters before the run: its wheels "
    "turned with the chassis and rolled it forward, (r - s/2) phi",
    "noslip stopping": "MuJoCo's noslip sweeps stop (noslip_tolerance, noslip_iterations) "
    "before the friction rows are hard: each sweep leaves (b/a)^2 of the longitudinal rows' "
    "error, b/a = (1/m - l^2/Iz) / (1/m + l^2/Iz + rho^2/J), and some creep with it",
    "MuJoCo solver stopping": "MuJoCo's solver stops a step before its constraint problem is "
    "solved: Newton once its cost improves by less than opt.tolerance, any solver at its "
    "iteration caps, CG and PGS where they converge slowly",
    "MuJoCo dt -> 0": "MuJoCo's first-order time stepping at its timestep",
}
"""What each step aligns, one line each, in budget order."""

UNPREDICTED: dict[str, str] = {
    "settled start": "the robot's torque motors do not hold its wheels at zero command: settling, "
    "its chassis pitches and the wheels turn with it only as far as their joints' damping "
    "drags them in the settle's time, which no closed form of the rest gives",
    "friction cone": "a sliding wheel's force moves between the cone's zones along the run, and "
    "the predictor's linear solution holds only inside the cone (the steady skid's closed forms "
    "(ddxval.soft_contact.straight_skid) are held to MuJoCo by the tests instead)",
    "normal dynamics": "contact is lost and regained along the run (flights and a sliding mode "
    "on the floor), events no closed-form solution of the planar equations has",
    "noslip stopping": "where the noslip's sweeps stop depends on each step's improvement "
    "against noslip_tolerance, not on a law of the robot (the leftover after a given number of "
    "sweeps, (b/a)^(2k) of the start, is held to MuJoCo by the tests: ddxval.noslip)",
    "MuJoCo solver stopping": "where MuJoCo's solver stops depends on the path of its "
    "iterations, not on a law of the robot",
    "MuJoCo dt -> 0": "MuJoCo's time-step error is no power law in dt here (an observed order "
    "between its finer levels leaves 0.5-2: contacts chatter on and off the floor), the "
    "premise of the one-term estimate; the extrapolation's drift between its finest triples "
    "is its uncertainty instead",
}
"""Why a step has no closed-form prediction (steps not named here have one; the MuJoCo dt step
has none only where its error is no power law: ``power_law_in_dt``) ..."""
ON_THE_CONE = (
    "its contact points reach MuJoCo's friction cone (a turning wheel's points slide by "
    "+-(w/2) omega, far faster than the creep mu N / (B/R_f) the cone allows), so it runs on "
    "the cone law, which the linear predictor does not have"
)
"""... why a step that runs on the cone law (``SHAPE_STEPS`` on the cone, or any step after
such a one) has none ..."""
SATURATING: dict[str, str] = {
    "torsional friction": "the torsional torque reaches the elliptic cone along the run (alone "
    "above the yaw rate mu_s f_n / (c l_s^2), l_s = mu_s / mu), where the cone law carries it "
    "and no linear solution does",
    "rolling friction": "the rolling torque, with the torque and forces it shares the cone with, "
    "reaches the elliptic cone along the run, where the cone law carries it and no linear "
    "solution does",
}
"""... why a rotational step has none: its run leaves the cone (inside it the step is its
linear law's, which ``predict`` solves) ..."""
NOT_CONVERGED = (
    "the predictor's linear solution does not hold along the run: its iteration on the "
    "configured law's saturating part did not converge (friction saturates: a skid, where only "
    "the cone steps below explain it), or a velocity servo's force reached its forcerange"
)
"""... and why another step has none: its closed-form solution did not converge, or left the
drive's linear law (``PredictedPath.linear``)."""
SHAPE_STEPS = ("contact points", "wheel scrub")
"""The steps of the twin's wheel shape (``shape_stages``)."""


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
        if self.name in UNPREDICTED:
            return UNPREDICTED[self.name]
        if self.name in SHAPE_STEPS:
            return ON_THE_CONE
        return SATURATING.get(self.name, NOT_CONVERGED)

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
        ``CAUSE_SHARE`` of the residual; else a cause that no step models. The settled start
        is no candidate: its shift is the twin's own start offset, which leaves nothing in the
        residual whether or not its prediction holds.
        """
        if self.closed:
            return ""
        if self.unexplained:
            return "a setting no step models: " + ", ".join(self.unexplained)
        if self.uncertainty_m > TARGET_UNCERTAINTY_M:
            return (f"numerical uncertainty: {self.uncertainty_m:.3g} m, above the "
                    f"{TARGET_UNCERTAINTY_M:.3g} m the estimate refines towards")  # fmt: skip
        candidates = [s for s in self.steps if s.name != "settled start"]
        step = max(candidates, key=lambda s: s.unverified_m, default=None)
        if step is None or step.unverified_m < CAUSE_SHARE * self.residual_m:
            return "a cause no step models: every step's shift is predicted, and holds"
        why = ("its prediction misses by that much" if step.predicted_shift_m is not None
               else "no closed-form prediction checks it")  # fmt: skip
        return f"{step.name}: {step.unverified_m:.3g} m of its shift unverified ({why})"


def unexplained_settings(scenario: Scenario) -> tuple[str, ...]:
    """The twin's settings of ``scenario`` that no budget step models yet, each as
    ``mujoco.<option> = <value>``: the budget leaves their effect in its residual."""
    options = mujoco_options(scenario)
    robot = scenario.robot is not None  # a user's robot: the settings' steps are the paper's
    noslip_law = (options.variant == "planar" and options.cone == "elliptic"
                  and options.condim == 3 and options.wheel_geometry == "sphere")  # fmt: skip
    unmodelled = {
        "cone": options.cone != "elliptic" and options.variant != "planar" and not robot,
        "wheel_geometry": options.wheel_geometry != "sphere" and not (
            robot or _shape_explained(options)),  # a robot's every round wheel: its own steps
        "condim": options.condim != 3 and (robot or not rotational_rows_modelled(scenario)),
        "noslip_iterations": options.noslip_iterations != 0 and (robot or not noslip_law),
    }
    return tuple(f"mujoco.{name} = {getattr(options, name)!r}"
                 f"{'' if robot else _why_unmodelled(options, name)}"
                 for name, unmodelled_here in unmodelled.items()
                 if unmodelled_here) + robot_unexplained(scenario)  # fmt: skip


def _shape_explained(options: MujocoOptions) -> bool:
    """Whether the shape steps (``SHAPE_STEPS``) model the twin's wheel shape: on the planar
    twin, whose axle stays level (a free chassis rolls, which moves a shaped wheel's contact
    points: ``ddxval.mjcf.contact_points``), with the friction the steps model each point's
    contact with (the elliptic cone, condim 3, no noslip)."""
    return (options.variant == "planar" and options.cone == "elliptic" and options.condim == 3
            and options.noslip_iterations == 0)  # fmt: skip


def _why_unmodelled(options: MujocoOptions, name: str) -> str:
    """Why a wheel shape or the pyramidal cone is not modelled, where the budget models it
    elsewhere."""
    if name == "cone":
        return (" on the built-in free chassis (its rest loads on the pyramid's normal "
                "regulariser, R_e / 4 with mu, are not derived there)")  # fmt: skip
    if name != "wheel_geometry":
        return ""
    if options.variant != "planar":
        return " on the free chassis (its roll moves the wheels' contact points)"
    return " with this cone, condim or noslip (the shape steps model the elliptic cone's condim 3)"
def rotational_rows_modelled(scenario: Scenario) -> bool:
    """Whether the budget's torsional and rolling friction steps model the twin's rows: those
    of the planar twin's sphere wheels in MuJoCo's elliptic cone (``ddxval.rotational_friction``
    derives them there; a free chassis, a pyramidal cone or a wheel touching at two points has
    rows of other Jacobians and regularisers)."""
    options = mujoco_options(scenario)
    return (options.variant == "planar" and options.cone == "elliptic"
            and options.wheel_geometry == "sphere")  # fmt: skip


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
    solver = replace(options, rtol=BUDGET_RTOL, atol=BUDGET_ATOL, jacobian=BUDGET_JACOBIAN)
    tight = scenario.with_options(REFERENCE, solver)
    stages: list[tuple[str, Scenario]] = [("reference solver", tight)]
    effects: tuple[SoftEffect, ...] = ()
    if options.contact_law == "soft":
        effects = options.soft_effects
    else:
        stages.append(("linear creep", with_matched_soft_law(tight, ())))
    support = twin_support(scenario)
    hard = twin_noslip(scenario) and scenario.robot is None
    for effect in SOFT_EFFECTS:
        if effect == CONE_EFFECTS[0] and options.noslip and not hard:  # back to soft rows
            stages.append(("noslip", with_matched_soft_law(tight, _graph_effects(effects))))
        if effect in CONE_EFFECTS and (support is not None or hard
                                       or cone_law_misses(scenario, options)):  # fmt: skip
            break  # the cone law models the planar chassis' soft rows
        if effect not in effects:
            effects = tuple(e for e in SOFT_EFFECTS if e in effects or e == effect)
            noslip = options.noslip and effect not in CONE_EFFECTS
            stages.append((EFFECT_STEPS[effect],
                           with_matched_soft_law(tight, effects, noslip=noslip)))  # fmt: skip
    if hard and not options.noslip:
        stages.append(("noslip", with_matched_soft_law(tight, _graph_effects(effects),
                                                       noslip=True)))  # fmt: skip
    cone = any(e in CONE_EFFECTS for e in effects)
    robot_rests = free_robot(scenario) is not None  # its reference rests so from the start
    if support is not None and (options.wheel_support is None or robot_rests) and not cone:
        stages += _free_stages(scenario, tight, effects)
    if scenario.robot is not None:  # a user's robot: its settings' steps are not derived yet
        stages += _ball_stages(scenario, stages[-1][1])  # (``unexplained_settings`` names
        stages += _attitude_stages(scenario, stages[-1][1])  # its condim, noslip)
        return stages + _robot_shape_stages(scenario, stages[-1][1])
    stages += shape_stages(scenario, tight, effects)
    if rotational_rows_modelled(scenario):
        stages += _rotational_stages(scenario, stages[-1][1])
    return stages


def shape_stages(scenario: Scenario, tight: Scenario,
                 effects: tuple[SoftEffect, ...]) -> list[tuple[str, Scenario]]:  # fmt: skip
    """The planar twin's wheel shape (``SHAPE_STEPS``) on the stage ``tight`` with ``effects``:
    each wheel on the twin's number of contact points at its centre plane (``contact points``:
    their load split, sinks, creep and contact inertia), then at their offsets (``wheel
    scrub``), each where the reference's own points differ; none on the free twin, whose
    points move with its roll (``unexplained_settings`` names its shape)."""
    if twin_support(scenario) is not None:
        return []
    twin = twin_contact_offsets_m(scenario)
    own = reference_options(tight).contact_offsets_m
    centred = (0.0,) * len(twin)
    stages: list[tuple[str, Scenario]] = []
    match = partial(with_matched_soft_law, tight, effects)
    if len(own) != len(twin):
        stages.append(("contact points", match(contact_offsets_m=centred)))
        own = centred
    if own != twin:
        stages.append(("wheel scrub", match(contact_offsets_m=twin)))
    return stages


def _ball_stages(scenario: Scenario, last: Scenario) -> list[tuple[str, Scenario]]:
    """A user's robot's ball casters as they roll in its twin (``twin_ball_casters``: their
    rolling masses on their rolling radii, their centres pitched with the chassis), on the
    stage before (``last``), where the reference's (the rigid balls', level) differ."""
    masses, centres = twin_ball_casters(scenario)
    options = reference_options(last)
    if (masses, centres) == (options.caster_rolling_masses_kg, options.caster_centres_ahead_m):
        return []
    rolled = replace(options, caster_rolling_masses_kg=masses, caster_centres_ahead_m=centres)
    creeping = replace(rolled, ball_creep=True)
    return [("ball rolling radius", last.with_options(REFERENCE, rolled)),
            ("ball creep", last.with_options(REFERENCE, creeping))]


def _robot_shape_stages(scenario: Scenario, last: Scenario) -> list[tuple[str, Scenario]]:
    """A user's robot's wheels on their twin's contact points (``SHAPE_STEPS``:
    ``twin_contact_offsets_m``, a cylinder's or a capsule's two), on the stage before
    (``last``): at their centre plane, then at their offsets, each where the reference's own
    differ (a free robot's sink lag is the points' already: ``twin_sink_lag_s``). Where the
    points' scrub reaches the cone on a chassis the cone law cannot model, the budget names
    the cone (``_cone_left_out``)."""
    if scenario.robot is None:
        return []
    twin = twin_contact_offsets_m(scenario)
    options = reference_options(last)
    stages: list[tuple[str, Scenario]] = []
    if options.points_per_wheel != len(twin):
        options = replace(options, contact_offsets_m=(0.0,) * len(twin))
        stages.append(("contact points", last.with_options(REFERENCE, options)))
    if options.contact_offsets_m != twin:
        options = replace(options, contact_offsets_m=twin)
        stages.append(("wheel scrub", last.with_options(REFERENCE, options)))
    return stages


def _attitude_stages(scenario: Scenario, last: Scenario) -> list[tuple[str, Scenario]]:
    """A user's free robot's attitude moving its inertial centre (``twin_attitude``), on the
    stage before (``last``), where that stage has the sink lag and side-slip it needs; then, on
    one creeping ball caster that the pitch loads, its rolling mass following its load
    (``twin_ball_rolling_radius_m``); then the attitude's rates
    (``ddxval.reference.attitude_rates``)."""
    geometry = twin_attitude(scenario)
    options = reference_options(last)
    if geometry is None or options.sink_lag_s == 0.0 or "side_slip" not in options.soft_effects:
        return []
    if options.pitch_arm_m == 0.0:  # the wheels' loads do not carry the pitch: the roll alone
        geometry = replace(geometry, caster_arm_m=0.0, caster_sink_slope_m_per_N=0.0,
                           caster_sink_curve_m_per_N2=0.0)  # fmt: skip
    compliance = 0.0 if geometry.caster_arm_m else twin_pitch_compliance_rad_per_N_m(scenario)
    moved = replace(options, attitude=True, cm_height_m=geometry.cm_height_m,
                    caster_arm_m=geometry.caster_arm_m,
                    caster_sink_slope_m_per_N=geometry.caster_sink_slope_m_per_N,
                    caster_sink_curve_m_per_N2=geometry.caster_sink_curve_m_per_N2,
                    caster_pitch_compliance_rad_per_N_m=compliance)  # fmt: skip
    stages = [("chassis attitude", last.with_options(REFERENCE, moved))]
    radius = twin_ball_rolling_radius_m(scenario)
    if radius and moved.ball_creep and moved.caster_arm_m != 0.0:
        moved = replace(moved, ball_rolling_radius_m=radius)
        stages.append(("ball load", last.with_options(REFERENCE, moved)))
    rated = replace(moved, attitude_rates=True)
    return [*stages, ("attitude rates", last.with_options(REFERENCE, rated))]


ROTATIONAL_STEPS = ("torsional friction", "rolling friction")


def _rotational_stages(scenario: Scenario, last: Scenario) -> list[tuple[str, Scenario]]:
    """The planar twin's torsional and rolling rows (``twin_rotational_friction_m``), each on
    the stage before it (``last``: the reference aligned to MuJoCo's condim-3 contact), where
    the reference does not take them already."""
    stages = []
    options = reference_options(last)
    fields = ("torsional_friction_m", "rolling_friction_m")
    frictions = twin_rotational_friction_m(scenario)
    for name, field, friction in zip(ROTATIONAL_STEPS, fields, frictions, strict=True):
        if getattr(options, field) != friction:
            options = replace(options, **{field: friction})
            stages.append((name, last.with_options(REFERENCE, options)))
    return stages


def _within_cone(trajectory: Trajectory, scenario: Scenario) -> bool:
    """Whether ``trajectory`` of the stage ``scenario`` stays inside the cone by
    ``CONE_MARGIN`` (its rotational rows' torques counted)."""
    options = reference_options(scenario)
    rows = (options.torsional_friction_m, options.rolling_friction_m)
    share = friction_share_of_cone(trajectory, scenario.parameters.friction_coefficient,
                                   stage_cone(scenario), rotational_m=rows)
    return share <= CONE_MARGIN


def _linear_law(scenario: Scenario) -> Scenario:
    """The stage ``scenario`` with its soft law's cone effects left out: its law inside the
    cone, where the cone law equals it."""
    options = reference_options(scenario)
    effects = tuple(e for e in options.soft_effects if e not in CONE_EFFECTS)
    return scenario.with_options(REFERENCE, replace(options, soft_effects=effects))
def _graph_effects(effects: tuple[SoftEffect, ...]) -> tuple[SoftEffect, ...]:
    """``effects`` but the cone law's (the noslip law is drawn in the graph)."""
    return tuple(e for e in effects if e not in CONE_EFFECTS)


def _free_stages(scenario: Scenario, tight: Scenario,
                 effects: tuple[SoftEffect, ...]) -> list[tuple[str, Scenario]]:  # fmt: skip
    """The free twin's steps (``budget_stages``): its load split, then with the rolling radius
    its roll load transfer, centre of mass offset, sink lag, (with contact inertia) the
    lever rate and the load-following creep, on two casters the roll heave, on one caster
    the pitch load transfer and
    the offset centre of mass' lateral force, each on the stage before it. A user's free robot
    takes them from its own geometry (``ddxval.mjcf.robot_support``) but the load split, with
    which its reference starts (``user_robot.reference_options``)."""
    support = twin_support(scenario)
    stages = [] if free_robot(scenario) is not None else [
        ("chassis load split", with_matched_soft_law(tight, effects, support=support))]
    if "rolling_radius" not in effects:
        return stages
    match = partial(with_matched_soft_law, tight, effects, support=support,
                    roll=twin_roll_transfer(scenario))  # fmt: skip
    stages.append(("roll load transfer", match()))
    offset = twin_cm_offset_m(scenario)
    if offset != reference_options(scenario).cm_ahead_of_axle_m:
        match = partial(match, cm_offset_m=offset,
                        yaw_inertia_kg_m2=twin_yaw_inertia_kg_m2(scenario))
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
    if arm != 0.0:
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
        heading = float(path.theta[-1])  # reported where the twin reports (``_as_twin_reports``)
        reported = path.final_position_m + _report_shift_m(scenario) * np.array(
            [math.cos(heading), math.sin(heading)])  # fmt: skip
        holds = path.converged and path.linear
        _PREDICTIONS[key] = reported if holds else np.full(2, np.nan)
    return _PREDICTIONS[key]


def budget_groups(scenarios: Sequence[Scenario]) -> list[list[Scenario]]:
    """``scenarios`` in groups whose budgets share reference runs (the same physics: their
    stages after the first coincide whatever the reference's configured law), the groups
    likely to cost most first (stages x simulated time, a free twin's four times, whose stages
    solve the normal dynamics and their symbolic work): for ``prepare_budget`` on several
    processes, each taking the next group as it is free."""
    groups: dict[Hashable, list[Scenario]] = {}
    for scenario in scenarios:
        groups.setdefault(_key(scenario, None), []).append(scenario)

    def cost(group: list[Scenario]) -> float:
        return sum(len(budget_stages(s)) * s.duration_s * (4.0 if twin_support(s) else 1.0)
                   for s in group)  # fmt: skip

    return sorted(groups.values(), key=cost, reverse=True)


def budget_work(scenarios: Sequence[Scenario], workers: int) -> list[Callable[[], None]]:
    """``prepare_budget``'s work on ``scenarios`` in parts, for ``workers`` processes each taking
    the next part as it is free: a group of budgets that share runs (``budget_groups``) per
    part; or, where there are fewer groups than workers (a lone budget) and no stage waits on
    the run before it (cone and rotational steps do), each distinct stage's run and prediction
    as a part of its own, the chains' last stages (their largest graphs) first, and the
    scenarios' own predictions last. The same runs and predictions either way."""
    groups = budget_groups(scenarios)
    stages = [(name, stage) for group in groups for scenario in group
              for name, stage in budget_stages(scenario)]  # fmt: skip
    if len(groups) >= workers or any(name in CONE_STEPS + ROTATIONAL_STEPS
                                     for name, _ in stages):  # fmt: skip
        return [partial(_prepare_group, group) for group in groups]
    parts: dict[Hashable, Callable[[], None]] = {}
    for name, stage in reversed(stages):
        run = shape_stage_as_run(stage) if name in SHAPE_STEPS else stage
        key = (_key(run, reference_options(run)), name == "reference solver")
        parts.setdefault(key, partial(_prepare_stage, run, name != "reference solver"))
    own = [partial(_prepare_prediction, s) for group in groups for s in group]
    return [*parts.values(), *own]


def _prepare_group(group: Sequence[Scenario]) -> None:
    for scenario in group:
        prepare_budget(scenario)


def _prepare_stage(stage: Scenario, predicted: bool) -> None:
    """One stage's reference run and, but for the first stage's, its prediction (as
    ``prepare_budget`` computes them; a failure is left for ``compute_budget``)."""
    with contextlib.suppress(Exception):
        _reference_run(stage)
        if predicted:
            _predicted_final_position(stage, _model_of(stage))


def _prepare_prediction(scenario: Scenario) -> None:
    with contextlib.suppress(Exception):
        _predicted_final_position(scenario, _model_of(scenario))


Prepared = tuple[dict[Hashable, Trajectory], dict[Hashable, Array]]
"""What ``prepare_budget`` computed in a process: its reference runs and predictions."""


def prepared() -> Prepared:
    """The reference runs and predictions this process holds (``prepare_budget``), for another
    process to ``adopt``."""
    return dict(_RUNS), dict(_PREDICTIONS)


def adopt(found: Prepared) -> None:
    """Keep runs and predictions another process prepared (``prepared``) as if prepared here:
    the same numbers, as each is a function of its key alone."""
    runs, predictions = found
    _RUNS.update(runs)
    _PREDICTIONS.update(predictions)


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
        for name, stage, run, inside in _stage_runs(scenario):
            stage_model = _model_of(stage)
            predicted = name != "reference solver" and (name not in ROTATIONAL_STEPS or inside)
            if run is not None and predicted and stage_model != model:
                _predicted_final_position(stage, stage_model)
                model = stage_model


def _stage_runs(
    scenario: Scenario,
) -> Iterator[tuple[str, Scenario, Trajectory | None, bool]]:
    """Each budget stage (``budget_stages``) with the reference's run on it, or None for a cone
    step that the run before it never needs (``CONE_MARGIN``), and whether that run stays inside
    the cone on the stage's linear law (a rotational step whose run before it and whose own
    linear law both stay inside takes the linear law's run: ``_linear_law``). The stages run as
    they are met."""
    previous: tuple[Trajectory, Scenario] | None = None  # the last run and its stage
    for name, stage in budget_stages(scenario):
        if name in CONE_STEPS and previous is not None and _within_cone(*previous):
            yield name, stage, None, True
            continue
        if name in ROTATIONAL_STEPS and previous is not None and _within_cone(*previous):
            linear = _reference_run(_linear_law(stage))
            if _within_cone(linear, stage):
                previous = (linear, stage)
                yield name, stage, linear, True
                continue
        if name in SHAPE_STEPS:
            stage = shape_stage_as_run(stage)
        previous = (_as_twin_reports(stage, _reference_run(stage)), stage)
        yield name, stage, previous[0], False


def _report_shift_m(stage: Scenario) -> float:
    """How far ahead of the stage's reference's reported point (its centre of mass, d ahead of
    the axle) a user's robot's twin reports the robot (the axle midpoint plus the robot file's
    x_cm along the heading: ``mjcf.readout``): 0 but where the stage's d is not x_cm (the
    ``centre of mass offset`` of a pitched free robot)."""
    if stage.robot is None:
        return 0.0
    level = float(stage.robot.robot.centre_of_mass_m[0])
    return level - reference_options(stage).cm_ahead_of_axle_m


def _as_twin_reports(stage: Scenario, trajectory: Trajectory) -> Trajectory:
    """The stage's reference run reported at the point the twin reports (``_report_shift_m``):
    the same motion, its position moved along its heading."""
    shift = _report_shift_m(stage)
    if shift == 0.0:
        return trajectory
    return replace(trajectory, x=trajectory.x + shift * np.cos(trajectory.theta),
                   y=trajectory.y + shift * np.sin(trajectory.theta))  # fmt: skip


def shape_stage_as_run(stage: Scenario) -> Scenario:
    """A shape step's stage (``shape_stages``) as the budget runs it: on the graph's linear
    law, its cone effects left out, where every contact point stays inside the friction cone
    (``CONE_MARGIN``: the cone law is the same law there, as for the cone steps), else as it
    is, on the cone law."""
    linear = _linear_law(stage)
    if reference_options(linear) == reference_options(stage):
        return stage
    return linear if _within_cone(_reference_run(linear), linear) else stage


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
"""A stage whose every wheel's friction stays below this share of the linear law's reach
(``friction_share_of_cone``: mu N on the elliptic cone, mu N / 2 along each frame tangent on the
pyramidal) at every sample never leaves the zone where MuJoCo's cone law is the linear law of
the stage before it (the cone tests hold the two equal to round-off): its cone steps are then
zero by that identity, recorded as predicted and modelled 0, and not re-simulated. The margin
covers the samples' spacing."""


def stage_cone(stage: Scenario) -> Cone:
    """The cone of the MuJoCo settings a budget stage's soft law reproduces."""
    return reference_options(stage).soft.cone
CONE_STEPS = ("friction cone", "normal dynamics")


def friction_share_of_cone(trajectory: Trajectory, mu: float, cone: Cone = "elliptic",
                           rotational_m: tuple[float, float] = (0.0, 0.0)) -> float:  # fmt: skip
    """The largest share of the linear law's reach that any contact's friction takes at any
    sample (inf where a contact carries no load), or NaN if the trajectory has no lateral
    forces: on the elliptic cone |(F, F_lat, mu tau_s / mu_s, mu tau_r / mu_r)| / (mu N), its
    forward and lateral force and, given their frictions ``rotational_m`` (mu_s, mu_r; 0: no
    such row), its torsional and rolling torques (``reference.simulator``'s extras); on the
    pyramidal the larger of |f_t1|, |f_t2| (the world-fixed contact frame's tangents, at the
    heading theta) over mu N / 2, the friction up to which every edge stays active
    (``ddxval.soft_contact.pyramid_active_limit_N``). Each wheel's, or on several contact
    points per wheel each point's (the reference's extras ``point1a_forward_N``, ...
    ``_lateral_N``, ... ``_normal_N``; such wheels have no rotational rows)."""
    if "lateral1_N" not in trajectory.extras:
        return math.nan
    extras = trajectory.extras
    points = sorted(key.removesuffix("_forward_N") for key in extras
                    if key.startswith("point") and key.endswith("_forward_N"))  # fmt: skip
    contacts = [(extras[f"{point}_forward_N"], extras[f"{point}_lateral_N"],
                 extras[f"{point}_normal_N"]) for point in points]  # fmt: skip
    if not contacts:
        contacts = [(trajectory.F1, extras["lateral1_N"], trajectory.N1),
                    (trajectory.F2, extras["lateral2_N"], trajectory.N2)]  # fmt: skip
    cos, sin = np.cos(trajectory.theta), np.sin(trajectory.theta)
    rows = [(key, mu / friction) for key, friction in zip(("torsion", "rolling"), rotational_m,
                                                           strict=True) if friction > 0.0]
    shares = []
    for index, (forward, lateral, normal) in enumerate(contacts):
        if cone == "pyramidal":
            friction = np.max(np.abs(frame_forces(forward, lateral, cos, sin)), axis=0)
            reach = pyramid_active_limit_N(normal, mu)
        else:
            friction, reach = np.hypot(forward, lateral), mu * normal
            if not points:  # a wheel on one point: its rotational rows share its cone
                for key, scale in rows:
                    friction = np.hypot(friction, scale * extras[f"{key}{index + 1}_N_m"])
        with np.errstate(divide="ignore", invalid="ignore"):
            shares.append(np.max(np.where(normal > 0, friction / reach, np.inf)))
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
    on_the_cone = False  # a shape step ran on the cone law: no linear prediction from there
    for name, stage, trajectory, inside in _stage_runs(scenario):
        if trajectory is None:  # a cone step inside the cone: the same law, nothing moves
            steps.append(_step(name, np.zeros(2), np.zeros(2), mujoco.final_position_m
                               - aligned.final_position_m, mujoco.theta[-1] - aligned.theta[-1],
                               heading))  # fmt: skip
            continue
        stage_model = _model_of(stage)
        on_the_cone |= name in SHAPE_STEPS and uses_cone_law(reference_options(stage))
        if name == "reference solver":  # the reference's own estimate of its solver error
            converged = reference_convergence.converged.final_position_m
            predicted = converged - reference.final_position_m
        elif name in UNPREDICTED or on_the_cone or (name in ROTATIONAL_STEPS and not inside):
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
    ``twin_settled_start_m`` along the initial heading where the drive holds the wheels
    (``holds_its_wheels``), else not at all."""
    shift = np.array([target.x[0] - aligned.x[0], target.y[0] - aligned.y[0]])
    ahead = twin_settled_start_m(scenario)
    predicted = ahead * np.array([np.cos(aligned.theta[0]), np.sin(aligned.theta[0])])
    if not holds_its_wheels(scenario):
        predicted = None
    moved = replace(aligned, x=aligned.x + shift[0], y=aligned.y + shift[1])
    gap = mujoco.final_position_m - moved.final_position_m
    step = _step("settled start", predicted, shift, gap, mujoco.theta[-1] - moved.theta[-1],
                 heading)  # fmt: skip
    return step, moved


def holds_its_wheels(scenario: Scenario) -> bool:
    """Whether the drive holds the wheels to the chassis at zero command, as the settled start's
    prediction (the wheels turning with the settling chassis) needs: a DC motor (its back-EMF)
    and a velocity servo (its kv) do, a torque motor does not."""
    law = drive_law(scenario)
    return law.currents or law.speed_gain > 0.0


def power_law_in_dt(convergence: Convergence) -> bool:
    """Whether the twin's error is a power law in dt down to its estimate's finest level, the
    premise of its one-term error estimate (``ddxval.mjcf.simulator.leading_error``, from the
    coarsest triple's observed order, itself falling back to order 1 outside
    ``POWER_LAW_ORDERS``): every later successive observed order (info ``observed_orders``)
    within ``POWER_LAW_ORDERS``. Where a wheel's contacts chatter on and off the floor fast
    enough the orders wander (a cylinder's turn at 10/15 V: 1.73, then -0.75, 1.10): its
    error at dt is then no closed form's to predict."""
    low, high = POWER_LAW_ORDERS
    orders = [order for order in str(convergence.info.get("observed_orders", "")).split(",")
              if order.strip()]  # fmt: skip
    return all(low <= float(order) <= high for order in orders[1:])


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
    # the twin as run -> its noslip converged -> every step solved exactly
    for name, key in (("noslip stopping", "noslip_shift"), ("MuJoCo solver stopping",
                                                             "solver_shift")):  # fmt: skip
        if f"{key}_x_m" in info:
            shift = np.array([info[f"{key}_x_m"], info[f"{key}_y_m"]], dtype=float)
            solved = solved - shift
            solved_theta -= float(info[f"{key}_theta_rad"])
            gap = solved - aligned.final_position_m
            steps.append(_step(name, None, shift, gap, solved_theta - aligned.theta[-1],
                               heading))  # fmt: skip
    leading = (info.get("leading_error_x_m"), info.get("leading_error_y_m"))
    predicted_dt = (None if None in leading or not power_law_in_dt(mujoco_convergence)
                    else np.array(leading, dtype=float))  # fmt: skip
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
        unexplained=(unexplained_settings(scenario) + noslip_outside_cone(scenario, aligned)
                     + _cone_left_out(scenario, aligned)),
    )


def noslip_outside_cone(scenario: Scenario, aligned: Trajectory) -> tuple[str, ...]:
    """The twin's noslip, named as a setting no step models (``unexplained_settings``), where
    the noslip law's friction leaves MuJoCo's cone along the run (above ``CONE_MARGIN`` of
    mu N at a sample: the hard rows' forces are not capped, MuJoCo's sweeps cap them at mu f_n
    of the main solver's normal force); else nothing."""
    if not twin_noslip(scenario):  # else the aligned reference is on the noslip law
        return ()
    share = friction_share_of_cone(aligned, scenario.parameters.friction_coefficient)
    if not share > CONE_MARGIN:
        return ()
    iterations = mujoco_options(scenario).noslip_iterations
    return (f"mujoco.noslip_iterations = {iterations} with the friction at {share:.0%} of "
            "MuJoCo's cone (the noslip law holds inside it)",)  # fmt: skip


def _cone_left_out(scenario: Scenario, aligned: Trajectory) -> tuple[str, ...]:
    """The friction cone, where the budget left its steps out on a robot whose run needed them
    (``robot_budget.cone_unexplained``): its friction beyond the linear law's reach on the
    twin's cone (on the pyramidal, where an edge of a contact's pyramid goes slack)."""
    options = reference_options(scenario)
    share = friction_share_of_cone(aligned, scenario.parameters.friction_coefficient,
                                   mujoco_options(scenario).cone)  # fmt: skip
    if not share > CONE_MARGIN:
        return ()
    reason = cone_unexplained(scenario, options, share)
    return (reason,) if reason else ()
