"""Divergence metrics between two trajectories of the same scenario, on a common time grid.

Every metric is one ``Metric`` record in ``METRICS``: its key, unit, meaning, how it is computed
from a prepared ``Pair`` of trajectories, and when it does not apply (with the reason). Adding a
metric is adding one record.

``divergence(a, b)`` is generic: the suite calls it on (reference, other simulator) for the model
divergence, and on (a simulator, its converged estimate) for that simulator's own numerical
uncertainty. By convention ``a`` is the reference; when both share one time grid every metric is
nevertheless symmetric in ``a`` and ``b``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ddxval.parameters import PAPER_PARAMETERS
from ddxval.trajectory import Array, Trajectory

FRECHET_POINTS = 2000
"""Points per path for the Frechet distances (see ``frechet_distances_m``): about 0.1 s a pair."""
MIN_PATH_LENGTH_M = 0.1
"""Below this path length (two wheel diameters) a drift per path length means nothing."""


def common_grid(a: Trajectory, b: Trajectory) -> tuple[Trajectory, Trajectory]:
    """Both trajectories on ``a``'s time grid, cut to the time span both cover."""
    t_end = min(a.t[-1], b.t[-1])
    t = a.t[a.t <= t_end + 1e-12]
    return a.resample(t), b.resample(t)


def position_error_m(a: Trajectory, b: Trajectory) -> Array:
    """Euclidean distance between the two centres of mass at each common sample, m."""
    a, b = common_grid(a, b)
    return np.hypot(a.x - b.x, a.y - b.y)


def heading_error_rad(a: Trajectory, b: Trajectory) -> Array:
    """Heading difference b - a wrapped to [-pi, pi], rad, at each common sample."""
    a, b = common_grid(a, b)
    return (b.theta - a.theta + np.pi) % (2.0 * np.pi) - np.pi


def _rms(*differences: Array) -> float:
    """RMS over all samples of all the given difference series together."""
    return float(np.sqrt(np.mean(np.concatenate(differences) ** 2)))


def resample_by_arc_length(x: Array, y: Array, n_points: int) -> Array:
    """``n_points`` points equally spaced in arc length along the polyline (x, y), shape (n, 2).

    A path of zero length gives its single point, shape (1, 2).
    """
    points = np.column_stack([x, y])
    steps = np.hypot(np.diff(x), np.diff(y))
    moving = np.concatenate([[True], steps > 0.0])
    points, s = points[moving], np.concatenate([[0.0], np.cumsum(steps[steps > 0.0])])
    if s[-1] == 0.0:
        return points[:1]
    s_new = np.linspace(0.0, s[-1], n_points)
    return np.column_stack([np.interp(s_new, s, points[:, 0]), np.interp(s_new, s, points[:, 1])])


def discrete_frechet_m(p: Array, q: Array) -> tuple[float, float]:
    """Discrete Frechet distance between point sequences p (n, 2) and q (m, 2), full and partial.

    The classic coupling recurrence ``c[i, j] = max(d[i, j], min(c[i-1, j], c[i, j-1],
    c[i-1, j-1]))``, computed one anti-diagonal ``i + j = k`` at a time (each cell depends only
    on the two previous anti-diagonals), O(n m) work in O(n + m) numpy calls. It runs on squared
    distances (max and min commute with squaring, so the coupling is the same) in three rotating
    buffers, with ``q`` reversed so that every anti-diagonal reads contiguous runs of both.

    Returns:
        (full, partial): ``full = c[n-1, m-1]``; ``partial`` is the smallest distance between
        either whole sequence and a leading part of the other, ``min(c[n-1, :], c[:, m-1])``.
    """
    n, m = len(p), len(q)
    px, py = np.ascontiguousarray(p[:, 0]), np.ascontiguousarray(p[:, 1])
    qx, qy = q[::-1, 0].copy(), q[::-1, 1].copy()  # cell (i, k - i) pairs p[i] with qx[m-1-k+i]
    # c on diagonals k-2, k-1, k: slot i+1 holds row i; slot lo (the row before the diagonal's
    # first) is set to inf, and slots past hi+1 are never written, so they stay inf.
    diagonals = [np.full(n + 2, np.inf) for _ in range(3)]
    dx, dy, best = np.empty(n), np.empty(n), np.empty(n)
    last_row = last_column = np.inf
    for k in range(n + m - 1):
        lo, hi = max(0, k - m + 1), min(k, n - 1)
        size, r = hi - lo + 1, m - 1 - k + lo
        before, previous, current = (diagonals[(k - back) % 3] for back in (2, 1, 0))
        d2, dy2, out = dx[:size], dy[:size], best[:size]
        np.subtract(px[lo : hi + 1], qx[r : r + size], out=d2)
        np.subtract(py[lo : hi + 1], qy[r : r + size], out=dy2)
        np.multiply(d2, d2, out=d2)
        np.multiply(dy2, dy2, out=dy2)
        np.add(d2, dy2, out=d2)
        current[lo] = np.inf
        if k == 0:
            current[1] = d2[0]
        else:
            # c[i-1, j] is slot i of diagonal k-1, c[i, j-1] slot i+1, c[i-1, j-1] slot i of k-2.
            np.minimum(previous[lo : hi + 1], previous[lo + 1 : hi + 2], out=out)
            np.minimum(out, before[lo : hi + 1], out=out)
            np.maximum(d2, out, out=current[lo + 1 : hi + 2])
        if hi == n - 1:
            last_row = min(last_row, current[n])
        if k - lo == m - 1:
            last_column = min(last_column, current[lo + 1])
    full = diagonals[(n + m - 2) % 3][n]
    return math.sqrt(full), math.sqrt(min(last_row, last_column))


def frechet_distances_m(
    a: Trajectory, b: Trajectory, n_points: int = FRECHET_POINTS
) -> tuple[float, float]:
    """Full and partial discrete Frechet distances between the two centre-of-mass paths, m.

    Each path (its own samples up to the last time both cover) is resampled to ``n_points``
    points equally spaced by arc length, so the result ignores timing entirely: the same path
    driven at another pace gives the same value. Against the continuous Frechet distance between
    the two sampled polylines the error is at most (h_a + h_b)/2, with h = path length /
    (n_points - 1) the spacing (every point of a path lies within h/2 of a resampled one, which
    moves an optimal coupling by at most that on each side): 16 m paths and 2000 points give
    at most 8 mm, usually much less (parallel paths of equal length are measured exactly).
    """
    t_end = min(a.t[-1], b.t[-1]) + 1e-12
    p = resample_by_arc_length(a.x[a.t <= t_end], a.y[a.t <= t_end], n_points)
    q = resample_by_arc_length(b.x[b.t <= t_end], b.y[b.t <= t_end], n_points)
    return discrete_frechet_m(p, q)


class Pair:
    """Two trajectories prepared once for every metric: common grid, errors, path lengths.

    ``a`` and ``b`` are the originals, ``ga`` and ``gb`` on the common grid; ``half_axle_m`` is
    the robot's l (it turns a heading error into a wheel-centre displacement).
    """

    def __init__(self, a: Trajectory, b: Trajectory, half_axle_m: float) -> None:
        self.a, self.b, self.half_axle_m = a, b, half_axle_m
        self.ga, self.gb = common_grid(a, b)
        self.position = np.hypot(self.ga.x - self.gb.x, self.ga.y - self.gb.y)
        self.heading = np.abs((self.gb.theta - self.ga.theta + np.pi) % (2.0 * np.pi) - np.pi)
        self.path_length_m = 0.5 * (self.ga.path_length_m + self.gb.path_length_m)

    @cached_property
    def frechet(self) -> tuple[float, float]:
        return frechet_distances_m(self.a, self.b)

    def short_path(self) -> str | None:
        """Why a per-path-length metric does not apply here, or None if it does."""
        if self.path_length_m < MIN_PATH_LENGTH_M:
            return (
                f"the robot travels {self.path_length_m:.3g} m, under {MIN_PATH_LENGTH_M:g} m: "
                "a drift per path length would divide by almost nothing"
            )
        return None


@dataclass(frozen=True)
class Metric:
    """One divergence metric.

    Attributes:
        key: its name in results, tolerance files and reports.
        unit: SI unit ("1" for a ratio).
        description: one line of meaning.
        value: computes it from a ``Pair``.
        not_applicable: the reason it means nothing for a pair, or None (it applies).
        bound: a cheap upper bound of ``value``, or None; ``divergence(..., bounds=True)``
            uses it, for numerical-uncertainty estimates, where an upper bound is what is needed.
    """

    key: str
    unit: str
    description: str
    value: Callable[[Pair], float]
    not_applicable: Callable[[Pair], str | None] = lambda _pair: None
    bound: Callable[[Pair], float] | None = None


def _time_coupling(pair: Pair) -> float:
    """The largest distance at equal times: pairing the paths' points by time is one coupling
    of the two, so it bounds the Frechet distances from above (up to their sampling error)."""
    return float(np.max(pair.position))


def _final_pose(pair: Pair) -> float:
    chord = 2.0 * pair.half_axle_m * np.sin(pair.heading[-1] / 2.0)
    return float(np.hypot(pair.position[-1], chord))


METRICS: dict[str, Metric] = {
    metric.key: metric
    for metric in (
        Metric("position_error_rms_m", "m",
               "RMS over the common time grid of the centre-of-mass distance.",
               lambda p: _rms(p.position)),
        Metric("position_error_max_m", "m", "Largest centre-of-mass distance at any common sample.",
               lambda p: float(np.max(p.position))),
        Metric("position_error_final_m", "m", "Centre-of-mass distance at the last common sample.",
               lambda p: float(p.position[-1])),
        Metric("heading_error_rms_rad", "rad",
               "RMS of the heading difference wrapped to [-pi, pi].",
               lambda p: _rms(p.heading)),
        Metric("heading_error_max_rad", "rad", "Largest absolute wrapped heading difference.",
               lambda p: float(np.max(p.heading))),
        Metric("final_heading_error_rad", "rad",
               "Absolute wrapped heading difference at the last sample.",
               lambda p: float(p.heading[-1])),
        Metric("final_pose_error_m", "m",
               "Final pose error: RMS over the two wheel centres of their final position error, "
               "hypot(dp, 2 l sin(|dtheta|/2)).",
               _final_pose),
        Metric("drift_per_path_length", "1",
               "Final position error over the mean of both path lengths.",
               lambda p: float(p.position[-1] / p.path_length_m), Pair.short_path),
        Metric("wheel_speed_rms_rad_s", "rad/s",
               "RMS over time and both wheels of the wheel-speed difference.",
               lambda p: _rms(p.ga.w1 - p.gb.w1, p.ga.w2 - p.gb.w2)),
        Metric("current_rms_A", "A", "RMS over time and both motors of the current difference.",
               lambda p: _rms(p.ga.i1 - p.gb.i1, p.ga.i2 - p.gb.i2)),
        Metric("wheel_force_rms_N", "N",
               "RMS over time and both wheels of the ground-force difference.",
               lambda p: _rms(p.ga.F1 - p.gb.F1, p.ga.F2 - p.gb.F2)),
        Metric("frechet_m", "m",
               "Discrete Frechet distance between the two paths (timing-free path shape), "
               "each resampled by arc length.",
               lambda p: p.frechet[0], bound=_time_coupling),
        Metric("frechet_partial_m", "m",
               "Discrete Frechet distance between one whole path and the closest-fitting start "
               "of the other: near zero when one robot only lags behind on the same path.",
               lambda p: p.frechet[1], bound=_time_coupling),
    )
}  # fmt: skip
"""Every metric, by key, in report order."""


@dataclass(frozen=True)
class Divergence:
    """Every metric between two trajectories: values, and the reasons of those that do not apply.

    ``values`` has every key of ``METRICS`` that was asked for (all by default); a metric that
    does not apply is NaN there and its reason is in ``not_applicable``.
    """

    values: dict[str, float]
    not_applicable: dict[str, str]


def divergence(
    a: Trajectory,
    b: Trajectory,
    half_axle_m: float = PAPER_PARAMETERS.half_axle_m,
    *,
    bounds: bool = False,
    keys: Collection[str] | None = None,
) -> Divergence:
    """Every metric of ``METRICS`` between trajectories ``a`` and ``b``.

    Time-series metrics use ``a``'s samples within the span both cover (``common_grid``);
    RMS values are sample means, i.e. time RMS on the uniform grid of a scenario. With
    ``bounds``, metrics that have a cheap upper bound give that instead (the Frechet distances,
    100 ms each, become the largest equal-time distance): for numerical uncertainties. With
    ``keys``, only those metrics are computed (the others are absent from the result).
    """
    if keys is not None and not set(keys) <= set(METRICS):
        raise ValueError(f"unknown metrics {sorted(set(keys) - set(METRICS))}")
    pair = Pair(a, b, half_axle_m)
    values: dict[str, float] = {}
    reasons: dict[str, str] = {}
    for key, metric in METRICS.items():
        if keys is not None and key not in keys:
            continue
        reason = metric.not_applicable(pair)
        if reason is None:
            use = metric.bound if bounds and metric.bound is not None else metric.value
            values[key] = use(pair)
        else:
            values[key] = float("nan")
            reasons[key] = reason
    return Divergence(values, reasons)
