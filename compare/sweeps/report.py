"""The report of a sweep: agreement maps and distributions as PNG, Markdown and CSV tables.

``write_sweep_report`` reads the sweep's stored rows (``agreement.design_rows``) and
builds, in a temporary directory renamed into place when complete (``ddxval.files``):

- ``report.md``: the sweep (file, axes, options, versions), how much of the design is done and
  failed, for each tolerance the share of points within it, the maps, the metric summary, the
  sensitivity of each metric to each axis (Spearman's rank correlation), and the failures;
- with budgets, the share of points whose budget closes and every open point with its largest
  remaining cause (``budget.open_cause`` of the store), also as ``open_budgets.csv``;
- ``summary.csv`` and ``sensitivity.csv``: those two tables;
- ``figures/map_<axes>__<simulator>.png``: per map and compared simulator (and, with three
  or more simulators, per pair of compared ones, ``map_<axes>__pair_<first>_<second>.png``,
  the metrics between the two), one panel per metric: the worst case per
  cell, the user's tolerance as a solid contour, v omega = mu g (where the paper's no-side-slip
  assumption fails) dashed, failed cells crossed;
- ``figures/distribution__<simulator>.png`` (and ``distribution__pair_<first>_<second>.png``):
  a histogram per metric, its tolerance marked.
"""

from __future__ import annotations

import csv
import io
import math
from collections import Counter
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from ddxval import fonts
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.suite import run_info
from ddxval.compare.sweeps.agreement import (
    AgreementMap,
    Columns,
    agreement_map,
    compared,
    compared_pairs,
    design_rows,
    key_metrics,
    metric_summary,
    outline,
    sensitivities,
    versus,
)
from ddxval.compare.sweeps.scales import (
    COLORMAP,
    color_norm,
    histogram_bins,
    metric_label,
    metric_unit,
)
from ddxval.compare.sweeps.spec import OFF_CONTACT, SweepSpec
from ddxval.compare.sweeps.store import SweepStore, metric_column
from ddxval.files import atomic_directory, save_figure, write_bytes_atomically

FIGURES = "figures"
NO_VALUE = "#c8c8c8"
"""Cells without a value (the metric does not apply, or every point failed)."""
DPI = 100
PANEL_IN = (5.2, 4.2)
MAX_FAILURES_LISTED = 20
MAX_OPEN_LISTED = 200
"""Open budgets listed in report.md (``open_budgets.csv`` has every one)."""


def _positions(values: np.ndarray) -> tuple[np.ndarray, list[str] | None]:
    """Plot coordinates of grid values: the numbers, or indices with labels for text values."""
    if any(isinstance(v, str) for v in values):
        return np.arange(len(values), dtype=float), [str(v) for v in values]
    return values.astype(float), None


def _edges(centres: np.ndarray) -> np.ndarray:
    if centres.size == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    middle = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - middle[0]], middle, [2 * centres[-1] - middle[-1]]])


def draw_map(ax: Axes, fig: Figure, item: AgreementMap) -> None:
    """One map panel: cells, tolerance contour, side-slip boundary, failed cells."""
    x, x_labels = _positions(item.x)
    y, y_labels = _positions(item.y)
    x_edges, y_edges = _edges(x), _edges(y)
    cmap = colormaps[COLORMAP].with_extremes(bad=NO_VALUE)
    mesh = ax.pcolormesh(x_edges, y_edges, np.ma.masked_invalid(item.values), cmap=cmap,
                         norm=color_norm(item.values, item.metric), shading="flat")  # fmt: skip
    fig.colorbar(mesh, ax=ax, label=metric_label(item.metric), shrink=0.9)
    for line in outline(item.within):
        ax.plot(np.interp(line[:, 0], np.arange(len(x_edges)), x_edges),
                np.interp(line[:, 1], np.arange(len(y_edges)), y_edges),
                color="white", linewidth=2.2)  # fmt: skip
    if item.boundary is not None:
        b = item.boundary
        if b.ratio.min() < 1.0 < b.ratio.max():
            ax.contour(b.x, b.y, b.ratio, levels=[1.0], colors="red", linewidths=1.8,
                       linestyles="dashed")  # fmt: skip
    gy, gx = np.nonzero(item.failed)
    if gx.size:
        ax.plot(x[gx], y[gy], "x", color="red", markersize=9, mew=2, linestyle="")
    ax.set_xlabel(item.spec.x)
    ax.set_ylabel(item.spec.y)
    if x_labels:
        ax.set_xticks(x, x_labels)
    if y_labels:
        ax.set_yticks(y, y_labels)
    ax.set_title(item.metric, fontsize="medium")


@fonts.drawing
def plot_map(maps: Sequence[AgreementMap], path: Path) -> Path:
    """One figure of a map's metrics, a panel each, with a legend of the lines."""
    fig = Figure(figsize=(PANEL_IN[0] * len(maps), PANEL_IN[1] + 0.8), dpi=DPI)
    axes = fig.subplots(1, len(maps), squeeze=False)[0]
    for ax, item in zip(axes, maps, strict=True):
        draw_map(ax, fig, item)
    first = maps[0]
    tolerances = ", ".join(f"{m.metric} <= {m.tolerance:g}" for m in maps if m.tolerance)
    fig.suptitle(fonts.drawable(
                 f"{versus(first.simulator)}: worst case per cell, {first.spec.title}\n"
                 f"white outline: cells within tolerance ({tolerances or 'none given'}); red "
                 "dashed: v omega = mu g (no-side-slip assumption fails beyond); red x: failed "
                 "points; grey: no value"),
                 fontsize="small")  # fmt: skip
    fig.subplots_adjust(left=0.06, right=0.97, bottom=0.14, top=0.82, wspace=0.35)
    return save_figure(fig, path, dpi=DPI)


@fonts.drawing
def plot_distributions(spec: SweepSpec, rows: Columns, simulator: str, path: Path) -> Path:
    """A histogram of each computed metric over the successful points (``simulator`` against
    the reference, or a pair of simulators against each other)."""
    metrics = list(key_metrics(spec, simulator, spec.map_metrics))
    columns = 4
    n_rows = math.ceil(len(metrics) / columns)
    fig = Figure(figsize=(4.0 * columns, 3.0 * n_rows + 0.6), dpi=DPI)
    axes = fig.subplots(n_rows, columns, squeeze=False).ravel()
    for ax, metric in zip(axes, metrics, strict=False):
        values = rows[metric_column(simulator, metric)].astype(float)
        values = values[np.isfinite(values)]
        if values.size:
            ax.hist(values, bins=histogram_bins(values), color="#4c72b0")
        tolerance = spec.tolerances.get(metric)
        if tolerance is not None:
            ax.axvline(tolerance, color="red", linestyle="--", label=f"tolerance {tolerance:g}")
            ax.legend(loc="upper right", fontsize="x-small")
        ax.set_title(metric_label(metric), fontsize="small")
        ax.set_ylabel("points")
    for ax in axes[len(metrics) :]:
        ax.set_visible(False)
    fig.suptitle(fonts.drawable(f"{versus(simulator)}: distribution over {spec.name}'s points"),
                 fontsize="medium")  # fmt: skip
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.08, top=0.88, hspace=0.6, wspace=0.3)
    return save_figure(fig, path, dpi=DPI)


# -- tables ---------------------------------------------------------------------------------------


def _number(value: float) -> str:
    return "n/a" if value is None or math.isnan(value) else f"{value:.3g}"


def _table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(v).replace("|", "\\|").replace("\n", " ") for v in row)
              + " |" for row in rows]  # fmt: skip
    return [*lines, ""]


def _csv(header: Sequence[str], rows: Sequence[Sequence[object]]) -> bytes:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue().encode()


def summary_rows(spec: SweepSpec, rows: Columns, simulators: Sequence[str]) -> list[list[object]]:
    """Per simulator (or pair of simulators, ``agreement.compared_pairs``) and metric: the
    spread of its values and the share within tolerance."""
    out: list[list[object]] = []
    for simulator in simulators:
        for metric in key_metrics(spec, simulator, spec.map_metrics):
            s = metric_summary(spec, rows, simulator, metric)
            share = f"{s.within} of {s.count}" if s.tolerance is not None else ""
            out.append([simulator, metric, metric_unit(metric), s.count, _number(s.minimum),
                        _number(s.median), _number(s.p95), _number(s.maximum),
                        "" if s.tolerance is None else f"{s.tolerance:g}", share])  # fmt: skip
    return out


SUMMARY_HEADER = ("simulator", "metric", "unit", "points", "min", "median", "p95", "max",
                  "tolerance", "within tolerance")  # fmt: skip


def _options_lines(spec: SweepSpec) -> list[str]:
    lines = [f"- file: `{Path(spec.source).name}`; {spec.size} points, chunks of {spec.chunk_size}"]
    for axis in spec.grid:
        shown = ", ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in axis.values)
        lines.append(f"- grid axis `{axis.name}`: {shown}")
    for axis in spec.random_axes:
        params = ", ".join(f"{k} = {v:g}" for k, v in axis.parameters.items())
        bounds = f", bounds [{axis.low:g}, {axis.high:g}]" if math.isfinite(
            axis.low) or math.isfinite(axis.high) else ""  # fmt: skip
        lines.append(f"- random axis `{axis.name}`: {axis.distribution} ({params}{bounds})")
    if spec.random is not None:
        lines.append(f"- random design: {spec.random.design}, {spec.random.points} samples, "
                     f"seed {spec.random.seed}, crossed with every grid point")  # fmt: skip
    left_out = [m for m in METRICS if m not in spec.metrics]
    lines.append(f"- metrics computed: {', '.join(spec.metrics)}"
                 + (f" (not computed: {', '.join(left_out)})" if left_out else ""))  # fmt: skip
    lines.append(f"- numerical uncertainties: {'yes' if spec.uncertainty else 'no'}; "
                 f"error budgets: {'yes' if spec.budget else 'no'}")  # fmt: skip
    return [*lines, ""]


def _failures(rows: Columns) -> list[str]:
    failed = np.flatnonzero(rows["failed"].astype(bool))
    if failed.size == 0:
        return ["No point failed.", ""]
    messages = Counter(str(rows["failure"][i]).split("\n")[0].split(": ", 1)[-1][:160]
                       for i in failed)  # fmt: skip
    lines = [f"{failed.size} points failed (each recorded with its message in the store):", ""]
    table = [[count, message] for message, count in messages.most_common(MAX_FAILURES_LISTED)]
    lines += _table(("points", "first failure message (scenario name aside)"), table)
    first = [f"`{rows['name'][i]}`" for i in failed[:MAX_FAILURES_LISTED]]
    return [*lines, "Failed points: " + ", ".join(first)
            + (" ..." if failed.size > MAX_FAILURES_LISTED else ""), ""]  # fmt: skip


OPEN_HEADER = ("point", "residual (m)", "closure tolerance (m)", "uncertainty (m)",
               "off contact (MuJoCo)", "largest remaining cause")  # fmt: skip


def _budget_lines(spec: SweepSpec, rows: Columns, built: Path) -> list[str]:
    """Section "Where the budget closes": the closed share and every open point (and its CSV)."""
    if not spec.budget:
        return []
    closed = np.array([c is True or c == 1 for c in rows["budget.closed"]], dtype=bool)
    known = np.array([c is not None and not (isinstance(c, float) and math.isnan(c))
                      for c in rows["budget.closed"]], dtype=bool)  # fmt: skip
    count = int(known.sum())
    share = 100.0 * closed.sum() / count if count else math.nan
    lines = ["## Where the budget closes", "",
             f"The error budget closes at {int(closed.sum())} of {count} points with a budget "
             f"({share:.1f}%): its residual within its closure tolerance, the larger of a "
             "floor and a multiple of the comparison's own uncertainty.", ""]  # fmt: skip
    open_rows = [i for i in np.flatnonzero(known & ~closed)]
    axes = [axis.name for axis in (*spec.grid, *spec.random_axes)]
    off = rows.get(f"mujoco.{OFF_CONTACT}")
    table = [[", ".join(f"{a} = {_value(rows[a][i])}" for a in axes),
              _number(rows["budget.residual_m"][i]), _number(rows["budget.tolerance_m"][i]),
              _number(rows["budget.uncertainty_m"][i]),
              _number(off[i]) if off is not None else "n/a",
              str(rows["budget.open_cause"][i])] for i in open_rows]  # fmt: skip
    write_bytes_atomically(built / "open_budgets.csv", _csv(OPEN_HEADER, table))
    if not table:
        return [*lines, "No budget is open.", ""]
    lines += [f"Open budgets ({len(table)}, also in [open_budgets.csv](open_budgets.csv)), "
              "with the largest remaining cause of each:", ""]  # fmt: skip
    lines += _table(OPEN_HEADER, table[:MAX_OPEN_LISTED])
    if len(table) > MAX_OPEN_LISTED:
        lines += [f"... and {len(table) - MAX_OPEN_LISTED} more in open_budgets.csv.", ""]
    return lines


def _value(value: object) -> str:
    return f"{value:g}" if isinstance(value, float | np.floating) else str(value)


def _agreement_lines(spec: SweepSpec, rows: Columns, simulators: list[str],
                     built: Path) -> list[str]:  # fmt: skip
    """Section "Where the twin agrees": the share within tolerance, and the maps drawn."""
    lines = ["## Where the twin agrees", ""]
    for simulator in simulators:
        for metric, tolerance in spec.tolerances.items():
            if metric not in key_metrics(spec, simulator, (metric,)):
                continue
            s = metric_summary(spec, rows, simulator, metric)
            share = 100.0 * s.within / s.count if s.count else math.nan
            lines.append(f"- {versus(simulator)}: {metric} <= {tolerance:g} at {s.within} of "
                         f"{s.count} points with a value ({share:.1f}%)")  # fmt: skip
    lines.append("")
    for map_spec in spec.maps:
        for simulator in simulators:
            metrics = key_metrics(spec, simulator, map_spec.metrics)
            if not metrics:
                continue
            maps = [agreement_map(spec, rows, map_spec, simulator, metric) for metric in metrics]
            figure = f"{FIGURES}/map_{map_spec.slug}__{simulator.replace('.', '_')}.png"
            plot_map(maps, built / figure)
            lines += [f"### {versus(simulator)}: {map_spec.title}", "", f"![map]({figure})", ""]
            notes = {m.boundary_note for m in maps if m.boundary_note}
            for note in sorted(notes):
                lines.append(f"- no v omega = mu g boundary: {note}")
            boundary = maps[0].boundary
            if boundary is not None:
                beyond = float(np.mean(boundary.ratio > 1.0)) * 100
                lines.append(f"- the no-side-slip assumption fails (v omega > mu g) on "
                             f"{beyond:.0f}% of this map's area")  # fmt: skip
            lines.append("")
    return lines


def _sensitivity_lines(spec: SweepSpec, rows: Columns, simulators: list[str],
                       built: Path) -> list[str]:  # fmt: skip
    """Section "Sensitivity" (and its CSV file)."""
    lines = ["## Sensitivity", "",
             "Spearman's rank correlation of each metric with each axis over the points "
             "where both have a value (+1: the metric grows with the axis); a random axis "
             "crossed with a grid within each grid point's samples.", ""]  # fmt: skip
    sensitivity_rows: list[list[object]] = []
    for simulator in simulators:
        table = sensitivities(spec, rows, simulator, key_metrics(spec, simulator, spec.map_metrics))
        for axis, by_metric in table.items():
            cells = [_number(by_metric[m]) if m in by_metric else "" for m in spec.map_metrics]
            sensitivity_rows.append([simulator, axis, *cells])
    header = ("simulator", "axis", *spec.map_metrics)
    lines += _table(header, sensitivity_rows)
    write_bytes_atomically(built / "sensitivity.csv", _csv(header, sensitivity_rows))
    return lines


def write_sweep_report(spec: SweepSpec, store: SweepStore, out_dir: Path) -> Path:
    """Write the sweep's report into ``out_dir`` (replacing an earlier one); returns report.md."""
    rows = design_rows(spec, store)
    simulators = compared(spec, rows)
    keys = [*simulators, *compared_pairs(spec, rows)]
    out_dir = Path(out_dir)
    with atomic_directory(out_dir) as built:
        (built / FIGURES).mkdir()
        lines = [f"# Sweep `{spec.name}`", ""]
        if spec.description:
            lines += [spec.description, ""]
        done, failed = len(rows["hash"]), int(rows["failed"].astype(bool).sum())
        lines += [f"{done} of {spec.size} points done, {failed} failed.", ""]
        lines += ["## The sweep", "", *_options_lines(spec)]
        info = run_info()
        lines += _table(("fact", "value"), [[k, f"`{v}`"] for k, v in info.items()
                                            if k != "date"])  # fmt: skip
        lines += _agreement_lines(spec, rows, keys, built)
        lines += _budget_lines(spec, rows, built)
        lines += ["## Metrics", ""]
        summary = summary_rows(spec, rows, keys)
        lines += _table(SUMMARY_HEADER, summary)
        write_bytes_atomically(built / "summary.csv", _csv(SUMMARY_HEADER, summary))
        for key in keys:
            figure = f"{FIGURES}/distribution__{key.replace('.', '_')}.png"
            plot_distributions(spec, rows, key, built / figure)
            lines += [f"![distributions]({figure})", ""]
        lines += _sensitivity_lines(spec, rows, keys, built)
        lines += ["## Failures", "", *_failures(rows)]
        write_bytes_atomically(built / "report.md", "\n".join(lines).encode())
    return out_dir / "report.md"
