"""What the bond-graph reference needs to reproduce the MuJoCo twin: the ``soft`` contact law
with the constraint settings of the scenario's own MuJoCo options.

``compare`` is the one place that knows both simulators; the reference's soft law takes its
settings from its own options, and these functions fill them in from the twin's.
"""

from __future__ import annotations

from dataclasses import replace

from ddxval.mjcf import robot_support
from ddxval.mjcf.build import CASTER_OFFSETS_M, CM_OFFSET_M
from ddxval.mjcf.contact_points import wheel_contact_points
from ddxval.mjcf.simulate import mujoco_options
from ddxval.mjcf.support import roll_heave_1_N, roll_transfer, settled_start_m, twin_wheel_support
from ddxval.reference.options import SOFT_EFFECTS, ReferenceOptions, SoftEffect
from ddxval.reference.simulator import NAME as REFERENCE
from ddxval.reference.simulator import reference_options
from ddxval.robot_file import Robot
from ddxval.rotational_friction import RotationalRow, contact_frictions_m, rotational_row
from ddxval.scenario import Scenario
from ddxval.soft_contact import SoftConstraint, WheelSupport, sink_lag_s, soft_contact


def twin_constraint(scenario: Scenario) -> SoftConstraint:
    """The wheel-floor constraint settings the MuJoCo twin runs this scenario with."""
    return mujoco_options(scenario).soft_constraint


def free_robot(scenario: Scenario) -> Robot | None:
    """The scenario's user robot where its chassis is free (on its own casters), else None."""
    robot = None if scenario.robot is None else scenario.robot.robot
    return robot if robot is not None and robot.chassis_joint == "free" else None


def twin_support(scenario: Scenario) -> WheelSupport | None:
    """How the twin's wheels rest on the floor where it is not the planar twin's (the free
    chassis on casters: ``ddxval.mjcf.support``; a user's free robot on its own:
    ``ddxval.mjcf.robot_support``, which its reference starts with,
    ``user_robot.reference_options``), else None (a planar chassis, a user's planar robot)."""
    options = mujoco_options(scenario)
    robot = free_robot(scenario)
    if robot is not None:
        return robot_support.robot_rest(robot, options.soft_constraint).wheel_support
    if options.variant == "planar" or scenario.robot is not None:
        return None
    return twin_wheel_support(scenario.parameters, options)


def twin_roll_transfer(scenario: Scenario) -> tuple[float, float]:
    """(h, I_spin) of the twin's roll load transfer (``ddxval.mjcf.support.roll_transfer``;
    (0, 0) for the planar twin, which cannot roll; a user's free robot's from its own geometry,
    ``ddxval.mjcf.robot_support.roll_transfer``)."""
    robot = free_robot(scenario)
    if robot is not None:
        return robot_support.roll_transfer(robot, twin_constraint(scenario))
    if scenario.robot is not None:
        return 0.0, 0.0
    return roll_transfer(scenario.parameters, mujoco_options(scenario))


def twin_sink_lag_s(scenario: Scenario) -> float:
    """How long the free twin's wheel sinks take to follow their loads
    (``ddxval.soft_contact.sink_lag_s``; on a user's robot of each of its wheel's contact
    points, ``robot_support.CONTACT_POINTS``), or 0 for the planar twin (its loads never
    move)."""
    support = twin_support(scenario)
    if support is None:
        return 0.0
    robot = free_robot(scenario)  # a user's robot on its wheels' own contact points
    points = 1 if robot is None else robot_support.CONTACT_POINTS[robot.wheel.shape]
    return sink_lag_s(scenario.parameters, twin_constraint(scenario), support, points)


def twin_rotational_friction_m(scenario: Scenario) -> tuple[float, float]:
    """(mu_s, mu_r): the torsional and rolling friction of the twin's wheel contacts as MuJoCo
    uses them (``ddxval.rotational_friction.contact_frictions_m``: 0 where its condim has no
    such row)."""
    options = mujoco_options(scenario)
    return contact_frictions_m(options.condim, options.torsional_friction_m,
                               options.rolling_friction_m)  # fmt: skip


def twin_rotational_rows(scenario: Scenario) -> tuple[RotationalRow | None, RotationalRow | None]:
    """The planar twin's torsional and rolling rows of a wheel at its rest load m g / 2
    (``ddxval.rotational_friction.rotational_row``), None where its condim has no such row."""
    p = scenario.parameters
    contact = soft_contact(p, twin_constraint(scenario))
    return tuple(  # type: ignore[return-value]
        rotational_row(contact, friction, p.friction_coefficient, p.wheel_normal_load_N)
        if friction > 0.0 else None
        for friction in twin_rotational_friction_m(scenario)
    )  # fmt: skip


def twin_settled_start_m(scenario: Scenario) -> float:
    """How far ahead, along its initial heading, the settled twin starts
    (``ddxval.mjcf.support.settled_start_m``; a user's robot's,
    ``ddxval.mjcf.robot_support.settled_start_m``)."""
    if scenario.robot is not None:
        robot = scenario.robot.robot
        return robot_support.settled_start_m(robot, twin_constraint(scenario))
    return settled_start_m(scenario.parameters, mujoco_options(scenario))


def twin_contact_offsets_m(scenario: Scenario) -> tuple[float, ...]:
    """Each twin wheel's contact points, by their lateral offsets from its centre plane
    (outwards), for the reference's ``contact_offsets_m`` (``ddxval.mjcf.contact_points`` at the
    level pose: the planar twin's; a free chassis' roll moves them; a user's robot's +-w/2 of
    its own wheel on a cylinder or a capsule). Points at one depth, as the
    reference's share the wheel's load equally at rest: ValueError if MuJoCo's are not."""
    robot = None if scenario.robot is None else scenario.robot.robot
    if robot is not None:  # a user's robot: its own wheel's width
        half = 0.5 * robot.wheel.width_m
        return (-half, half) if robot_support.CONTACT_POINTS[robot.wheel.shape] == 2 else (0.0,)
    points = wheel_contact_points(scenario.parameters, mujoco_options(scenario))
    if len({point.depth_m for point in points}) != 1:
        raise ValueError("the reference's contact points share one depth below the wheel")
    return tuple(point.lateral_offset_m for point in points)


def twin_cm_offset_m(scenario: Scenario) -> float:
    """Where the twin's centre of mass sits ahead of the axle (``ddxval.mjcf.build``; a user's
    robot's own on its chassis at rest, ``ddxval.mjcf.robot_support.cm_ahead_m``: its
    reference takes the robot file's level x_cm from the start,
    ``user_robot.reference_options``, which a free chassis pitched at rest moves by
    z_cm sin(phi))."""
    if scenario.robot is not None:
        return robot_support.cm_ahead_m(scenario.robot.robot, twin_constraint(scenario))
    options = mujoco_options(scenario)
    return CM_OFFSET_M[options.casters] if options.variant == "free" else 0.0


def twin_yaw_inertia_kg_m2(scenario: Scenario) -> float:
    """The twin's yaw inertia about its centre of mass where it is not the scenario's Iz: a
    user's free robot's on its chassis at rest, pitched
    (``ddxval.mjcf.robot_support.yaw_inertia_at_rest_kg_m2``); else 0 (the parameters')."""
    robot = free_robot(scenario)
    if robot is None:
        return 0.0
    return robot_support.yaw_inertia_at_rest_kg_m2(robot, twin_constraint(scenario))


def twin_ball_casters(scenario: Scenario) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """A user's robot's ball casters as they roll in its twin (rolling masses, centres ahead of
    the axle: ``ddxval.mjcf.robot_support.ball_casters``); () without a robot or balls (the
    built-in twin's casters are frictionless supports)."""
    if scenario.robot is None:
        return (), ()
    return robot_support.ball_casters(scenario.robot.robot, twin_constraint(scenario))


def twin_ball_rolling_radius_m(scenario: Scenario) -> float:
    """A user's free robot's one ball caster's rolling radius at rest in its twin
    (``ddxval.mjcf.robot_support.ball_rolling_radius_m``), or 0."""
    robot = free_robot(scenario)
    if robot is None:
        return 0.0
    return robot_support.ball_rolling_radius_m(robot, twin_constraint(scenario))


def twin_attitude(scenario: Scenario) -> robot_support.Attitude | None:
    """How a user's free robot's pitch and roll move its inertial centre in its twin
    (``ddxval.mjcf.robot_support.attitude``), or None (a planar chassis, the built-in twin)."""
    robot = free_robot(scenario)
    return None if robot is None else robot_support.attitude(robot, twin_constraint(scenario))


def twin_pitch_compliance_rad_per_N_m(scenario: Scenario) -> float:
    """How far a user's free robot on two or more casters pitches per moment about its axle in
    its twin (``ddxval.mjcf.robot_support.pitch_compliance_rad_per_N_m``), or 0."""
    robot = free_robot(scenario)
    if robot is None:
        return 0.0
    return robot_support.pitch_compliance_rad_per_N_m(robot, twin_constraint(scenario))


def twin_roll_heave_1_N(scenario: Scenario) -> float:
    """The twin's roll heave k_h (``ddxval.mjcf.support.roll_heave_1_N``; 0 but on two casters;
    a user's robot's from its casters, ``ddxval.mjcf.robot_support.roll_heave_1_N``)."""
    if scenario.robot is not None:
        return robot_support.roll_heave_1_N(scenario.robot.robot, twin_constraint(scenario))
    return roll_heave_1_N(scenario.parameters, mujoco_options(scenario))


def twin_pitch_arm_m(scenario: Scenario) -> float:
    """How far ahead of the wheels' contact points the free twin's one caster touches the floor
    (its pitch load transfer's arm, ``ReferenceOptions.pitch_arm_m``), or 0: the planar twin
    cannot pitch, and on two casters (fore and aft of the axle) the casters share the pitch
    moment between them, the wheels on the axle carrying none of it. A user's robot's from
    its casters' stiffnesses (``ddxval.mjcf.robot_support.pitch_arm_m``; negative where they
    carry the pitch behind the axle)."""
    if scenario.robot is not None:
        return robot_support.pitch_arm_m(scenario.robot.robot, twin_constraint(scenario))
    options = mujoco_options(scenario)
    if options.variant != "free" or options.casters != 1:
        return 0.0
    return CASTER_OFFSETS_M[1][0]


def twin_noslip(scenario: Scenario) -> bool:
    """Whether the twin's noslip makes its friction rows hard the way the reference's noslip
    law does (``ReferenceOptions.noslip``): noslip on, on the planar chassis (where the noslip
    law models it; the free chassis' is not)."""
    options = mujoco_options(scenario)
    return options.noslip_iterations > 0 and options.variant == "planar"


def with_twin_soft_default(scenario: Scenario, soft_given: bool) -> Scenario:
    """A soft-law reference without its own ``soft`` settings (``soft_given`` false) takes the
    twin's constraint; any other scenario is returned as it is."""
    options = scenario.options.get(REFERENCE)
    if not isinstance(options, ReferenceOptions) or options.contact_law != "soft":
        return scenario
    if soft_given:
        return scenario
    return scenario.with_options(REFERENCE, replace(options, soft=twin_constraint(scenario)))


def with_matched_soft_law(
    scenario: Scenario,
    effects: tuple[SoftEffect, ...] = SOFT_EFFECTS,
    *,
    rtol: float | None = None,
    atol: float | None = None,
    support: WheelSupport | None = None,
    roll: tuple[float, float] | None = None,
    cm_offset_m: float | None = None,
    yaw_inertia_kg_m2: float = 0.0,
    sink_lag_s: float = 0.0,
    lever_rate: bool = True,
    load_following_creep: bool = False,
    pitch_arm_m: float = 0.0,
    roll_lateral_force: bool = False,
    roll_heave_1_N: float = 0.0,
    contact_offsets_m: tuple[float, ...] | None = None,
    noslip: bool = False,
) -> Scenario:
    """The scenario with the reference on the soft law matched to its MuJoCo options (and,
    given a ``support``, to how the twin's wheels rest on the floor: ``twin_support``; given
    ``roll`` (h, I_spin) too, to its roll load transfer: ``twin_roll_transfer``; given
    ``cm_offset_m``, to where its centre of mass sits: ``twin_cm_offset_m``, and given
    ``yaw_inertia_kg_m2``, to its yaw inertia about it there: ``twin_yaw_inertia_kg_m2``; given
    ``sink_lag_s``, to how its sinks follow their loads: ``twin_sink_lag_s``, without
    ``lever_rate`` to its contact inertia's J qacc, which has no lever rate, and with
    ``load_following_creep`` to its regularisers, which follow each wheel's sink; given
    ``pitch_arm_m``, to its pitch load transfer: ``twin_pitch_arm_m``; with
    ``roll_lateral_force``, to its roll transfer's whole lateral ground force; given
    ``roll_heave_1_N``, to its roll heave: ``twin_roll_heave_1_N``; given
    ``contact_offsets_m``, to its wheels' contact points: ``twin_contact_offsets_m``; with
    ``noslip``, its friction rows hard, as its converged noslip makes them: ``twin_noslip``)."""
    options = reference_options(scenario)
    if support is not None:
        lever, spin = (0.0, 0.0) if roll is None else roll
        options = replace(options, contact_law="soft", soft_effects=effects,
                          wheel_load_N=support.normal_load_N,
                          wheel_inverse_inertia_1_kg=support.inverse_inertia_1_kg,
                          roll_lever_m=lever, wheel_spin_inertia_kg_m2=spin,
                          sink_lag_s=sink_lag_s, lever_rate=lever_rate,
                          load_following_creep=load_following_creep,
                          pitch_arm_m=pitch_arm_m,
                          roll_lateral_force=roll_lateral_force,
                          roll_heave_1_N=roll_heave_1_N)  # fmt: skip
    if cm_offset_m is not None:
        options = replace(options, cm_ahead_of_axle_m=cm_offset_m)
    if yaw_inertia_kg_m2:
        options = replace(options, yaw_inertia_kg_m2=yaw_inertia_kg_m2)
    aligned: ReferenceOptions = replace(
        options,
        contact_law="soft",
        soft=twin_constraint(scenario),
        soft_effects=effects,
        contact_offsets_m=contact_offsets_m or options.contact_offsets_m,
        noslip=noslip,
        rtol=options.rtol if rtol is None else rtol,
        atol=options.atol if atol is None else atol,
    )
    return scenario.with_options(REFERENCE, aligned)
