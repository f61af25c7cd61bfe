"""Hybrid systems: named modes with their own right-hand sides, left through guards or at known
times, and Filippov sliding on a switching surface.

A model whose law changes form along a run (a contact that closes and opens, friction that
sticks and slips, a ball that bounces) is a set of modes q, each a smooth system
dy/dt = f_q(t, y), joined by transitions. A transition leaves q where a guard g(t, y) crosses
zero in a given direction; it maps the state by a reset y -> y' (an impact's restitution, a
height set back onto the surface) and enters a next mode, which the transition chooses from
(t, y) (a slow impact rests where a fast one bounces). Where a mode's end is known in closed
form (a ballistic flight lands after 2 v / g) the mode carries that end time instead of a
guard, fixed at its entry. Between transitions each mode is integrated by ``solve_ivp`` with
its guards as terminal events, restarted at breakpoints where the inputs jump, and sampled
from each piece's dense output. A guard is located on its mode's own field, which an
integration step samples a little past the crossing before the root is found: each f_q must
stay defined slightly beyond its guards.

Two safeguards. A mode entered on its own guard's surface (a contact entered at the floor's
height) would return that start as a crossing; ``Guard.start_guard_s`` holds the guard on the
side before its crossing for that long after each entry. A run whose transitions pile up (a
Zeno accumulation of ever shorter flights, or a relay chattering across a surface, each
crossing sending it straight back) stops with ``ModeChangeLimitError``.

The chattering relay is what a sliding mode replaces (Filippov 1988). On a surface s(y) = 0
with normal n pointing from the side where f_on holds into the side where f_off holds, the
solution's velocity lies in the convex hull lam f_on + (1 - lam) f_off, 0 <= lam <= 1; staying
on the surface asks n . f = 0, so

    lam = -n . f_off / (n . f_on - n . f_off),

which lies in [0, 1] iff n . f_on >= 0 >= n . f_off: both fields point at the surface (it
attracts). Otherwise the surface is crossed or repels and there is no sliding mode
(``SlidingModeError``). lam is the share of time the fast chatter would spend on the f_on side.
The mode ends where n . f_on or n . f_off reaches 0 (one field turns away): a guard of the
sliding mode.

References: A. F. Filippov, Differential Equations with Discontinuous Righthand Sides
(Kluwer, 1988), for the convex combination; D. C. Karnopp, D. L. Margolis and
R. C. Rosenberg, System Dynamics (Wiley), for bond graphs whose elements switch their law.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.integrate import solve_ivp

from bgmodel.errors import ModeChangeLimitError, SimulationFailedError, SlidingModeError

Array = NDArray[np.float64]
Jump = Callable[[float, Array], tuple[str, Array]]
"""A transition: (t in s, the state where it fires) -> (the next mode, the state after the
reset map). It receives a copy of the state and may change it in place."""
MAX_MODE_CHANGES = 100_000


def to_mode(mode: str, reset: Callable[[Array], Array] | None = None) -> Jump:
    """The transition that always enters ``mode``, through ``reset`` (the identity if None)."""

    def jump(t: float, y: Array) -> tuple[str, Array]:
        return mode, y if reset is None else reset(y)

    return jump


@dataclass(frozen=True)
class Guard:
    """Where a mode ends: ``event`` crossing zero in ``direction``, then ``jump``.

    Attributes:
        event: g(t, y); the mode ends where it crosses zero.
        direction: +1 (rising through zero), -1 (falling) or 0 (either way).
        jump: the transition (reset map and next mode) when it fires.
        start_guard_s: for this long after the mode's entry the guard reads as on the side
            before its crossing (-1 rising, +1 falling), so that a mode entered on the surface
            and moving off to that side is not taken as crossing it; needs a direction.
    """

    event: Callable[[float, Array], float]
    direction: float
    jump: Jump
    start_guard_s: float = 0.0

    def __post_init__(self) -> None:
        if self.start_guard_s > 0.0 and self.direction == 0.0:
            raise ValueError("a start guard needs a direction (+1 or -1) to know its side")


@dataclass(frozen=True)
class Mode:
    """One mode: its right-hand side, its guards, and optionally an end known at its entry.

    Attributes:
        rhs: dy/dt = f(t, y).
        guards: where it ends (the first to fire).
        end: (t, y) at the entry -> (the absolute time in s it ends, the transition then).
    """

    rhs: Callable[[float, Array], ArrayLike]
    guards: Sequence[Guard] = ()
    end: Callable[[float, Array], tuple[float, Jump]] | None = None


@dataclass(frozen=True)
class HybridResult:
    """A hybrid run sampled on its output times.

    Attributes:
        t: sample times, s.
        y: states, shape (n states, n samples).
        modes: the mode at each sample (at a transition's time, the mode entered there).
        mode_changes: how many transitions fired.
        nfev: right-hand side evaluations, summed over the pieces.
        transitions: (time s, mode left, mode entered) of each transition, in order.
    """

    t: Array
    y: Array
    modes: tuple[str, ...]
    mode_changes: int
    nfev: int
    transitions: tuple[tuple[float, str, str], ...]


class _Piece(NamedTuple):
    start: float
    stop: float
    solution: Callable[[float], Array]
    mode: str


def _armed(guard: Guard, entered: float) -> Callable[[float, Array], float]:
    """The guard as a terminal ``solve_ivp`` event for a mode entered at ``entered`` s."""
    before = -1.0 if guard.direction > 0.0 else 1.0

    def event(t: float, y: Array) -> float:
        return before if t - entered < guard.start_guard_s else guard.event(t, y)

    event.terminal = True  # type: ignore[attr-defined]
    event.direction = guard.direction  # type: ignore[attr-defined]
    return event


@dataclass
class _Run:
    """The integration's state between pieces."""

    modes: Mapping[str, Mode]
    mode: str
    y: Array
    t: float
    method: str
    rtol: float
    atol: float
    limit: int
    entered: float = 0.0
    ending: tuple[float, Jump] | None = None
    nfev: int = 0
    pieces: list[_Piece] = field(default_factory=list)
    transitions: list[tuple[float, str, str]] = field(default_factory=list)

    def enter(self, mode: str, y: Array) -> None:
        """Start ``mode`` at the current time with the state ``y``."""
        if mode not in self.modes:
            raise ValueError(f"unknown mode {mode!r}: one of {', '.join(self.modes)}")
        self.mode, self.y, self.entered = mode, np.asarray(y, dtype=float), self.t
        end = self.modes[mode].end
        self.ending = None if end is None else end(self.t, y)

    def advance(self, stop: float) -> None:
        """Integrate the current mode up to ``stop``, its known end or a guard's firing."""
        mode = self.modes[self.mode]
        end = stop if self.ending is None else min(stop, self.ending[0])
        events = [_armed(guard, self.entered) for guard in mode.guards]
        solution = solve_ivp(mode.rhs, (self.t, end), self.y, method=self.method, rtol=self.rtol,
                             atol=self.atol, dense_output=True, events=events or None)  # fmt: skip
        self.nfev += solution.nfev
        if solution.status < 0:
            raise SimulationFailedError(float(solution.t[-1]), solution.message)
        self.pieces.append(_Piece(self.t, float(solution.t[-1]), solution.sol, self.mode))
        self.y = solution.y[:, -1].copy()
        self.t = float(solution.t[-1])
        if solution.status == 1:
            fired = next(k for k, times in enumerate(solution.t_events) if len(times))
            jump = mode.guards[fired].jump
        elif self.ending is not None and self.t >= self.ending[0]:
            jump = self.ending[1]
        else:
            return
        left = self.mode
        self.enter(*jump(self.t, self.y))
        self.transitions.append((self.t, left, self.mode))
        if len(self.transitions) > self.limit:
            raise ModeChangeLimitError(self.t, self.limit)


def simulate_hybrid(
    modes: Mapping[str, Mode],
    mode: str,
    y0: ArrayLike,
    t_span: tuple[float, float],
    t_eval: ArrayLike,
    *,
    breakpoints: Sequence[float] = (),
    method: str = "RK45",
    rtol: float = 1e-6,
    atol: float = 1e-9,
    max_mode_changes: int = MAX_MODE_CHANGES,
) -> HybridResult:
    """Integrate a hybrid system from ``mode`` and ``y0`` at t_span[0] over ``t_span`` (s).

    Args:
        modes: the modes by name.
        mode: the mode at the start (its start guards and known end count from t_span[0]).
        y0: the state at the start.
        t_eval: the sample times, s, nondecreasing, within ``t_span``.
        breakpoints: times where the inputs jump; each mode's solve restarts there.
        method, rtol, atol: passed to ``solve_ivp``.
        max_mode_changes: more transitions than this raise ``ModeChangeLimitError``.

    Raises:
        SimulationFailedError: a piece's solve failed.
        ModeChangeLimitError: too many transitions.
    """
    t0, t_end = float(t_span[0]), float(t_span[1])
    times = np.asarray(t_eval, dtype=float)
    if times.size and (times[0] < t0 or times[-1] > t_end or np.any(np.diff(times) < 0.0)):
        raise ValueError(f"t_eval must be nondecreasing within t_span = ({t0}, {t_end})")
    run = _Run(modes, mode, np.array(y0, dtype=float), t0, method, rtol, atol, max_mode_changes)
    run.enter(mode, run.y)
    for stop in sorted({float(b) for b in breakpoints if t0 < b < t_end} | {t_end}):
        while run.t < stop:
            run.advance(stop)
    y, sampled = _sampled(run.pieces, times, run.y.size)
    return HybridResult(times, y, sampled, len(run.transitions), run.nfev,
                        tuple(run.transitions))  # fmt: skip


def _sampled(pieces: list[_Piece], times: Array, n: int) -> tuple[Array, tuple[str, ...]]:
    """States and modes at the sample times from each piece's dense output; a sample at a
    transition's time belongs to the piece that starts there."""
    y = np.empty((n, times.size))
    modes: list[str] = []
    index = 0
    for number, piece in enumerate(pieces):
        last = number == len(pieces) - 1
        while index < times.size and (times[index] < piece.stop
                                      or (last and times[index] <= piece.stop)):  # fmt: skip
            y[:, index] = piece.solution(times[index])
            modes.append(piece.mode)
            index += 1
    return y, tuple(modes)


def filippov_sliding(
    f_on: ArrayLike,
    f_off: ArrayLike,
    normal_on: float,
    normal_off: float,
    *,
    beyond_exit: bool = False,
) -> tuple[Array, float]:
    """The sliding mode's field lam f_on + (1 - lam) f_off on a surface, and lam.

    Args:
        f_on, f_off: the two fields (derivatives, or accelerations) on either side.
        normal_on, normal_off: n . f_on and n . f_off, with n the surface's normal pointing
            from the side of f_on into the side of f_off.
        beyond_exit: also continue the combination where the surface no longer attracts
            (lam outside [0, 1]): the mode's own field past its exit guard, where an
            integration step samples it before the exit is located.

    Raises:
        SlidingModeError: the surface does not attract (n . f_on >= 0 >= n . f_off fails), or
            both fields are tangent to it (lam is undefined).
    """
    if not beyond_exit and not normal_on >= 0.0 >= normal_off:
        raise SlidingModeError(
            f"the surface does not attract: n . f_on = {normal_on:.6g} and n . f_off = "
            f"{normal_off:.6g} (n from the side of f_on into that of f_off) must be >= 0 and "
            "<= 0; the fields cross it or leave it"
        )
    denominator = normal_on - normal_off
    if denominator == 0.0:
        raise SlidingModeError("both fields are tangent to the surface: lam is undefined")
    share = -normal_off / denominator
    on, off = np.asarray(f_on, dtype=float), np.asarray(f_off, dtype=float)
    return share * on + (1.0 - share) * off, share


__all__ = [
    "MAX_MODE_CHANGES",
    "Guard",
    "HybridResult",
    "Jump",
    "Mode",
    "filippov_sliding",
    "simulate_hybrid",
    "to_mode",
]
