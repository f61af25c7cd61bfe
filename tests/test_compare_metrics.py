"""Divergence metrics: closed-form cases, Frechet properties and the cost of one comparison."""

from __future__ import annotations

import dataclasses
import math
from functools import cache

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from ddxval.compare.pipeline.metrics import (
    FRECHET_POINTS,
    METRICS,
    MIN_PATH_LENGTH_M,
    discrete_frechet_m,
    frechet_distances_m,
    heading_error_rad,
    position_error_m,
    resample_by_arc_length,
)
from ddxval.compare.pipeline.metrics import divergence as measure
from ddxval.trajectory import Trajectory
from tests.conftest import circle_trajectory

# circle_trajectory defaults: R = 0.75 m, v = 1 m/s, 10 s, 1001 samples (dt = 0.01 s).
R, V, T, DT = 0.75, 1.0, 10.0, 0.01
OMEGA = V / R
# The sampled circle is a polyline of 1000 chords, each 2 R sin(omega dt / 2) long.
CIRCLE_PATH_M = 1000 * 2.0 * R * math.sin(OMEGA * DT / 2.0)


def divergence(a: Trajectory, b: Trajectory, **options: object) -> dict[str, float]:
    """The metric values of ``ddxval.compare.pipeline.metrics.divergence``."""
    return measure(a, b, **options).values  # type: ignore[arg-type]


def moved(trajectory: Trajectory, **changes: object) -> Trajectory:
    return dataclasses.replace(trajectory, **changes)


def straight(speed_m_s: float, y_m: float = 0.0) -> Trajectory:
    """A straight run along +x at constant speed, offset to y = y_m."""
    a = circle_trajectory()
    return moved(a, x=speed_m_s * a.t, y=np.full_like(a.t, y_m), theta=np.zeros_like(a.t))


def standing(x_m: float, y_m: float) -> Trajectory:
    """A robot spinning on the spot at (x_m, y_m): a path of zero length."""
    a = circle_trajectory()
    return moved(a, x=np.full_like(a.t, x_m), y=np.full_like(a.t, y_m))


def test_every_metric_has_the_unit_of_its_key_and_a_description() -> None:
    units = {"_m": "m", "_rad": "rad", "_rad_s": "rad/s", "_A": "A", "_N": "N"}
    a = circle_trajectory()
    assert list(divergence(a, a)) == list(METRICS)
    for key, metric in METRICS.items():
        suffix = next((s for s in sorted(units, key=len, reverse=True) if key.endswith(s)), "")
        assert metric.key == key and metric.unit == units.get(suffix, "1"), key
        assert metric.description.endswith(".") and "\n" not in metric.description


def test_a_trajectory_against_itself_is_zero() -> None:
    a = circle_trajectory()
    assert all(value == 0.0 for value in divergence(a, a).values())


def test_translated_copy() -> None:
    """b = a + (0.3, 0.4) m: every position error is 0.5 m; the path shape differs by 0.5 m
    (the start points are 0.5 m apart and the identity coupling never exceeds it)."""
    a = circle_trajectory()
    b = moved(a, x=a.x + 0.3, y=a.y + 0.4)
    d = divergence(a, b)
    for key in ("position_error_rms_m", "position_error_max_m", "position_error_final_m"):
        assert d[key] == pytest.approx(0.5, abs=1e-12)
    assert d["final_pose_error_m"] == pytest.approx(0.5, abs=1e-12)
    assert d["frechet_m"] == pytest.approx(0.5, abs=1e-12)
    assert d["heading_error_max_rad"] == 0.0
    assert d["drift_per_path_length"] == pytest.approx(0.5 / CIRCLE_PATH_M, rel=1e-12)
    np.testing.assert_allclose(position_error_m(a, b), 0.5, atol=1e-12)


def test_heading_offset_is_wrapped() -> None:
    """theta_b = theta_a + 0.3 + 6 pi: the wrapped error is 0.3 rad at every sample."""
    a = circle_trajectory()
    b = moved(a, theta=a.theta + 0.3 + 6.0 * math.pi)
    d = divergence(a, b)
    for key in ("heading_error_rms_rad", "heading_error_max_rad", "final_heading_error_rad"):
        assert d[key] == pytest.approx(0.3, abs=1e-9)
    # No position error: the two wheel centres are each 2 l sin(0.3/2) from their twins.
    assert d["final_pose_error_m"] == pytest.approx(2 * 0.15 * math.sin(0.15), abs=1e-9)
    np.testing.assert_allclose(heading_error_rad(a, b), 0.3, atol=1e-9)


def test_heading_error_near_half_a_turn() -> None:
    """A difference of -3.5 rad wraps to 2 pi - 3.5 = 2.783 rad (signed: +2.783)."""
    a = circle_trajectory()
    b = moved(a, theta=a.theta - 3.5)
    np.testing.assert_allclose(heading_error_rad(a, b), 2.0 * math.pi - 3.5, atol=1e-9)
    assert divergence(a, b)["heading_error_max_rad"] == pytest.approx(2 * math.pi - 3.5)


def test_final_pose_error_combines_position_and_heading() -> None:
    """Final error dp = 0.5 m and dtheta = 0.4 rad: the wheel centres, l = 0.2 m either side of
    the centre of mass, are off by dp +- (wheel offset change of length 2 l sin(0.2)); the RMS
    of the two (parallelogram law) is hypot(0.5, 2 * 0.2 * sin(0.2))."""
    a = circle_trajectory()
    b = moved(a, x=a.x + 0.5, theta=a.theta + 0.4)
    d = divergence(a, b, half_axle_m=0.2)
    assert d["final_pose_error_m"] == pytest.approx(math.hypot(0.5, 0.4 * math.sin(0.2)))


def test_growing_error_rms_max_final() -> None:
    """x_b = x_a + c t on t_k = k dt, k = 0..n (n = 1000): RMS = c dt sqrt(sum k^2 / (n + 1))
    = c dt sqrt(n (2 n + 1) / 6); maximum and final c T."""
    c = 0.02
    a = circle_trajectory()
    d = divergence(a, moved(a, x=a.x + c * a.t))
    assert d["position_error_rms_m"] == pytest.approx(c * DT * math.sqrt(1000 * 2001 / 6))
    assert d["position_error_max_m"] == pytest.approx(c * T)
    assert d["position_error_final_m"] == pytest.approx(c * T)


def test_metrics_cover_only_the_common_time_span() -> None:
    """b stops at 5 s: errors are measured up to 5 s, so the final error is c * 5 s."""
    c = 0.02
    a = circle_trajectory()
    b = circle_trajectory(duration_s=5.0, n_samples=501)
    d = divergence(a, moved(b, x=b.x + c * b.t))
    assert d["position_error_final_m"] == pytest.approx(c * 5.0)
    assert d["position_error_max_m"] == pytest.approx(c * 5.0)


def test_wheel_current_and_force_rms() -> None:
    """Constant offsets: RMS over both channels is sqrt((e1^2 + e2^2) / 2)."""
    a = circle_trajectory()
    b = moved(a, w1=a.w1 + 3.0, w2=a.w2 - 4.0, i1=a.i1 + 1.0, i2=a.i2 - 1.0, F1=a.F1 + 2.0)
    d = divergence(a, b)
    assert d["wheel_speed_rms_rad_s"] == pytest.approx(math.sqrt(12.5))
    assert d["current_rms_A"] == pytest.approx(1.0)
    assert d["wheel_force_rms_N"] == pytest.approx(math.sqrt(2.0))


def test_same_path_other_timing_is_told_apart() -> None:
    """b drives a's path on the time law t' = T (t/T)^2: far apart in time, identical in shape."""
    a = circle_trajectory()
    b = moved(a, t=T * (a.t / T) ** 2)
    d = divergence(a, b)
    assert d["position_error_max_m"] > 1.0
    assert d["frechet_m"] == 0.0
    assert d["frechet_partial_m"] == 0.0


def test_lagging_on_the_same_path() -> None:
    """b drives the same circle at 0.9 m/s: its path is the first 90 % of a's. The partial
    distance is within the resampling bound (h_a + h_b)/2 of zero; the full one is at least
    the final chord 2 R sin(dphi/2), dphi = (1 - 0.9) T / R (the end points are coupled)."""
    a = circle_trajectory()
    b = circle_trajectory(speed_m_s=0.9)
    d = divergence(a, b)
    bound_m = (CIRCLE_PATH_M + 0.9 * CIRCLE_PATH_M) / (2 * (FRECHET_POINTS - 1))
    chord_m = 2.0 * R * math.sin(0.1 * T / R / 2.0)
    assert d["frechet_partial_m"] <= bound_m
    assert d["position_error_final_m"] == pytest.approx(chord_m)
    assert d["frechet_m"] >= chord_m - 1e-12


def test_straight_lines_of_different_length() -> None:
    """a: 10 m along y = 0; b: 11 m along y = 0.2. For two segments the continuous Frechet
    distance is the larger end-point distance, hypot(1, 0.2); a against b's first 10 m is 0.2.
    The discrete values lie within (h_a + h_b)/2 above them."""
    d = divergence(straight(1.0), straight(1.1, y_m=0.2))
    bound_m = (10.0 + 11.0) / (2 * (FRECHET_POINTS - 1))
    assert math.hypot(1.0, 0.2) - 1e-12 <= d["frechet_m"] <= math.hypot(1.0, 0.2) + bound_m
    assert 0.2 - 1e-12 <= d["frechet_partial_m"] <= 0.2 + bound_m
    assert d["drift_per_path_length"] == pytest.approx(math.hypot(1.0, 0.2) / 10.5)


def test_paths_of_zero_length() -> None:
    """Spinning on the spot 0.5 m apart: every distance is 0.5 m; drift per path length does
    not apply (NaN, with the reason), as for any robot travelling under MIN_PATH_LENGTH_M."""
    a, b = standing(0.0, 0.0), standing(0.3, 0.4)
    measured = measure(a, b)
    d = measured.values
    assert d["frechet_m"] == pytest.approx(0.5)
    assert d["frechet_partial_m"] == pytest.approx(0.5)
    assert math.isnan(d["drift_per_path_length"])
    assert list(measured.not_applicable) == ["drift_per_path_length"]
    assert "travels 0 m" in measured.not_applicable["drift_per_path_length"]
    # just below and just above the threshold
    short = moved(a, x=np.linspace(0.0, 0.99 * MIN_PATH_LENGTH_M, a.t.size))
    longer = moved(a, x=np.linspace(0.0, 1.01 * MIN_PATH_LENGTH_M, a.t.size))
    assert "drift_per_path_length" in measure(short, a).not_applicable
    assert measure(longer, moved(longer, y=longer.y + 0.01)).not_applicable == {}


def test_resample_by_arc_length() -> None:
    """An L of two unit legs (with a repeated point) in 5 points: every 0.5 m along it."""
    x = np.array([0.0, 0.0, 1.0, 1.0])
    y = np.array([0.0, 0.0, 0.0, 1.0])
    expected = [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]
    np.testing.assert_allclose(resample_by_arc_length(x, y, 5), expected)
    np.testing.assert_array_equal(resample_by_arc_length(np.ones(3), np.ones(3), 5), [[1, 1]])


def test_discrete_frechet_by_hand() -> None:
    """P = (0,0) (1,0) (2,0), Q = (0,1) (2,1): the best coupling (0,0) (1,0) (2,1) has distances
    1, sqrt 2, 1, so sqrt 2; every coupling of P's middle point is at least sqrt 2 away.
    Q = first half of P: full distance 2 (P's end at (3,0) meets Q's end at (1,0)), partial 0."""
    p = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    q = np.array([[0.0, 1.0], [2.0, 1.0]])
    assert discrete_frechet_m(p, q) == pytest.approx((math.sqrt(2), math.sqrt(2)))
    p = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    assert discrete_frechet_m(p, p[:2]) == (2.0, 0.0)
    assert discrete_frechet_m(p[:2], p) == (2.0, 0.0)


def oracle(p: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """The textbook recursion (Eiter and Mannila), memoised, for small inputs."""

    @cache
    def c(i: int, j: int) -> float:
        d = float(np.hypot(*(p[i] - q[j])))
        if i == 0 and j == 0:
            return d
        previous = []
        if i > 0:
            previous.append(c(i - 1, j))
        if j > 0:
            previous.append(c(i, j - 1))
        if i > 0 and j > 0:
            previous.append(c(i - 1, j - 1))
        return max(d, min(previous))

    n, m = len(p), len(q)
    partial = min([c(n - 1, j) for j in range(m)] + [c(i, m - 1) for i in range(n)])
    return c(n - 1, m - 1), partial


def points(max_size: int = 12) -> st.SearchStrategy[np.ndarray]:
    return st.integers(1, max_size).flatmap(
        lambda n: arrays(np.float64, (n, 2), elements=st.floats(-10, 10, allow_nan=False))
    )


def directed_hausdorff(p: np.ndarray, q: np.ndarray) -> float:
    distances = np.hypot(p[:, None, 0] - q[None, :, 0], p[:, None, 1] - q[None, :, 1])
    return float(distances.min(axis=1).max())


@settings(max_examples=200, deadline=None)
@given(p=points(), q=points())
def test_discrete_frechet_properties(p: np.ndarray, q: np.ndarray) -> None:
    full, partial = discrete_frechet_m(p, q)
    assert (full, partial) == pytest.approx(oracle(p, q), abs=1e-12)
    assert discrete_frechet_m(q, p) == (full, partial)
    # Every point is coupled to some point of the other sequence, and the ends to the ends.
    hausdorff = max(directed_hausdorff(p, q), directed_hausdorff(q, p))
    assert full >= hausdorff - 1e-12
    assert full >= np.hypot(*(p[-1] - q[-1])) - 1e-12
    assert full >= partial
    assert partial >= min(directed_hausdorff(p, q), directed_hausdorff(q, p)) - 1e-12
    assert partial >= np.hypot(*(p[0] - q[0])) - 1e-12


@settings(max_examples=100, deadline=None)
@given(p=points(), data=st.data())
def test_discrete_frechet_below_pointwise_distance(p: np.ndarray, data: st.DataObject) -> None:
    """Equal lengths: the coupling i <-> i is one candidate, so full <= max_i |p_i - q_i|."""
    q = data.draw(arrays(np.float64, p.shape, elements=st.floats(-10, 10, allow_nan=False)))
    full, _ = discrete_frechet_m(p, q)
    assert full <= np.max(np.hypot(*(p - q).T)) + 1e-12


circles = st.fixed_dictionaries(
    {
        "radius_m": st.floats(0.3, 3.0),
        "speed_m_s": st.floats(0.2, 2.0),
        "phase_rad": st.floats(-math.pi, math.pi),
    }
)


@settings(max_examples=15, deadline=None)
@given(first=circles, second=circles)
def test_divergence_is_symmetric(first: dict[str, float], second: dict[str, float]) -> None:
    a = circle_trajectory(n_samples=401, **first)
    b = circle_trajectory(n_samples=401, **second)
    forward, backward = divergence(a, b), divergence(b, a)
    for key in METRICS:
        assert forward[key] == pytest.approx(backward[key], rel=1e-9, abs=1e-12), key


@settings(max_examples=15, deadline=None)
@given(first=circles, second=circles)
def test_frechet_within_resampling_bound_of_pointwise_distance(
    first: dict[str, float], second: dict[str, float]
) -> None:
    """Same time grid: coupling equal times (linear in between, where the distance is convex)
    bounds the continuous Frechet distance by the largest position error; resampling adds at
    most (h_a + h_b)/2."""
    a = circle_trajectory(n_samples=401, **first)
    b = circle_trajectory(n_samples=401, **second)
    d = divergence(a, b)
    bound_m = (a.path_length_m + b.path_length_m) / (2 * (FRECHET_POINTS - 1))
    assert d["frechet_m"] <= d["position_error_max_m"] + bound_m
    assert d["frechet_partial_m"] <= d["frechet_m"]
    # divergence(..., bounds=True) uses exactly that bound for the Frechet metrics
    bounded = divergence(a, b, bounds=True)
    assert bounded["frechet_m"] == bounded["frechet_partial_m"] == d["position_error_max_m"]
    assert {k: v for k, v in bounded.items() if not k.startswith("frechet")} == {
        k: v for k, v in d.items() if not k.startswith("frechet")
    }


@settings(max_examples=15, deadline=None)
@given(
    first=circles,
    second=circles,
    increments=arrays(np.float64, 400, elements=st.floats(0.01, 1.0)),
)
def test_frechet_ignores_time_reparametrisation(
    first: dict[str, float], second: dict[str, float], increments: np.ndarray
) -> None:
    """b driven along the same samples on another time law over [0, T]: the same distances."""
    a = circle_trajectory(n_samples=401, **first)
    b = circle_trajectory(n_samples=401, **second)
    t_new = T * np.concatenate([[0.0], np.cumsum(increments)]) / np.sum(increments)
    t_new[-1] = T
    assert frechet_distances_m(a, moved(b, t=t_new)) == frechet_distances_m(a, b)
