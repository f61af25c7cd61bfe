"""The common, typed result both simulators return: one robot trajectory on a time grid.

Conventions (shared by the bond-graph reference and the MuJoCo twin):
- wheel 1 is the left wheel, wheel 2 the right; theta is measured anticlockwise from +x, so a
  faster right wheel turns the robot anticlockwise (theta_dot > 0);
- ``v`` is the chassis forward speed along its heading, ``theta_dot`` its yaw rate;
- ``F1``, ``F2`` are the longitudinal forces the ground exerts on each wheel, forward positive
  (they drive the chassis: m dv/dt = F1 + F2 in the paper's model);
- ``slip1``, ``slip2`` are r*w - (forward speed of that wheel's centre), m/s, with the nominal r;
- ``N1``, ``N2`` are the normal loads on the wheels.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

Array = NDArray[np.float64]

SERIES: dict[str, str] = {
    "x": "m",
    "y": "m",
    "theta": "rad",
    "v": "m/s",
    "theta_dot": "rad/s",
    "w1": "rad/s",
    "w2": "rad/s",
    "i1": "A",
    "i2": "A",
    "F1": "N",
    "F2": "N",
    "slip1": "m/s",
    "slip2": "m/s",
    "N1": "N",
    "N2": "N",
}
"""Every time series of a ``Trajectory`` with its SI unit."""


@dataclass(frozen=True)
class Trajectory:
    """A robot trajectory: every series has shape (n_samples,), aligned with ``t``.

    Attributes:
        simulator: which simulator produced it (e.g. ``"bgmodel"``, ``"mujoco"``).
        scenario: the scenario's name.
        t: sample times, s, strictly increasing.
        x, y: centre-of-mass position in the inertial frame, m.
        theta: heading, rad, continuous (not wrapped).
        v: forward speed, m/s.  theta_dot: yaw rate, rad/s.
        w1, w2: wheel angular speeds, rad/s.  i1, i2: motor currents, A.
        F1, F2: longitudinal ground forces on the wheels, N.  slip1, slip2: slip velocities, m/s.
        N1, N2: wheel normal loads, N.
        extras: simulator-specific series (same shape), e.g. MuJoCo's contact sink depth.
        info: solver facts worth reporting (steps, function evaluations, wall time...).
    """

    simulator: str
    scenario: str
    t: Array
    x: Array
    y: Array
    theta: Array
    v: Array
    theta_dot: Array
    w1: Array
    w2: Array
    i1: Array
    i2: Array
    F1: Array
    F2: Array
    slip1: Array
    slip2: Array
    N1: Array
    N2: Array
    extras: dict[str, Array] = field(default_factory=dict)
    info: dict[str, float | int | str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"Trajectory.t must be 1-D with >= 2 samples, got shape {t.shape}")
        if not np.all(np.diff(t) > 0):
            raise ValueError("Trajectory.t must be strictly increasing")
        object.__setattr__(self, "t", t)
        for name in SERIES:
            object.__setattr__(self, name, self._checked(name, getattr(self, name)))
        extras = {name: self._checked(name, values) for name, values in self.extras.items()}
        object.__setattr__(self, "extras", extras)

    def _checked(self, name: str, values: ArrayLike) -> Array:
        array = np.asarray(values, dtype=float)
        if array.shape != self.t.shape:
            raise ValueError(f"Trajectory.{name} has shape {array.shape}, expected {self.t.shape}")
        return array

    def series(self, name: str) -> Array:
        """A series by name, from the standard set or the extras."""
        if name in SERIES:
            return getattr(self, name)
        return self.extras[name]

    def resample(self, t_new: ArrayLike) -> Trajectory:
        """Linear interpolation of every series onto ``t_new`` (inside [t[0], t[-1]])."""
        t_new = np.asarray(t_new, dtype=float)
        if t_new[0] < self.t[0] - 1e-12 or t_new[-1] > self.t[-1] + 1e-12:
            raise ValueError(
                f"resample times [{t_new[0]}, {t_new[-1]}] leave [{self.t[0]}, {self.t[-1]}]"
            )
        moved = {name: np.interp(t_new, self.t, getattr(self, name)) for name in SERIES}
        extras = {name: np.interp(t_new, self.t, values) for name, values in self.extras.items()}
        return dataclasses.replace(self, t=t_new, extras=extras, **moved)

    @property
    def path_length_m(self) -> float:
        """Length of the centre-of-mass path, m."""
        return float(np.sum(np.hypot(np.diff(self.x), np.diff(self.y))))

    @property
    def final_position_m(self) -> Array:
        """The centre of mass at the last sample, (x, y), m."""
        return np.array([self.x[-1], self.y[-1]])


def combine(
    trajectories: Sequence[Trajectory],
    weights: Sequence[float],
    *,
    simulator: str,
    info: dict[str, float | int | str] | None = None,
) -> Trajectory:
    """The trajectory sum_k weights[k] * trajectories[k], series by series (extras included).

    All trajectories must share one time grid and one set of extras; used for Richardson
    extrapolation, where the weights sum to 1.
    """
    if not trajectories or len(trajectories) != len(weights):
        raise ValueError("combine needs one weight per trajectory, at least one of each")
    first = trajectories[0]
    for other in trajectories[1:]:
        if other.t.shape != first.t.shape or not np.array_equal(other.t, first.t):
            raise ValueError("combine needs trajectories on one time grid")
        if set(other.extras) != set(first.extras):
            raise ValueError("combine needs trajectories with the same extras")

    def mix(series: Sequence[Array]) -> Array:
        return sum((w * s for w, s in zip(weights, series, strict=True)), np.zeros_like(first.t))

    series = {name: mix([tr.series(name) for tr in trajectories]) for name in SERIES}
    extras = {name: mix([tr.extras[name] for tr in trajectories]) for name in first.extras}
    return Trajectory(
        simulator=simulator,
        scenario=first.scenario,
        t=first.t,
        extras=extras,
        info=dict(info or {}),
        **series,
    )
