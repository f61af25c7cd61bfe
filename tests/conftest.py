"""Shared test helpers."""

from __future__ import annotations

import numpy as np

from ddxval.trajectory import Trajectory


def circle_trajectory(
    simulator: str = "synthetic",
    scenario: str = "circle",
    radius_m: float = 0.75,
    speed_m_s: float = 1.0,
    duration_s: float = 10.0,
    n_samples: int = 1001,
    phase_rad: float = 0.0,
) -> Trajectory:
    """A robot driving an anticlockwise circle at constant speed, starting at the origin heading +x.

    Closed form: theta = omega t + phase with omega = v/R, x = R sin(theta) - R sin(phase),
    y = R (cos(phase) - cos(theta)); the wheel speeds are (v -/+ l omega)/r with the paper's
    r = 0.05 m and l = 0.15 m; currents and forces are set to simple constants.
    """
    t = np.linspace(0.0, duration_s, n_samples)
    omega = speed_m_s / radius_m
    theta = omega * t + phase_rad
    ones = np.ones_like(t)
    return Trajectory(
        simulator=simulator,
        scenario=scenario,
        t=t,
        x=radius_m * (np.sin(theta) - np.sin(phase_rad)),
        y=radius_m * (np.cos(phase_rad) - np.cos(theta)),
        theta=theta,
        v=speed_m_s * ones,
        theta_dot=omega * ones,
        w1=(speed_m_s - 0.15 * omega) / 0.05 * ones,
        w2=(speed_m_s + 0.15 * omega) / 0.05 * ones,
        i1=1.0 * ones,
        i2=1.5 * ones,
        F1=0.0 * ones,
        F2=0.0 * ones,
        slip1=0.0 * ones,
        slip2=0.0 * ones,
        N1=24.525 * ones,
        N2=24.525 * ones,
    )
