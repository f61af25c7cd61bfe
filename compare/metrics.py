"""Divergence metrics between two trajectories of the same scenario, on a common time grid."""

from __future__ import annotations

import numpy as np

from ddxval.trajectory import Array, Trajectory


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
