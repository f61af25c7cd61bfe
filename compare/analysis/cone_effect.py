"""What MuJoCo's pyramidal friction cone does to the robot, against its elliptic cone.

A twin on the pyramidal cone (``mjOption.cone``, MuJoCo's own default) puts four edges under each
wheel where the elliptic cone has a normal and two friction rows (``ddxval.soft_contact``'s
module docstring). While every edge pushes the pyramid is the elliptic cone's linear law with
other coefficients: the edges share the normal, so the wheel sinks less and rolls on a longer
radius r - s/2, and its friction rows are (1 + mu^2) softer at the same impedance, so it creeps
more. ``pyramid_effect`` gives both cones' coefficients at the wheel's rest load and, in closed
form (``predict``'s path of the soft law with every linear effect), how far each difference
moves the robot's final position: the rolling radius alone, the friction rows (creep and contact
mass) alone, and all of them. Where the twin's friction left the pyramid's linear zone along its
run (``budget.friction_share_of_cone`` above 1: edges went slack, or a skid) the linear law does
not hold and only the coefficients are given.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ddxval.compare.analysis.budget import friction_share_of_cone
from ddxval.compare.analysis.matching import twin_constraint, with_matched_soft_law
from ddxval.compare.analysis.predict import ContactModel, contact_model, predicted_path
from ddxval.mjcf.simulate import mujoco_options
from ddxval.reference.simulator import reference_options
from ddxval.scenario import Scenario
from ddxval.soft_contact import (
    SoftContact,
    pyramid_active_limit_N,
    soft_contact,
    steady_lift_slip_speed_m_s,
)
from ddxval.trajectory import Array, Trajectory

LINEAR_EFFECTS = ("rolling_radius", "side_slip", "contact_inertia")
"""The soft law's effects that hold inside the cone (its linear law)."""


@dataclass(frozen=True)
class ConeEffect:
    """The pyramidal cone against the elliptic on one scenario's twin.

    Attributes:
        elliptic, pyramidal: each cone's contact coefficients at the wheel's rest load.
        active_limit_N: mu N / 2, the friction along each frame tangent up to which every edge
            of the pyramid pushes (its linear zone).
        lift_slip_speed_m_s: (elliptic, pyramidal) sliding speeds above which a straight
            slide along a frame tangent lifts the wheels (``steady_lift_slip_speed_m_s``).
        share_of_zone: the largest friction along a frame tangent over ``active_limit_N`` in
            the twin's run (``budget.friction_share_of_cone``).
        radius_shift_m, friction_shift_m, total_shift_m: the predicted final position on the
            pyramid's rolling radius alone, its creep and contact mass alone, and all its
            coefficients, minus the elliptic's (x, y); None where the path has no closed form
            (the friction saturates along the run).
    """

    elliptic: SoftContact
    pyramidal: SoftContact
    active_limit_N: float
    lift_slip_speed_m_s: tuple[float, float]
    share_of_zone: float
    radius_shift_m: Array | None
    friction_shift_m: Array | None
    total_shift_m: Array | None


def pyramid_effect(scenario: Scenario, twin: Trajectory) -> ConeEffect | None:
    """The pyramidal cone's effect on the planar twin of ``scenario`` (module docstring), whose
    run is ``twin``, or None if its twin is not the planar one on the pyramidal cone."""
    options = mujoco_options(scenario)
    if options.cone != "pyramidal" or options.variant != "planar":
        return None
    p = scenario.parameters
    share = friction_share_of_cone(twin, p.friction_coefficient, "pyramidal")
    pyramid = twin_constraint(scenario)
    ellipse = replace(pyramid, cone="elliptic")
    aligned = with_matched_soft_law(scenario, LINEAR_EFFECTS)
    model = contact_model(p, reference_options(aligned))
    base = contact_model(p, replace(reference_options(aligned), soft=ellipse))
    variants = (base, replace(base, lever_m=model.lever_m),
                replace(base, creep_N_s_per_m=model.creep_N_s_per_m,
                        contact_mass_kg=model.contact_mass_kg), model)  # fmt: skip
    finals = [_final(aligned, variant) for variant in variants] if share <= 1.0 else [None]
    shifts: list[Array | None] = [None, None, None]
    if all(final is not None for final in finals):
        shifts = [final - finals[0] for final in finals[1:]]  # type: ignore[operator]
    lift = (steady_lift_slip_speed_m_s(p, ellipse), steady_lift_slip_speed_m_s(p, pyramid))
    return ConeEffect(
        elliptic=soft_contact(p, ellipse),
        pyramidal=soft_contact(p, pyramid),
        active_limit_N=pyramid_active_limit_N(p.wheel_normal_load_N, p.friction_coefficient),
        lift_slip_speed_m_s=lift,
        share_of_zone=share,
        radius_shift_m=shifts[0],
        friction_shift_m=shifts[1],
        total_shift_m=shifts[2],
    )


def _final(scenario: Scenario, model: ContactModel) -> Array | None:
    """The closed-form path's final position, or None where it does not converge or its drive
    leaves the linear law (``PredictedPath.linear``)."""
    path = predicted_path(scenario, model)
    return path.final_position_m if path.converged and path.linear else None


NUMERICS = ("timestep_s", "integrator", "solver", "iterations", "ls_iterations", "tolerance")
"""The twin's options that change how it solves its equations, not the equations: its dt -> 0
estimate (each level solved exactly) is the same whatever they are."""


def on_the_elliptic_cone(scenario: Scenario, other: Scenario) -> bool:
    """Whether ``other``'s twin has the equations of ``scenario``'s, which runs the pyramidal
    cone, but on the elliptic cone (its numerics aside: ``NUMERICS``, with the same contact
    time constant after refsafe), everything else alike."""
    ours, theirs = mujoco_options(scenario), mujoco_options(other)
    numerics = {name: getattr(theirs, name) for name in NUMERICS}
    same_time_constant = ours.soft_constraint.timeconst_s == theirs.soft_constraint.timeconst_s
    return (ours.cone == "pyramidal" and theirs == replace(ours, cone="elliptic", **numerics)
            and same_time_constant and reference_options(scenario) == reference_options(other)
            and _physics(scenario) == _physics(other))  # fmt: skip


def _physics(scenario: Scenario) -> tuple[object, ...]:
    return (scenario.parameters, scenario.left_voltage, scenario.right_voltage,
            scenario.duration_s, scenario.sample_period_s)  # fmt: skip
