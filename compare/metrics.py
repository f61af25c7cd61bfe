"""Divergence metrics between two trajectories of the same scenario, on a common time grid.

``divergence(a, b)`` is generic: the suite calls it on (reference, MuJoCo) for the model
divergence, and on (reference, reference at looser tolerances) and (MuJoCo at dt, MuJoCo at dt/2)
for each simulator's own numerical uncertainty. By convention ``a`` is the reference; when both
share one time grid every metric is nevertheless symmetric in ``a`` and ``b``.
"""

from __future__ import annotations

import numpy as np

from ddxval.parameters import PAPER_PARAMETERS
from ddxval.trajectory import Array, Trajectory

METRICS: dict[str, str] = {
    "position_error_rms_m": "[m] RMS over the common time grid of the centre-of-mass distance.",
    "position_error_max_m": "[m] Largest centre-of-mass distance at any common sample.",
    "position_error_final_m": "[m] Centre-of-mass distance at the last common sample.",
    "heading_error_rms_rad": "[rad] RMS of the heading difference wrapped to [-pi, pi].",
    "heading_error_max_rad": "[rad] Largest absolute wrapped heading difference.",
    "final_heading_error_rad": "[rad] Absolute wrapped heading difference at the last sample.",
    "final_pose_error_m": (
        "[m] Final pose error: RMS over the two wheel centres of their final position error, "
        "hypot(dp, 2 l sin(|dtheta|/2))."
    ),
    "drift_per_path_length": (
        "[1] Final position error over the mean of both path lengths; meaningless for a robot "
        "that hardly travels (inf or NaN for one that does not move at all)."
    ),
    "wheel_speed_rms_rad_s": "[rad/s] RMS over time and both wheels of the wheel-speed difference.",
    "current_rms_A": "[A] RMS over time and both motors of the current difference.",
    "wheel_force_rms_N": "[N] RMS over time and both wheels of the ground-force difference.",
    "frechet_m": (
        "[m] Discrete Frechet distance between the two paths (timing-free path shape), "
        "each resampled by arc length."
    ),
    "frechet_partial_m": (
        "[m] Discrete Frechet distance between one whole path and the closest-fitting start of "
        "the other: near zero when one robot only lags behind on the same path."
    ),
}
"""Every key ``divergence`` returns, with its unit in brackets and one line of meaning."""

FRECHET_POINTS = 2000
"""Points per path for the Frechet distances (see ``frechet_distances_m``): about 0.1 s a pair."""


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
    on the two previous anti-diagonals), O(n m) work in O(n + m) numpy calls.

    Returns:
        (full, partial): ``full = c[n-1, m-1]``; ``partial`` is the smallest distance between
        either whole sequence and a leading part of the other, ``min(c[n-1, :], c[:, m-1])``.
    """
    n, m = len(p), len(q)
    previous = np.full(n + 1, np.inf)  # c on diagonal k-1; slot i+1 holds row i, slot 0 stays inf
    before = np.full(n + 1, np.inf)  # c on diagonal k-2
    last_row = last_column = np.inf
    for k in range(n + m - 1):
        lo, hi = max(0, k - m + 1), min(k, n - 1)
        i = np.arange(lo, hi + 1)
        d = np.hypot(p[i, 0] - q[k - i, 0], p[i, 1] - q[k - i, 1])
        current = np.full(n + 1, np.inf)
        if k == 0:
            current[1] = d[0]
        else:
            # c[i-1, j] is slot i of diagonal k-1, c[i, j-1] slot i+1, c[i-1, j-1] slot i of k-2.
            best = np.minimum(
                np.minimum(previous[lo : hi + 1], previous[lo + 1 : hi + 2]), before[lo : hi + 1]
            )
            current[lo + 1 : hi + 2] = np.maximum(d, best)
        if hi == n - 1:
            last_row = min(last_row, current[n])
        if k - lo == m - 1:
            last_column = min(last_column, current[lo + 1])
        before, previous = previous, current
    return float(previous[n]), float(min(last_row, last_column))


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


def divergence(
    a: Trajectory, b: Trajectory, half_axle_m: float = PAPER_PARAMETERS.half_axle_m
) -> dict[str, float]:
    """Every metric of ``METRICS`` between trajectories ``a`` and ``b``, keyed as there.

    Time-series metrics use ``a``'s samples within the span both cover (``common_grid``);
    RMS values are sample means, i.e. time RMS on the uniform grid of a scenario. ``half_axle_m``
    is the robot's l, which turns the heading error into the wheel-centre displacement of
    ``final_pose_error_m``.
    """
    a_grid, b_grid = common_grid(a, b)
    position = position_error_m(a_grid, b_grid)
    heading = np.abs(heading_error_rad(a_grid, b_grid))
    path_length_m = 0.5 * (a_grid.path_length_m + b_grid.path_length_m)
    with np.errstate(divide="ignore", invalid="ignore"):
        drift = float(position[-1] / path_length_m)
    frechet, frechet_partial = frechet_distances_m(a, b)
    return {
        "position_error_rms_m": _rms(position),
        "position_error_max_m": float(np.max(position)),
        "position_error_final_m": float(position[-1]),
        "heading_error_rms_rad": _rms(heading),
        "heading_error_max_rad": float(np.max(heading)),
        "final_heading_error_rad": float(heading[-1]),
        "final_pose_error_m": float(
            np.hypot(position[-1], 2.0 * half_axle_m * np.sin(heading[-1] / 2.0))
        ),
        "drift_per_path_length": drift,
        "wheel_speed_rms_rad_s": _rms(a_grid.w1 - b_grid.w1, a_grid.w2 - b_grid.w2),
        "current_rms_A": _rms(a_grid.i1 - b_grid.i1, a_grid.i2 - b_grid.i2),
        "wheel_force_rms_N": _rms(a_grid.F1 - b_grid.F1, a_grid.F2 - b_grid.F2),
        "frechet_m": frechet,
        "frechet_partial_m": frechet_partial,
    }
