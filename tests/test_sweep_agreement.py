"""Agreement maps, the no-side-slip boundary, sensitivities: against hand-made rows and
hand-derived numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.sweeps.agreement import (
    agreement_map,
    metric_summary,
    outline,
    sensitivities,
    side_slip_ratio,
)
from ddxval.compare.sweeps.spec import MapSpec, load_sweep

SPEC = """
[sweep]
name = "maps"

[base]
name = "base"
duration_s = 2.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }

[grid]
U1_V = { values = [0.0, 10.0] }
U2_V = { values = [5.0, 10.0, 15.0] }
mu = { values = [0.1, 0.6] }

[tolerance]
position_error_final_m = 0.5
"""


def test_the_side_slip_ratio_of_the_paper_s_circle() -> None:
    # Paper robot, U1 = 10 V, U2 = 15 V: w = U k / (R B + k^2) = U * 0.1 / 0.06, so
    # w1 = 16.667 and w2 = 25.0 rad/s; v = r (w1 + w2) / 2 = 0.05 * 41.667 / 2 = 1.04167 m/s;
    # omega = r (w2 - w1) / (2 l) = 0.05 * 8.3333 / 0.3 = 1.38889 rad/s; v omega = 1.44676
    # m/s^2 against mu g = 0.6 * 9.81 = 5.886 m/s^2: 0.24580. At mu = 0.2: 0.73741; the
    # straight line (U1 = U2) and the spin in place (U1 = -U2) need none.
    ratio = side_slip_ratio(np.array([10.0, 10.0, 12.0, -7.0]), np.array([15.0, 15.0, 12.0, 7.0]),
                            np.array([0.6, 0.2, 0.1, 0.05]))  # fmt: skip
    np.testing.assert_allclose(ratio, [0.24580, 0.73741, 0.0, 0.0], atol=5e-5)
    # a stronger motor turns the wheels faster: k = 0.2 gives w = U * 0.2 / 0.09, and the
    # ratio grows with w^2: (0.2 / 0.09)^2 / (0.1 / 0.06)^2 = 1.7778 times
    stronger = side_slip_ratio(np.array(10.0), np.array(15.0), np.array(0.6), k=0.2)
    assert float(stronger) == pytest.approx(0.24580 * 1.7778, rel=1e-4)


def _rows(spec) -> dict[str, np.ndarray]:
    """One row per point with position_error_final_m = U1 / 10 + U2 / 100 + mu (a value that
    tells every point apart), the point (10, 15, 0.6) failed."""
    coordinates = [spec.coordinates(i) for i in range(spec.size)]
    u1 = np.array([c["U1_V"] for c in coordinates])
    u2 = np.array([c["U2_V"] for c in coordinates])
    mu = np.array([c["mu"] for c in coordinates])
    failed = (u1 == 10.0) & (u2 == 15.0) & (mu == 0.6)
    value = np.where(failed, np.nan, u1 / 10 + u2 / 100 + mu)
    return {"hash": np.array([str(i) for i in range(spec.size)]), "point": np.arange(spec.size),
            "U1_V": u1, "U2_V": u2,
            "mu": mu, "failed": failed, "mujoco.position_error_final_m": value,
            "mujoco.drift_per_path_length": -value}  # fmt: skip


def test_a_map_shows_the_worst_case_of_each_cell_and_counts_its_failures(tmp_path: Path) -> None:
    path = tmp_path / "maps.toml"
    path.write_text(SPEC)
    spec = load_sweep(path)
    rows = _rows(spec)
    reduced = agreement_map(spec, rows, spec.maps[0], "mujoco", "position_error_final_m")
    assert spec.maps[0] == MapSpec("U1_V", "U2_V", {}, reduced.spec.metrics)
    # each cell: the larger over mu of U1/10 + U2/100 + mu, i.e. mu = 0.6, except the failed
    # point (10, 15, 0.6), whose cell falls back on mu = 0.1: 1 + 0.15 + 0.1 = 1.25
    expected = np.array([[0.65, 1.65], [0.70, 1.70], [0.75, 1.25]])
    np.testing.assert_allclose(reduced.values, expected)
    np.testing.assert_array_equal(reduced.failed, [[0, 0], [0, 0], [0, 1]])
    np.testing.assert_array_equal(reduced.points, np.full((3, 2), 2))
    assert reduced.tolerance == 0.5
    np.testing.assert_array_equal(reduced.within, np.zeros((3, 2), dtype=bool))
    held = agreement_map(spec, rows, MapSpec("U1_V", "U2_V", {"mu": 0.1}, ("x",)), "mujoco",
                         "position_error_final_m")  # fmt: skip
    np.testing.assert_allclose(held.values, expected - 0.5 + np.array([[0, 0], [0, 0], [0, 0.5]]))
    np.testing.assert_array_equal(held.within, [[True, False], [True, False], [True, False]])
    assert held.failed.sum() == 0
    # the boundary v omega = mu g at mu = 0.1 crosses this map: at U1 = 10, U2 = 15 the ratio
    # is 0.24580 * 6 = 1.4748; at U1 = 0, U2 = 15, w2 = 25 rad/s, v = 0.625 m/s, omega =
    # 4.1667 rad/s, so 2.6042 / 0.981 = 2.6546; at U1 = U2 = 10 (the fine grid's middle row,
    # 81 points over U2 in [5, 15]) it is 0. Reduced over mu, its worst case is mu = 0.1 too.
    assert held.boundary is not None and held.boundary_note == ""
    b = held.boundary
    assert b.ratio[-1, -1] == pytest.approx(1.4748, rel=1e-4)
    assert b.ratio[-1, 0] == pytest.approx(2.6546, rel=1e-4)
    assert b.y[40] == 10.0 and b.ratio[40, -1] == 0.0
    np.testing.assert_allclose(reduced.boundary.ratio, b.ratio)  # type: ignore[union-attr]


def test_the_outline_of_cells_within_tolerance_runs_along_their_edges() -> None:
    mask = np.array([[True, True, False], [False, True, False]])
    (line,) = outline(mask)
    # cells (x 0..2, y 0..1): the outline of {(0,0), (1,0), (1,1)} spans x in [0, 2], y in
    # [0, 2], and passes the inner corner (1, 1); to within half a subsample (1 / 16 cell)
    assert line[:, 0].min() == pytest.approx(0.0, abs=1 / 16)
    assert line[:, 0].max() == pytest.approx(2.0, abs=1 / 16)
    assert line[:, 1].max() == pytest.approx(2.0, abs=1 / 16)
    assert np.min(np.hypot(line[:, 0] - 1.0, line[:, 1] - 1.0)) < 0.1
    assert outline(np.zeros((2, 2), dtype=bool)) == []


def test_sensitivities_and_summaries_from_rows(tmp_path: Path) -> None:
    path = tmp_path / "maps.toml"
    path.write_text(SPEC)
    spec = load_sweep(path)
    rows = _rows(spec)
    table = sensitivities(spec, rows, "mujoco", ["position_error_final_m", "drift_per_path_length"])
    # the value grows with each axis (U1 weighs most): positive rank correlations, and the
    # negated column mirrors them exactly
    assert table["U1_V"]["position_error_final_m"] > table["mu"]["position_error_final_m"] > 0
    assert table["U2_V"]["position_error_final_m"] > 0
    for axis in ("U1_V", "U2_V", "mu"):
        assert table[axis]["drift_per_path_length"] == pytest.approx(
            -table[axis]["position_error_final_m"]
        )
    summary = metric_summary(spec, rows, "mujoco", "position_error_final_m")
    assert summary.count == 11  # one of the 12 failed
    assert summary.minimum == pytest.approx(0.15) and summary.maximum == pytest.approx(1.7)
    assert summary.within == 3  # 0.15, 0.2, 0.25 (U1 = 0, mu = 0.1) are <= 0.5


def test_a_random_axis_crossed_with_a_grid_is_ranked_within_each_grid_point(
    tmp_path: Path,
) -> None:
    # metric = 10 mu + mass / 100: across all points mu dominates, but within each mu the
    # metric grows strictly with the mass, so the within-grid-point rank correlation is +1;
    # the axis that does nothing (yaw inertia) stays near 0.
    path = tmp_path / "r.toml"
    path.write_text(
        SPEC.split("[grid]")[0]
        + """
[grid]
mu = { values = [0.1, 0.6, 0.9] }

[random]
design = "lhs"
points = 16
[random.axes]
"parameters.mass_kg" = { distribution = "uniform", low = 4.0, high = 6.0 }
"parameters.yaw_inertia_kg_m2" = { distribution = "uniform", low = 1.0, high = 2.0 }
"""
    )
    spec = load_sweep(path)
    coordinates = [spec.coordinates(i) for i in range(spec.size)]
    mu = np.array([c["mu"] for c in coordinates])
    mass = np.array([c["parameters.mass_kg"] for c in coordinates])
    rows = {"point": np.arange(spec.size), "mu": mu, "parameters.mass_kg": mass,
            "parameters.yaw_inertia_kg_m2": np.array([c["parameters.yaw_inertia_kg_m2"]
                                                      for c in coordinates]),
            "mujoco.position_error_final_m": 10 * mu + mass / 100}  # fmt: skip
    table = sensitivities(spec, rows, "mujoco", ["position_error_final_m"])
    assert table["parameters.mass_kg"]["position_error_final_m"] == pytest.approx(1.0)
    assert abs(table["parameters.yaw_inertia_kg_m2"]["position_error_final_m"]) < 0.6
    assert table["mu"]["position_error_final_m"] > 0.9


def test_colour_scales_of_the_budget_flag_and_the_off_contact_share_start_at_zero() -> None:
    # The flag is 0 (closed) or 1 (open): its scale is [0, 1] whatever the cells hold, so an
    # all-closed map is drawn as 0. The share of time off the floor is linear from 0 to its
    # largest value: 0 and 0.015 get different colours (on the log scale that the spread
    # 0.015 .. 0.2 would otherwise choose, 0 would be clipped to 0.015's colour).
    from matplotlib.colors import LogNorm

    from ddxval.compare.sweeps.scales import color_norm
    from ddxval.compare.sweeps.spec import BUDGET_OPEN, OFF_CONTACT

    flag = color_norm(np.zeros(4), BUDGET_OPEN)
    assert (flag.vmin, flag.vmax) == (0.0, 1.0)
    share = color_norm(np.array([0.0, 0.015, 0.2, np.nan]), OFF_CONTACT)
    assert not isinstance(share, LogNorm) and (share.vmin, share.vmax) == (0.0, 0.2)
    assert share(0.0) == 0.0 and share(0.015) == pytest.approx(0.075)
    never = color_norm(np.zeros(3), OFF_CONTACT)
    assert (never.vmin, never.vmax) == (0.0, 0.01)
    # a residual spanning five decades stays logarithmic, floored 4 decades below its top
    residual = color_norm(np.array([1e-9, 1e-6, 1e-4]), "budget_residual_m")
    assert isinstance(residual, LogNorm) and residual.vmin == pytest.approx(1e-8)
