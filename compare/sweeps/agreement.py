"""Where the simulators agree: agreement maps, the no-side-slip boundary, metric distributions
and their sensitivity to each axis, computed from a sweep's stored rows.

- ``agreement_map``: a metric of one compared simulator against the reference, or of one pair
  of compared simulators against each other (``compared_pairs``), over two grid axes, each
  cell the worst case (largest value) of its points (the axes held by the map's ``at`` fixed,
  every other axis and random sample reduced), with the number of failed points per cell;
- ``side_slip_ratio``: the steady circle's centripetal need over the friction available,
  v omega / (mu g): the paper's no-side-slip assumption fails where it exceeds 1. In the
  steady state L di/dt = U - R i - k w = 0 and J dw/dt = k i - B w - r F = 0 with F = 0 (a
  steady circle needs no forward force nor yaw moment), so each wheel turns at
  w = U k / (R B + k^2), and v = r (w1 + w2) / 2, omega = r (w2 - w1) / (2 l);
- ``sensitivities``: Spearman's rank correlation of each metric with each numeric axis;
- ``metric_summary``: per metric the spread of its values and the share within tolerance.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import contourpy
import numpy as np
from scipy import stats

from ddxval.compare.pipeline.results import pair_key, simulator_pairs
from ddxval.compare.simulators import REFERENCE, registered
from ddxval.compare.sweeps.scales import constant
from ddxval.compare.sweeps.spec import VOLTAGE_AXES, MapSpec, SweepSpec
from ddxval.compare.sweeps.store import SweepStore, metric_column
from ddxval.parameters import PAPER_PARAMETERS

Columns = dict[str, np.ndarray]
BOUNDARY_RESOLUTION = 81
"""Points per map axis on which the side-slip ratio is evaluated for its contour."""
MAX_REDUCED_COMBINATIONS = 4096
"""Beyond this many combinations of reduced axes, the side-slip ratio uses a subset of them."""
STEADY_QUANTITIES = {
    "k": "motor_constant_Nm_per_A",
    "R": "resistance_ohm",
    "B": "viscous_friction_Nm_s_per_rad",
    "r": "wheel_radius_m",
    "l": "half_axle_m",
    "g": "gravity_m_s2",
}
"""Symbols of the steady-state formula -> the RobotParameters fields they are."""


def compared(spec: SweepSpec, rows: Columns) -> list[str]:
    """The simulators compared with the reference in the stored rows."""
    return [name for name in registered()
            if name != REFERENCE and metric_column(name, spec.metrics[0]) in rows]  # fmt: skip


PAIR_PREFIX = "pair."


def compared_pairs(spec: SweepSpec, rows: Columns) -> list[str]:
    """The pairs of compared simulators (``pair.<first>.<second>``, ``results.pair_key``) whose
    metrics between them are in the stored rows: with three or more simulators."""
    names = compared(spec, rows)
    return [pair_key(a, b) for a, b in simulator_pairs(names)
            if metric_column(pair_key(a, b), spec.metrics[0]) in rows]  # fmt: skip


def key_metrics(spec: SweepSpec, key: str, metrics: Sequence[str]) -> tuple[str, ...]:
    """Those of ``metrics`` that ``key`` (a simulator, or a pair of them) has a column of: a
    pair has the computed metrics only (no budget, no share off the floor)."""
    if key.startswith(PAIR_PREFIX):
        return tuple(m for m in metrics if m in spec.metrics)
    return tuple(metrics)


def versus(key: str) -> str:
    """What a column set compares: "<simulator> vs reference", or "<first> vs <second>"."""
    if key.startswith(PAIR_PREFIX):
        first, second = key.removeprefix(PAIR_PREFIX).split(".")
        return f"{first} vs {second}"
    return f"{key} vs {REFERENCE}"


def design_rows(spec: SweepSpec, store: SweepStore) -> Columns:
    """The stored rows of the design's points (one per point, in design order), by column."""
    order = {point.hash: point.index for point in spec.points()}
    table = store.read()
    hashes = table.column("hash").to_pylist()
    keep = [i for i, h in enumerate(hashes) if h in order]
    keep.sort(key=lambda i: order[hashes[i]])
    taken = table.take(keep)
    return {name: np.asarray(taken.column(name).to_numpy(zero_copy_only=False))
            for name in taken.column_names}  # fmt: skip


@dataclass(frozen=True)
class Boundary:
    """v omega / (mu g) on a fine grid of a map's axes (the worst case of reduced axes)."""

    x: np.ndarray
    y: np.ndarray
    ratio: np.ndarray


@dataclass(frozen=True)
class AgreementMap:
    """One metric over two grid axes (module docstring).

    Attributes:
        spec: the map's declaration.
        simulator: the simulator compared with the reference, or the pair of simulators
            compared with each other (``pair.<first>.<second>``; ``versus`` says which).
        metric: the metric key.
        x, y: the axes' grid values, shapes (nx,), (ny,).
        values: the worst case per cell, shape (ny, nx); NaN where no point has a value.
        failed: failed points per cell, shape (ny, nx).
        points: points per cell, shape (ny, nx).
        tolerance: the user's tolerance of this metric, or None.
        boundary: the side-slip ratio for the contour v omega = mu g, or None.
        boundary_note: why there is no boundary ("" if there is one).
    """

    spec: MapSpec
    simulator: str
    metric: str
    x: np.ndarray
    y: np.ndarray
    values: np.ndarray
    failed: np.ndarray
    points: np.ndarray
    tolerance: float | None
    boundary: Boundary | None
    boundary_note: str

    @property
    def within(self) -> np.ndarray:
        """Cells whose worst case is within tolerance (False where unknown)."""
        if self.tolerance is None:
            return np.zeros_like(self.values, dtype=bool)
        with np.errstate(invalid="ignore"):
            return self.values <= self.tolerance


OUTLINE_SUBSAMPLES = 8
"""Samples per cell of the within-tolerance mask whose 0.5 contour runs along cell edges."""


def outline(mask: np.ndarray) -> list[np.ndarray]:
    """The edges around the True cells of ``mask`` (ny, nx), as polylines in cell-index
    coordinates (cell (j, i) spans [j, j + 1] x [i, i + 1]), each of shape (n, 2)."""
    f = OUTLINE_SUBSAMPLES
    padded = np.pad(mask.astype(float), 1)
    fine = np.repeat(np.repeat(padded, f, axis=0), f, axis=1)
    ny, nx = padded.shape
    x = (np.arange(nx * f) + 0.5) / f - 1.0
    y = (np.arange(ny * f) + 0.5) / f - 1.0
    if not mask.any():
        return []
    lines = contourpy.contour_generator(x=x, y=y, z=fine).lines(0.5)
    return [np.asarray(line) for line in lines if len(line) > 1]  # type: ignore[arg-type]


def agreement_map(spec: SweepSpec, rows: Columns, map_spec: MapSpec, simulator: str,
                  metric: str) -> AgreementMap:  # fmt: skip
    """The map of ``metric`` (module docstring) from ``design_rows``."""
    axes = {axis.name: axis for axis in spec.grid}
    x_axis, y_axis = axes[map_spec.x], axes[map_spec.y]
    selected = np.ones(len(rows["hash"]), dtype=bool)
    for name, value in map_spec.at.items():
        selected &= rows[name] == value
    x_index = _indices(rows[map_spec.x][selected], x_axis.values)
    y_index = _indices(rows[map_spec.y][selected], y_axis.values)
    shape = (len(y_axis.values), len(x_axis.values))
    flat = np.ravel_multi_index((y_index, x_index), shape)
    column = rows[metric_column(simulator, metric)][selected].astype(float)
    values = np.full(shape[0] * shape[1], np.nan)
    np.fmax.at(values, flat, column)
    failed = np.bincount(flat, weights=rows["failed"][selected].astype(float),
                         minlength=values.size)  # fmt: skip
    count = np.bincount(flat, minlength=values.size)
    boundary, note = _boundary(spec, map_spec, x_axis.values, y_axis.values)
    return AgreementMap(map_spec, simulator, metric, np.array(x_axis.values, dtype=object),
                        np.array(y_axis.values, dtype=object), values.reshape(shape),
                        failed.reshape(shape).astype(int), count.reshape(shape),
                        spec.tolerances.get(metric), boundary, note)  # fmt: skip


def _indices(values: np.ndarray, grid: Sequence[object]) -> np.ndarray:
    lookup = {value: i for i, value in enumerate(grid)}
    return np.array([lookup[v] for v in values.tolist()], dtype=int)


# -- the no-side-slip boundary ------------------------------------------------------------------


def side_slip_ratio(U1: np.ndarray, U2: np.ndarray, mu: np.ndarray,
                    **quantities: np.ndarray | float) -> np.ndarray:  # fmt: skip
    """v omega / (mu g) of the steady circle (module docstring), elementwise.

    Args:
        U1, U2: left and right motor voltages, V.
        mu: friction coefficient.
        quantities: k, R, B, r, l, g (``STEADY_QUANTITIES``; the paper's values if absent).
    """
    q = {symbol: quantities.get(symbol, getattr(PAPER_PARAMETERS, name))
         for symbol, name in STEADY_QUANTITIES.items()}  # fmt: skip
    speed_per_volt = q["k"] / (q["R"] * q["B"] + q["k"] ** 2)
    w1, w2 = np.asarray(U1) * speed_per_volt, np.asarray(U2) * speed_per_volt
    v = q["r"] * (w1 + w2) / 2.0
    omega = q["r"] * (w2 - w1) / (2.0 * q["l"])
    return np.abs(v * omega) / (np.asarray(mu) * q["g"])


def _steady_inputs(spec: SweepSpec, values: Mapping[str, object]) -> dict[str, object] | str:
    """The steady-state formula's inputs for axis values over the base, or why there are none."""
    base = spec.base
    inputs: dict[str, object] = {"mu": base.get("mu", PAPER_PARAMETERS.friction_coefficient)}
    for symbol, name in STEADY_QUANTITIES.items():
        inputs[symbol] = base.get("parameters", {}).get(name, getattr(PAPER_PARAMETERS, name))  # type: ignore[union-attr]
    for axis, side in VOLTAGE_AXES.items():
        profile = base.get(side, {})
        if isinstance(profile, dict) and profile.get("type") == "constant":
            inputs[axis] = profile.get("voltage_V")
    fields = {name: symbol for symbol, name in STEADY_QUANTITIES.items()}
    for axis, value in values.items():
        if axis in VOLTAGE_AXES:
            inputs[axis] = value
        elif axis in (f"{side}.voltage_V" for side in VOLTAGE_AXES.values()):
            inputs["U1_V" if axis.startswith("left") else "U2_V"] = value
        elif axis == "mu":
            inputs["mu"] = value
        elif axis.startswith("parameters.") and axis.removeprefix("parameters.") in fields:
            inputs[fields[axis.removeprefix("parameters.")]] = value
    for axis, side in VOLTAGE_AXES.items():
        if inputs.get(axis) is None:
            return f"the base's {side} is not constant: there is no steady circle"
    return inputs


def _boundary(spec: SweepSpec, map_spec: MapSpec, x_values: Sequence[object],
              y_values: Sequence[object]) -> tuple[Boundary | None, str]:  # fmt: skip
    if any(isinstance(v, str) for v in (*x_values, *y_values)):
        return None, "an axis of text values"
    x = np.linspace(min(x_values), max(x_values), BOUNDARY_RESOLUTION)  # type: ignore[type-var]
    y = np.linspace(min(y_values), max(y_values), BOUNDARY_RESOLUTION)  # type: ignore[type-var]
    gx, gy = np.meshgrid(x, y)
    reduced = [a for a in spec.grid if a.name not in (map_spec.x, map_spec.y, *map_spec.at)]
    combos: list[dict[str, object]] = [
        dict(zip([a.name for a in reduced], values, strict=True))
        for values in itertools.product(*(a.values for a in reduced))
    ]
    if spec.random is not None:
        samples = spec.random.samples
        combos = [c | {a.name: float(row[j]) for j, a in enumerate(spec.random.axes)}
                  for c in combos for row in samples]  # fmt: skip
    if len(combos) > MAX_REDUCED_COMBINATIONS:
        step = math.ceil(len(combos) / MAX_REDUCED_COMBINATIONS)
        combos = combos[::step]
    ratio = np.zeros_like(gx)
    for combo in combos:
        inputs = _steady_inputs(spec, {**combo, **map_spec.at, map_spec.x: gx, map_spec.y: gy})
        if isinstance(inputs, str):
            return None, inputs
        if any(isinstance(v, str) for v in inputs.values()):
            return None, "a text value where the steady state needs a number"
        U1, U2, mu = inputs.pop("U1_V"), inputs.pop("U2_V"), inputs.pop("mu")
        ratio = np.fmax(ratio, side_slip_ratio(U1, U2, mu, **inputs))  # type: ignore[arg-type]
    return Boundary(x, y, ratio), ""


# -- distributions and sensitivities ------------------------------------------------------------


@dataclass(frozen=True)
class MetricSummary:
    """The spread of one metric over a sweep's successful points."""

    simulator: str
    metric: str
    count: int
    minimum: float
    median: float
    p95: float
    maximum: float
    tolerance: float | None
    within: int


def metric_summary(spec: SweepSpec, rows: Columns, simulator: str,
                   metric: str) -> MetricSummary:  # fmt: skip
    values = rows[metric_column(simulator, metric)].astype(float)
    values = values[np.isfinite(values)]
    tolerance = spec.tolerances.get(metric)
    if values.size == 0:
        return MetricSummary(simulator, metric, 0, *[math.nan] * 4, tolerance, 0)  # type: ignore[arg-type]
    low, median, p95, high = np.percentile(values, [0, 50, 95, 100])
    within = int(np.sum(values <= tolerance)) if tolerance is not None else 0
    return MetricSummary(simulator, metric, int(values.size), float(low), float(median),
                         float(p95), float(high), tolerance, within)  # fmt: skip


def numeric_axes(spec: SweepSpec) -> list[str]:
    """Axes with numbers as values (and more than one of them): those sensitivities apply to."""
    grid = [a.name for a in spec.grid
            if len(a.values) > 1 and not any(isinstance(v, str) for v in a.values)]  # fmt: skip
    return grid + [a.name for a in spec.random_axes]


def sensitivities(spec: SweepSpec, rows: Columns, simulator: str,
                  metrics: Sequence[str]) -> dict[str, dict[str, float]]:  # fmt: skip
    """axis -> metric -> Spearman's rank correlation over the points where both are finite
    (NaN where fewer than 3 points or a constant column).

    A random axis crossed with a grid is correlated within each grid point's samples (ranks
    taken per grid point, then pooled), so that the grid's own effect does not mask it.
    """
    random = {axis.name for axis in spec.random_axes}
    groups = rows["point"].astype(int) // spec.n_random if spec.grid and random else None
    out: dict[str, dict[str, float]] = {}
    for axis in numeric_axes(spec):
        x = rows[axis].astype(float)
        out[axis] = {}
        for metric in metrics:
            y = rows[metric_column(simulator, metric)].astype(float)
            ok = np.isfinite(x) & np.isfinite(y)
            if axis in random and groups is not None:
                out[axis][metric] = _within_groups(x, y, ok, groups)
            elif ok.sum() < 3 or constant(x[ok]) or constant(y[ok]):
                out[axis][metric] = math.nan
            else:
                out[axis][metric] = float(stats.spearmanr(x[ok], y[ok]).statistic)
    return out


def _within_groups(x: np.ndarray, y: np.ndarray, ok: np.ndarray, groups: np.ndarray) -> float:
    """Pearson's correlation of the ranks of x and y taken within each group, centred."""
    xs, ys = [], []
    for group in np.unique(groups[ok]):
        member = ok & (groups == group)
        if member.sum() < 3:
            continue
        rx, ry = stats.rankdata(x[member]), stats.rankdata(y[member])
        xs.append(rx - rx.mean())
        ys.append(ry - ry.mean())
    if not xs:
        return math.nan
    rx, ry = np.concatenate(xs), np.concatenate(ys)
    scale = math.sqrt(float(rx @ rx) * float(ry @ ry))
    return float(rx @ ry) / scale if scale > 0 else math.nan
