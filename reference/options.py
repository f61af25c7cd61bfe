"""The bond-graph reference's options: its wheel-ground contact law and its solver."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, get_args

from bgmodel.simulate import SOLVERS, JacobianSource
from ddxval.errors import ParameterError
from ddxval.scenario import check_one_of, check_positive
from ddxval.soft_contact import SoftConstraint, WheelSupport

ContactLaw = Literal["paper", "coulomb", "rigid", "soft"]
CONTACT_LAWS: tuple[str, ...] = get_args(ContactLaw)
SoftEffect = Literal[
    "rolling_radius", "side_slip", "contact_inertia", "friction_cone", "normal_dynamics"
]
SOFT_EFFECTS: tuple[str, ...] = get_args(SoftEffect)
"""What the ``soft`` law adds to its linear creep, in the order the error budget adds them."""
CONE_EFFECTS: tuple[str, ...] = ("friction_cone", "normal_dynamics")
"""The effects simulated by the numerical cone law (``reference.cone``), not the graph."""
EFFECT_NEEDS: dict[str, tuple[str, ...]] = {
    "contact_inertia": ("side_slip",),
    "friction_cone": ("rolling_radius", "side_slip", "contact_inertia"),
    "normal_dynamics": ("friction_cone",),
}
"""Effects that only exist on top of others."""
METHODS: tuple[str, ...] = tuple(SOLVERS)
"""The ``solve_ivp`` methods the reference takes (scipy's solvers, ``bgmodel.simulate``)."""
JACOBIANS: tuple[str, ...] = get_args(JacobianSource)
"""Where an implicit method's Jacobian comes from (``bgmodel.simulate``'s ``jacobian``)."""


def _given(value: object) -> bool:
    """Whether a support field is set (anything but the number 0, which means "planar")."""
    return isinstance(value, bool) or value != 0.0


@dataclass(frozen=True)
class ReferenceOptions:
    """How the bond-graph reference simulates a scenario.

    Attributes:
        contact_law: wheel-ground law. ``paper``: linear damper F = S*slip with the paper's
            S = mu*m*g/2 read as N s/m (an implied 1 m/s velocity scale). ``coulomb``:
            F = mu*N*tanh(slip/slip_scale_m_s). ``rigid``: no slip (derivative causality).
            ``soft``: MuJoCo's soft contact (``ddxval.reference.robot``), from ``soft``'s settings.
        slip_scale_m_s: the coulomb law's regularising velocity v_s.
        soft: the MuJoCo constraint settings the ``soft`` law reproduces (its cone too: on the
            pyramidal every coefficient is the pyramid's, ``ddxval.soft_contact``).
        soft_effects: what the ``soft`` law models beyond linear longitudinal creep, a subset
            of ``SOFT_EFFECTS`` (``EFFECT_NEEDS`` says which need which). ``friction_cone``:
            MuJoCo's cone, elliptic or pyramidal, couples each wheel's normal and friction
            rows (the chassis height held at the rest sink); ``normal_dynamics``: the
            chassis' height moves, the wheels may leave the floor, and MuJoCo's chatter is its
            sliding mode (``reference.cone``).
        bounce_speed_m_s: the cone law with normal dynamics enters the sliding mode when a
            contact reaches the floor's surface slower than this (shorter flights are a Zeno
            accumulation the sliding mode stands for).
        method: a ``scipy.integrate.solve_ivp`` method name.
        rtol, atol: solver tolerances.
        jacobian: an implicit method's Jacobian, one of ``JACOBIANS``: ``analytic`` (the
            graph's equations differentiated and compiled; identical wheels keep identical
            Jacobian rows, so a symmetric run stays symmetric to round-off) or ``estimated``
            (the solver's own finite differences: no symbolic work, cheaper for a model solved
            once, its run symmetric only to the solver's tolerance; the budget's re-simulations).
            The graph's laws only: the cone law has its own solver.
        wheel_load_N, wheel_inverse_inertia_1_kg: how each wheel rests on the floor in the
            twin the ``soft`` law reproduces, where it is not the planar twin's (m g / 2 and
            A = 1/m + l^2 / (3 Iz)): each wheel's normal load at rest, which sets its sink (its
            rolling radius r - s/2, the impedance d(s)), and MuJoCo's A of its contact, which
            with d sets the regularisers R = (1 - d)/d A (creep B/R_f, contact mass 1/R_f). Both
            0 (the default): the planar twin's; both > 0: the free chassis on casters
            (``ddxval.mjcf.support``), or a user's robot (``ddxval.mjcf.robot_support``), for
            the graph's effects only (the cone law models the planar chassis). The ``paper``
            and ``coulomb`` laws take ``wheel_load_N`` as each wheel's N (else m g / 2).
        roll_lever_m, wheel_spin_inertia_kg_m2: the roll load transfer of a chassis that can
            roll (the free twin; 0, the default: none, the planar twin cannot roll). Turning,
            the centripetal force m v omega acts at the contact points, ``roll_lever_m`` below
            the centre of mass, and the spinning wheels' gyroscopic torque
            I_spin (w1 + w2) omega adds to its moment: only the wheels resist roll, so the outer
            wheel carries dN / 2 more and the inner dN / 2 less, dN = (m h v + I_spin (w1 + w2))
            omega / l, and each wheel's rolling radius follows its own load (needs a wheel
            support and the rolling radius effect).
        sink_lag_s: how long each wheel's sink, and with it its rolling radius, takes to follow
            its load under the roll transfer (0, the default: at once, the static sink). MuJoCo's
            normal row damps the sink's rate, N = G(s)/A + (B/R_n) ds/dt, so the sink lags its
            load by tau_n = B / (R_n dN/ds) (``ddxval.soft_contact.sink_lag_s``); needs a roll
            transfer.
        lever_rate: whether the contact inertia also resists the lever's rate: m_c d(rho w)/dt,
            as the graph differentiates the slip rho w - v (True, the default), or m_c rho dw/dt
            alone, MuJoCo's J qacc (J-dot v omitted; False needs a sink lag, whose rate is a
            function of the state, and the contact inertia effect).
        load_following_creep: whether each wheel's creep B/R_f and contact mass 1/R_f follow
            its current (lagged) load (True), as MuJoCo's regularisers R = (1 - d)/d A do, d
            being the impedance at the contact's current sink, or stay at the rest load's
            (False, the default). Each wheel's friction rows then scale by
            R(s_0) / R(s(N_0 + q)), q the lagged load change of the sink lag
            (``ddxval.soft_contact.creep_load_coefficients``); needs a sink lag, whose rate is
            a function of the state (the contact mass' own rate is taken back, as MuJoCo's
            force (aref - J qacc) / R has none).
        roll_heave_1_N: each wheel's load k_h dN^2 more under a roll transfer dN, 1/N (0, the
            default: none): on four contacts the wheels' curved sinks lift the chassis and take
            load back from the casters (``ddxval.mjcf.support.roll_heave_1_N``); needs a roll
            transfer.
        pitch_arm_m: the pitch load transfer's arm x_k, how far the caster's contact point sits
            ahead of the wheels' (behind them: negative; the free twin on one caster; 0, the
            default: none). The
            caster, the one contact off the axle, takes the pitch moment: accelerating along
            its heading (a_x, F1 + F2 = m a_x the ground's whole longitudinal force), the
            chassis' inertial force at the centre of mass, ``roll_lever_m`` above the contact
            points, and the rate of the wheels' spin angular momentum I_spin (dw1/dt + dw2/dt)
            move load between the caster and the wheels: each wheel carries
            (h (F1 + F2) + I_spin (dw1/dt + dw2/dt)) / (2 x_k) more (needs a sink lag: the load
            then reaches the lever through a state's rate, which may hold accelerations).
        roll_lateral_force: whether the roll transfer takes its lateral ground force from the
            wheels' lateral rows themselves (True) or as the state function k_u u (False, the
            default), which is exact only with the centre of mass on the axle: d ahead, the
            ground force is m times the centre of mass' lateral acceleration, which carries
            d theta_ddot more (needs a sink lag, side-slip, contact inertia and the
            load-following creep, whose transformer carries each wheel's whole lateral force).
        contact_offsets_m: the soft law's contact points on each wheel, by their lateral
            offsets from the wheel's centre plane along the axle (outwards positive, mirrored
            on the right wheel), m: one point at 0, the default, is the sphere's (and the
            paper's) point contact. Several points, at one depth below the wheel's centre (a
            cylinder's or a capsule's two ends of its line contact, +-w/2:
            ``ddxval.mjcf.contact_points``), share the wheel's load equally at rest, each
            sunk by its share (``ddxval.soft_contact.soft_contact``'s ``points``), with its own
            creep and contact inertia rows, its lever l + offset to the chassis' yaw (a
            turning wheel's points slide forward and back by +-offset omega: the scrub) and
            its own lateral row; on a free chassis (a wheel support) the roll loads and sinks
            each by its own place (``reference.robot``). Needs the soft law; a single point
            sits at 0.
        cm_ahead_of_axle_m: where the robot's centre of mass sits ahead of the axle midpoint
            (0, the default: on it, as in the paper; the free twin on one caster needs it
            ahead). The graph's chassis then carries its lateral inertia at the centre of mass
            (``reference.robot.chassis``) and x, y are the centre of mass'; not with the cone
            law.
        yaw_inertia_kg_m2: the robot's yaw inertia about its centre of mass, kg m^2, where it
            is not the parameters' Iz (0, the default: it is): a free chassis pitched at rest
            carries its centre of mass and its own inertia turned with it, about the axle,
            while its wheels stay where they are.
        caster_rolling_masses_kg, caster_centres_ahead_m: the robot's ball casters, each as
            its ball's rolling mass I_b / r_b^2 (kg) and how far ahead of the axle its centre
            sits (m), in the same order (none, the default: the paper's frictionless casters).
            A ball rolling on the floor resists its centre's acceleration as that mass would
            there, with no weight (``reference.casters``): the chassis' inertia, not its load.
        ball_creep: whether each ball caster's contact creeps as MuJoCo's soft friction rows
            let it (``reference.casters``): its slip s lags the rows' omitted J-dot v at their
            damping B, and the floor pushes the ball by its rolling mass times the slip's rate
            more (the soft law's side-slip, with ball casters).
        ball_rolling_radius_m: on one caster that is a ball (one rolling mass, the attitude's
            caster arm and sink coefficients given), its rolling radius at rest r_b - s_b/2, m
            (0, the default: its rolling mass stays as it rests): MuJoCo puts the ball's
            contact point half-way into its sink, which follows the caster's load, so its
            rolling mass I_b / (r_b - s_b/2)^2 moves with the pitch load transfer
            (``reference.casters.ball_load``; with the ball's creep).
        attitude: whether the free chassis' pitch and roll on its contacts' sinks move its
            inertial centre over the axle (``reference.attitude``; needs a sink lag and
            side-slip): sideways by -L psi in its roll psi, and on one caster ahead by L dphi
            in its pitch dphi, L = ``cm_height_m``.
        cm_height_m: L, the inertial centre's height above the axle, m (the chassis pitched
            at rest: z cos(phi) - x sin(phi)).
        caster_arm_m, caster_sink_slope_m_per_N, caster_sink_curve_m_per_N2: on one caster,
            how its sink moves the pitch (a_c = ds_c/dphi, m) and follows its load (its slope
            s'_c and half curvature s''_c at rest; ``reference.attitude``); 0: no pitch.
        caster_pitch_compliance_rad_per_N_m: on two or more casters (the wheels' loads
            carrying none of the pitch: no caster arm), how far the chassis pitches nose down
            per moment about the axle, rad/(N m) (0: it does not pitch); the acceleration's
            moment P = h (F1 + F2) + I_spin (dw1/dt + dw2/dt) (h = ``roll_lever_m``, I_spin =
            ``wheel_spin_inertia_kg_m2``) pitches it nose up by this times P, through the
            sink's lag (``reference.attitude``).
        attitude_rates: whether the attitude's pitch and roll rates act as in a rigid chassis
            on its wheels (``reference.attitude_rates``; with the attitude): the inertial
            centre's own motion over the axle, the wheels' spin momentum tilted with the roll
            (``wheel_spin_inertia_kg_m2``), the wheel joints' damping and actuators on the
            joint's rate (the wheel's less the pitch rate), each contact point sliding across
            as the chassis rolls.
        torsional_friction_m, rolling_friction_m: the soft law's torsional and rolling rows
            (0, the default: none), MuJoCo's contact friction mu_s and mu_r of a condim-4 and a
            condim-6 contact (``ddxval.rotational_friction``): the torsional row resists each
            wheel's turning about the floor's normal, the chassis' yaw rate, the rolling row its
            spin, each a sliding row of lever mu_j / mu (creep c and contact mass m_c times the
            lever squared inside the cone; with the cone law its torque shares the elliptic cone
            with the wheel's sliding friction, sum (f_j / mu_j)^2 <= f_n^2). Only on the soft
            law of the planar chassis (no wheel support).
        noslip: whether the soft law's friction rows are hard, as MuJoCo's noslip sweeps make
            them once converged (``ddxval.noslip``): R_f = 0, so that every row holds
            J qacc = -B J v (J-dot v omitted) and each contact point's sliding is a state,
            d slip/dt = -B slip - u theta_dot, du/dt = -B u - v theta_dot, the rows' forces
            whatever that needs (``reference.noslip_rows``; needs the soft law with side-slip and
            contact inertia on the planar chassis, without the cone law's effects).
    """

    contact_law: ContactLaw = "paper"
    slip_scale_m_s: float = 0.01
    soft: SoftConstraint = field(default_factory=SoftConstraint)
    soft_effects: tuple[SoftEffect, ...] = SOFT_EFFECTS
    bounce_speed_m_s: float = 1e-4
    method: str = "LSODA"
    rtol: float = 1e-8
    atol: float = 1e-10
    jacobian: str = "analytic"
    wheel_load_N: float = 0.0
    wheel_inverse_inertia_1_kg: float = 0.0
    roll_lever_m: float = 0.0
    wheel_spin_inertia_kg_m2: float = 0.0
    sink_lag_s: float = 0.0
    lever_rate: bool = True
    cm_ahead_of_axle_m: float = 0.0
    yaw_inertia_kg_m2: float = 0.0
    caster_rolling_masses_kg: tuple[float, ...] = ()
    caster_centres_ahead_m: tuple[float, ...] = ()
    ball_creep: bool = False
    ball_rolling_radius_m: float = 0.0
    attitude: bool = False
    cm_height_m: float = 0.0
    caster_arm_m: float = 0.0
    caster_sink_slope_m_per_N: float = 0.0
    caster_sink_curve_m_per_N2: float = 0.0
    caster_pitch_compliance_rad_per_N_m: float = 0.0
    attitude_rates: bool = False
    load_following_creep: bool = False
    roll_heave_1_N: float = 0.0
    pitch_arm_m: float = 0.0
    roll_lateral_force: bool = False
    contact_offsets_m: tuple[float, ...] = (0.0,)
    torsional_friction_m: float = 0.0
    rolling_friction_m: float = 0.0
    noslip: bool = False

    def __post_init__(self) -> None:
        where = "reference options"
        check_one_of(where, "contact_law", self.contact_law, CONTACT_LAWS)
        check_one_of(where, "method", self.method, METHODS)
        check_one_of(where, "jacobian", self.jacobian, JACOBIANS)
        for name in ("slip_scale_m_s", "bounce_speed_m_s", "rtol", "atol"):
            check_positive(where, name, getattr(self, name))
        if not isinstance(self.soft, SoftConstraint):
            raise ParameterError("soft", self.soft, "a SoftConstraint", where)
        effects = tuple(self.soft_effects)
        for effect in effects:
            check_one_of(where, "soft_effects", effect, SOFT_EFFECTS)
        if len(set(effects)) != len(effects):
            raise ParameterError("soft_effects", effects, "each effect at most once", where)
        for effect, needs in EFFECT_NEEDS.items():
            if effect in effects and not set(needs) <= set(effects):
                raise ParameterError(
                    "soft_effects", effects, f"{effect} only together with {', '.join(needs)}",
                    where,
                )  # fmt: skip
        ordered = tuple(e for e in SOFT_EFFECTS if e in effects)
        object.__setattr__(self, "soft_effects", ordered)
        self._check_support(where)
        self._check_roll(where)
        self._check_lag(where)
        self._check_offset(where)
        self._check_casters(where)
        self._check_attitude(where)
        self._check_points(where)
        self._check_rotational(where)
        rotational = self.torsional_friction_m or self.rolling_friction_m
        if self.contact_offsets_m != (0.0,) and rotational:
            raise ParameterError("contact_offsets_m", self.contact_offsets_m, "(0.0,) with "
                                 "torsional or rolling friction (a one-point wheel's rows)", where)
        self._check_noslip(where)

    def _check_points(self, where: str) -> None:
        """One or more finite offsets (a single point at 0); several only on the soft law's
        planar chassis."""
        name, offsets = "contact_offsets_m", self.contact_offsets_m
        allowed = "an array of one or more finite numbers, m"
        if not isinstance(offsets, (tuple, list)) or not offsets or not all(
            isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
            for x in offsets
        ):
            raise ParameterError(name, offsets, allowed, where)
        offsets = tuple(float(x) for x in offsets)
        object.__setattr__(self, name, offsets)
        if offsets == (0.0,):
            return
        if len(offsets) == 1:
            raise ParameterError(name, offsets, "a single point at 0 (the wheel's centre plane)",
                                 where)  # fmt: skip
        if self.contact_law != "soft":
            raise ParameterError(name, offsets, "(0.0,) unless contact_law = soft", where)

    @property
    def points_per_wheel(self) -> int:
        """How many contact points each wheel has (``contact_offsets_m``)."""
        return len(self.contact_offsets_m)

    def _check_rotational(self, where: str) -> None:
        """Torsional and rolling friction finite and >= 0, other than 0 only on the soft law
        of the planar chassis."""
        for name in ("torsional_friction_m", "rolling_friction_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
                math.isfinite(value) and value >= 0.0
            ):
                raise ParameterError(name, value, "a finite number >= 0, m", where)
            if value == 0.0:
                continue
            if self.contact_law != "soft":
                raise ParameterError(name, value, "0 unless contact_law = soft", where)
            if self.wheel_support is not None:
                allowed = "0 with a wheel support (the rows are the planar chassis')"
                raise ParameterError(name, value, allowed, where)
            object.__setattr__(self, name, float(value))

    def _check_noslip(self, where: str) -> None:
        """noslip only on the soft law with side-slip and contact inertia, without the cone law's
        effects, on the planar chassis (no wheel support, centre of mass on the axle)."""
        if not isinstance(self.noslip, bool):
            raise ParameterError("noslip", self.noslip, "true or false", where)
        if not self.noslip:
            return
        effects = set(self.soft_effects)
        allowed = ("false unless contact_law = soft with side_slip and contact_inertia, "
                   "without friction_cone, on the planar chassis, one contact point per wheel "
                   "without rotational rows")  # fmt: skip
        one_point = self.contact_offsets_m == (0.0,) and not (
            self.torsional_friction_m or self.rolling_friction_m)
        if (self.contact_law != "soft" or not {"side_slip", "contact_inertia"} <= effects
                or effects & set(CONE_EFFECTS) or self.wheel_support is not None
                or self.cm_offset or not one_point):  # fmt: skip
            raise ParameterError("noslip", self.noslip, allowed, where)

    def _check_lag(self, where: str) -> None:
        """A sink lag >= 0 only with a roll transfer; the lever's rate dropped, and the creep
        following the load, only with a lag (the first also with the contact inertia)."""
        lag = self.sink_lag_s
        if lag != 0.0 or isinstance(lag, bool):
            check_positive(where, "sink_lag_s", lag)
            if not self.roll_transfer:
                raise ParameterError("sink_lag_s", lag, "0 without a roll transfer", where)
        if not isinstance(self.lever_rate, bool):
            raise ParameterError("lever_rate", self.lever_rate, "true or false", where)
        if not self.lever_rate and (lag == 0.0 or "contact_inertia" not in self.soft_effects):
            allowed = "true unless a sink lag is given and contact_inertia is an effect"
            raise ParameterError("lever_rate", self.lever_rate, allowed, where)
        following = self.load_following_creep
        if not isinstance(following, bool):
            raise ParameterError("load_following_creep", following, "true or false", where)
        if following and lag == 0.0:
            allowed = "false unless a sink lag is given"
            raise ParameterError("load_following_creep", following, allowed, where)
        heave = self.roll_heave_1_N
        if isinstance(heave, bool) or not isinstance(heave, (int, float)) or not math.isfinite(
            heave
        ):
            raise ParameterError("roll_heave_1_N", heave, "a finite number, 1/N", where)
        if heave != 0.0 and not self.roll_transfer:
            raise ParameterError("roll_heave_1_N", heave, "0 without a roll transfer", where)
        arm = self.pitch_arm_m
        if arm != 0.0 or isinstance(arm, bool):
            if not isinstance(arm, (int, float)) or not math.isfinite(arm):
                raise ParameterError("pitch_arm_m", arm, "a finite number, m", where)
            if lag == 0.0:
                raise ParameterError("pitch_arm_m", arm, "0 unless a sink lag is given", where)
        lateral = self.roll_lateral_force
        if not isinstance(lateral, bool):
            raise ParameterError("roll_lateral_force", lateral, "true or false", where)
        if lateral and not following:
            allowed = "false unless the load-following creep is on"
            raise ParameterError("roll_lateral_force", lateral, allowed, where)

    def _check_offset(self, where: str) -> None:
        """A finite centre-of-mass offset, off the axle only without the cone law; a yaw
        inertia 0 or finite and positive."""
        offset = self.cm_ahead_of_axle_m
        if isinstance(offset, bool) or not isinstance(offset, (int, float)):
            raise ParameterError("cm_ahead_of_axle_m", offset, "a finite number, m", where)
        if not math.isfinite(offset):
            raise ParameterError("cm_ahead_of_axle_m", offset, "a finite number, m", where)
        if offset != 0.0 and self.contact_law == "soft" and "friction_cone" in self.soft_effects:
            allowed = "0 with the cone law (it models the paper's chassis)"
            raise ParameterError("cm_ahead_of_axle_m", offset, allowed, where)
        inertia = self.yaw_inertia_kg_m2
        if (isinstance(inertia, bool) or not isinstance(inertia, (int, float))
                or not math.isfinite(inertia) or inertia < 0.0):  # fmt: skip
            allowed = "0 (the parameters' Iz) or a finite yaw inertia > 0, kg m^2"
            raise ParameterError("yaw_inertia_kg_m2", inertia, allowed, where)

    def _check_casters(self, where: str) -> None:
        """As many ball casters' positions as rolling masses, each mass > 0 and position
        finite; only with a wheel support, not with the cone law (it models the paper's
        chassis); their creep only with them, on the soft law with side-slip."""
        masses, centres = self.caster_rolling_masses_kg, self.caster_centres_ahead_m
        for name, values in (("caster_rolling_masses_kg", masses),
                             ("caster_centres_ahead_m", centres)):  # fmt: skip
            if not isinstance(values, (tuple, list)) or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                    for x in values):  # fmt: skip
                raise ParameterError(name, values, "an array of finite numbers", where)
            object.__setattr__(self, name, tuple(float(x) for x in values))
        if any(mass <= 0.0 for mass in masses):
            raise ParameterError("caster_rolling_masses_kg", masses, "each > 0, kg", where)
        if len(centres) != len(masses):
            raise ParameterError("caster_centres_ahead_m", centres, f"{len(masses)} numbers, m "
                                 "(one per caster_rolling_masses_kg)", where)  # fmt: skip
        if masses and self.wheel_support is None:
            raise ParameterError("caster_rolling_masses_kg", masses, "none without a wheel "
                                 "support (wheel_load_N: the wheels carry the robot's "
                                 "weight, not its inertial mass)", where)  # fmt: skip
        if masses and self.contact_law == "soft" and "friction_cone" in self.soft_effects:
            raise ParameterError("caster_rolling_masses_kg", masses, "none with the cone law (it "
                                 "models the paper's chassis)", where)  # fmt: skip
        if not isinstance(self.ball_creep, bool):
            raise ParameterError("ball_creep", self.ball_creep, "true or false", where)
        if self.ball_creep and not (masses and self.contact_law == "soft"
                                    and "side_slip" in self.soft_effects):  # fmt: skip
            raise ParameterError("ball_creep", self.ball_creep, "false unless ball casters are "
                                 "given on the soft law with side_slip", where)  # fmt: skip

    def _check_attitude(self, where: str) -> None:
        """The attitude only with a sink lag and side-slip; its numbers finite, the caster's
        arm not 0 where its sink coefficients are given; a ball's rolling radius only on one
        creeping ball caster with that arm."""
        if not isinstance(self.attitude, bool):
            raise ParameterError("attitude", self.attitude, "true or false", where)
        names = ("cm_height_m", "caster_arm_m", "caster_sink_slope_m_per_N",
                 "caster_sink_curve_m_per_N2")  # fmt: skip
        for name in names:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(
                    value):  # fmt: skip
                raise ParameterError(name, value, "a finite number", where)
        if self.attitude and (self.sink_lag_s == 0.0 or "side_slip" not in self.soft_effects):
            raise ParameterError("attitude", self.attitude, "false unless a sink lag is given "
                                 "and side_slip is an effect", where)  # fmt: skip
        given = [name for name in names if getattr(self, name) != 0.0]
        if given and not self.attitude:
            raise ParameterError(given[0], getattr(self, given[0]), "0 without the attitude",
                                 where)  # fmt: skip
        if (self.caster_sink_slope_m_per_N or self.caster_sink_curve_m_per_N2) and (
                self.caster_arm_m == 0.0):  # fmt: skip
            raise ParameterError("caster_arm_m", self.caster_arm_m, "not 0 with the caster's "
                                 "sink coefficients", where)  # fmt: skip
        compliance = self.caster_pitch_compliance_rad_per_N_m
        if compliance != 0.0 or isinstance(compliance, bool):
            check_positive(where, "caster_pitch_compliance_rad_per_N_m", compliance)
            if not self.attitude or self.caster_arm_m != 0.0:
                raise ParameterError("caster_pitch_compliance_rad_per_N_m", compliance, "0 "
                                     "unless the attitude is given without a caster arm",
                                     where)  # fmt: skip
        if not isinstance(self.attitude_rates, bool):
            raise ParameterError("attitude_rates", self.attitude_rates, "true or false", where)
        if self.attitude_rates and not self.attitude:
            raise ParameterError("attitude_rates", self.attitude_rates, "false without the "
                                 "attitude", where)  # fmt: skip
        radius = self.ball_rolling_radius_m
        if (isinstance(radius, bool) or not isinstance(radius, (int, float))
                or not math.isfinite(radius) or radius < 0.0):  # fmt: skip
            raise ParameterError("ball_rolling_radius_m", radius, "0 or a finite radius > 0, m",
                                 where)  # fmt: skip
        if radius and not (self.ball_creep and len(self.caster_rolling_masses_kg) == 1
                           and self.caster_arm_m != 0.0):  # fmt: skip
            raise ParameterError("ball_rolling_radius_m", radius, "0 unless one ball caster "
                                 "creeps and the attitude has its arm (one caster)", where)

    @property
    def cm_offset(self) -> bool:
        """Whether the graph's chassis carries its inertia off the axle: its centre of mass
        ahead of it, ball casters' rolling masses (``reference.casters``), or the chassis'
        attitude moving it (``reference.attitude``)."""
        return (self.cm_ahead_of_axle_m != 0.0 or bool(self.caster_rolling_masses_kg)
                or self.attitude)  # fmt: skip

    def _check_support(self, where: str) -> None:
        """Both support fields 0, or both > 0 (on the soft law without the cone law's effects)."""
        names = ("wheel_load_N", "wheel_inverse_inertia_1_kg")
        if not any(_given(getattr(self, name)) for name in names):
            return
        for name in names:
            check_positive(where, name, getattr(self, name))
        cone = [e for e in self.soft_effects if e in CONE_EFFECTS]
        if cone and self.contact_law == "soft":
            raise ParameterError(
                "soft_effects", self.soft_effects,
                f"no {cone[0]} with a wheel support (the cone law models the planar chassis)",
                where,
            )  # fmt: skip

    def _check_roll(self, where: str) -> None:
        """No roll transfer (both 0), or a lever > 0 and a spin inertia >= 0 with a support."""
        names = ("roll_lever_m", "wheel_spin_inertia_kg_m2")
        if not any(_given(getattr(self, name)) for name in names):
            return
        check_positive(where, "roll_lever_m", self.roll_lever_m)
        spin = self.wheel_spin_inertia_kg_m2
        if spin != 0.0 or isinstance(spin, bool):
            check_positive(where, "wheel_spin_inertia_kg_m2", spin)
        if self.wheel_support is None or "rolling_radius" not in self.soft_effects:
            allowed = "0 unless a wheel support is given and rolling_radius is an effect"
            raise ParameterError("roll_lever_m", self.roll_lever_m, allowed, where)

    @property
    def roll_transfer(self) -> bool:
        """Whether the wheels' loads shift with the turn (``roll_lever_m`` > 0)."""
        return self.roll_lever_m > 0.0

    @property
    def wheel_support(self) -> WheelSupport | None:
        """The wheels' support the soft law reproduces, or None for the planar twin's."""
        if self.wheel_load_N == 0.0:
            return None
        return WheelSupport(self.wheel_load_N, self.wheel_inverse_inertia_1_kg)
