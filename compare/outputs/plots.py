"""PNG figures of a run: a panel per scenario (with its error budget), and the seed paper's
Figs. 4, 5 and 6 with every simulator overlaid.

Every function takes results and a path, draws every simulator in its own style
(``styles``: the reference blue solid, MuJoCo orange dashed, the budget's aligned
reference green dotted), writes the PNG under a temporary name beside ``path``, renames it into
place and returns ``path``. Sizes are fixed, ``DPI`` times the ``SIZE_*`` inches, so pixel sizes
are known; layouts are fixed fractions (no layout engine: it was the report's slowest part).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import LogFormatterSciNotation, LogLocator

from ddxval import fonts
from ddxval.compare.analysis.budget import Budget
from ddxval.compare.outputs.commands import commands_text
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.outputs.styles import ALIGNED, PAIR_RGB, curves, style
from ddxval.compare.pipeline.results import ScenarioResult
from ddxval.files import save_figure
from ddxval.trajectory import SERIES, Trajectory

DPI = 100
SIZE_SCENARIO_IN = (16.0, 9.0)
SIZE_2X2_IN = (12.0, 9.0)
SIZE_1X2_IN = (12.0, 5.0)
PAIR_GREY = tuple(channel / 255.0 for channel in PAIR_RGB)
"""The colour of the distances between two non-reference simulators, for matplotlib."""

_LABELS: dict[str, str] = {
    "theta": "heading θ",
    "v": "CM forward speed v",
    "F1": "left-wheel force F1",
}


_SUPERSCRIPTS = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
_MATHTEXT = re.compile(r"^\$\\mathdefault\{(.*)\}\$$")


class PowerOfTenFormatter(LogFormatterSciNotation):
    """matplotlib's log-axis labels (10⁻⁵, 2×10⁻⁵, 10⁰) as plain text with Unicode superscripts
    instead of mathtext: the same ticks labelled, drawn without mathtext's parser, which took a
    tenth of every figure's drawing time."""

    def __call__(self, x: float, pos: int | None = None) -> str:
        label = super().__call__(x, pos)
        math = _MATHTEXT.match(label)
        if math is None:
            return label
        text = math.group(1).replace(r"\times", "×")
        text = re.sub(r"\^\{(-?\d+)\}", lambda power: power.group(1).translate(_SUPERSCRIPTS), text)
        return text.replace("-", "\N{MINUS SIGN}", 1) if text.startswith("-") else text


MINOR_TICK_DECADES = 6.0
"""A log axis spanning more decades than this has no minor ticks (matplotlib's own limit is 10)."""


class FewMinorTicks(LogLocator):
    """matplotlib's minor log ticks (2 ... 9 times each power of ten) on an axis spanning at
    most ``MINOR_TICK_DECADES`` decades, none on a wider one: there they crowd the axis, 8 a
    decade and none labelled, and making them took a sixth of a scenario figure's drawing."""

    def tick_values(self, vmin: float, vmax: float) -> np.ndarray:
        if vmin > 0.0 and vmax > 0.0 and abs(np.log10(vmax / vmin)) > MINOR_TICK_DECADES:
            return np.array([])
        return super().tick_values(vmin, vmax)


def _log_y(ax: Axes) -> None:
    """A log-scale y axis labelled by ``PowerOfTenFormatter`` (major and minor ticks)."""
    ax.set_yscale("log")
    ax.yaxis.set_major_formatter(PowerOfTenFormatter())
    ax.yaxis.set_minor_locator(FewMinorTicks(10.0, subs=None))
    ax.yaxis.set_minor_formatter(PowerOfTenFormatter(labelOnlyBase=False))


def _plot(ax: Axes, name: str, x: np.ndarray, y: np.ndarray, **extra: object) -> None:
    s = style(name)
    ax.plot(x, y, color=s.color, linestyle=s.linestyle, label=extra.pop("label", s.label), **extra)


def _finish(ax: Axes, title: str, xlabel: str, ylabel: str, legend: bool = False) -> None:
    # y given: the title sits on the top edge, where matplotlib's automatic placement puts it
    # too (no tick labels are on top), without measuring the axes' extents for it on each draw.
    ax.set_title(title, fontsize="medium", y=1.0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    if legend:  # a fixed corner: "best" searches every data point, and is slow
        ax.legend(loc="upper right", fontsize="x-small")


def _figure_legend(fig: Figure, names: Sequence[str]) -> None:
    """One legend for the whole figure: each curve's style, wheel markers, the start point."""
    handles = [Line2D([], [], color=style(n).color, linestyle=style(n).linestyle,
                      label=style(n).label) for n in names]  # fmt: skip
    handles += [Line2D([], [], color="gray", marker="o", linestyle="", label="w1 (left wheel)"),
                Line2D([], [], color="gray", marker="^", linestyle="", label="w2 (right wheel)"),
                Line2D([], [], color="black", marker="o", linestyle="", label="start")]  # fmt: skip
    fig.legend(handles=handles, loc="upper center", ncols=len(handles), fontsize="small",
               bbox_to_anchor=(0.5, 0.955), frameon=False)  # fmt: skip


def _axis_label(name: str) -> str:
    return f"{_LABELS.get(name, name)} ({SERIES[name]})"


def draw_paths(
    ax: Axes, shown: Sequence[tuple[str, Trajectory]], title: str = "trajectory"
) -> None:
    for name, trajectory in shown:
        _plot(ax, name, trajectory.x, trajectory.y)
    first = shown[0][1]
    ax.plot(first.x[0], first.y[0], "ko", markersize=5)
    ax.set_aspect("equal", adjustable="datalim")
    _finish(ax, title, "x (m)", "y (m)")


def draw_series(ax: Axes, shown: Sequence[tuple[str, Trajectory]], series: str, title: str) -> None:
    for name, trajectory in shown:
        _plot(ax, name, trajectory.t, trajectory.series(series))
    _finish(ax, title, "time (s)", _axis_label(series))


def draw_wheel_speeds(ax: Axes, shown: Sequence[tuple[str, Trajectory]], title: str) -> None:
    """w1 (left, circles) and w2 (right, triangles) of every curve."""
    for name, trajectory in shown:
        every = max(1, trajectory.t.size // 12)
        for series, marker in (("w1", "o"), ("w2", "^")):
            _plot(
                ax,
                name,
                trajectory.t,
                trajectory.series(series),
                marker=marker,
                markevery=every,
                markersize=4,
            )

    _finish(ax, title, "time (s)", "wheel angular speed (rad/s)")


def _draw_errors(ax: Axes, item: ScenarioResult) -> None:
    """Each simulator's distance from the reference in its style; with three or more, the
    distance between every two others in grey, dashed as the second of the pair."""
    for name, (t, distance) in item.position_errors().items():
        _plot(ax, name, t, distance)
    between = item.pair_errors()
    for (first, second), (t, distance) in between.items():
        ax.plot(t, distance, color=PAIR_GREY, linestyle=style(second).linestyle,
                label=f"{style(first).label} - {style(second).label}")  # fmt: skip
    title = "distance from the reference" + (" and between simulators" if between else "")
    _finish(ax, title, "time (s)", "position error (m)", legend=bool(between))


def draw_budget(ax: Axes, budget: Budget) -> None:
    """The remaining gap after each step, log scale, with the closure tolerance."""
    names = ["start", *(step.name for step in budget.steps)]
    gaps = [float(np.hypot(*budget.divergence_m)), *(s.remaining_norm_m for s in budget.steps)]
    positions = np.arange(len(names))
    # The axis spans every bar and the tolerance line (a spin in place ends picometres apart).
    floor = min(1e-10, 0.1 * min([g for g in gaps if g > 0.0] + [budget.tolerance_m]))
    colors = ["tab:gray", *("tab:green" if s.modelled_m > 0 else "tab:gray" for s in budget.steps)]
    ax.bar(positions, [max(g, floor) for g in gaps], color=colors, width=0.6)
    for x, gap in zip(positions, gaps, strict=True):
        ax.text(x, max(gap, floor) * 1.3, format_length(gap, 3), ha="center", fontsize="x-small",
                rotation=90 if len(gaps) > 6 else 0, va="bottom")  # fmt: skip
    ax.axhline(budget.tolerance_m, color="tab:red", linestyle="--", linewidth=1,
               label=f"closure tolerance {format_length(budget.tolerance_m)}")  # fmt: skip
    ax.legend(loc="upper right", fontsize="x-small")
    _log_y(ax)
    ax.set_ylim(floor, max(*gaps, budget.tolerance_m) * 1e3)
    ax.set_xticks(positions, names, rotation=30, ha="right", fontsize="x-small")
    state = "closed" if budget.closed else "OPEN"
    _finish(ax, f"error budget ({state}): gap left after each step", "", "final gap (m)")


def _draw_residual(ax: Axes, item: ScenarioResult) -> None:
    residual = item.budget_residual()
    if residual is None or item.budget is None:
        ax.axis("off")
        return
    t, distance = residual
    _plot(ax, ALIGNED, t, np.maximum(distance, 1e-12),
          label="MuJoCo (dt -> 0) - aligned reference")  # fmt: skip
    ax.axhline(item.budget.tolerance_m, color="tab:red", linestyle="--", linewidth=1,
               label="closure tolerance")  # fmt: skip
    _log_y(ax)
    _finish(ax, "budget residual over the run", "time (s)", "distance (m)", legend=True)


def _title(item: ScenarioResult) -> str:
    s = item.scenario
    title = f"{s.name}: {s.description}" if s.description else s.name
    return fonts.drawable(title if s.robot is None else f"{title} ({commands_text(s)})")


@fonts.drawing
def plot_scenario(item: ScenarioResult, path: Path) -> Path:
    """2x3 panel: path, heading, wheel speeds; errors, budget, budget residual over time."""
    fig = Figure(figsize=SIZE_SCENARIO_IN)
    fig.subplots_adjust(left=0.05, right=0.98, bottom=0.12, top=0.88, wspace=0.28, hspace=0.45)
    (ax_xy, ax_theta, ax_wheels), (ax_error, ax_budget, ax_residual) = fig.subplots(2, 3)
    shown = curves(item)
    if shown:
        draw_paths(ax_xy, shown)
        draw_series(ax_theta, shown, "theta", "heading")
        draw_wheel_speeds(ax_wheels, shown, "wheel speeds")
    _draw_errors(ax_error, item)
    if item.budget is not None:
        draw_budget(ax_budget, item.budget)
    else:
        ax_budget.axis("off")
    _draw_residual(ax_residual, item)
    _figure_legend(fig, [name for name, _ in shown])
    fig.suptitle(_title(item), wrap=True)
    return save_figure(fig, path, dpi=DPI)


@fonts.drawing
def plot_paper_fig4(item: ScenarioResult, path: Path) -> Path:
    """The paper's Fig. 4 (U1 = U2 = 10 V): (a) wheel angular speeds, (b) trajectory."""
    fig = Figure(figsize=SIZE_1X2_IN)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12, top=0.82, wspace=0.25)
    ax_wheels, ax_xy = fig.subplots(1, 2)
    shown = curves(item)
    draw_wheel_speeds(ax_wheels, shown, "(a) angular velocities")
    draw_paths(ax_xy, shown, "(b) trajectory")
    _figure_legend(fig, [name for name, _ in shown])
    fig.suptitle(fonts.drawable(f"Paper Fig. 4, every simulator: {item.scenario.name}"))
    return save_figure(fig, path, dpi=DPI)


@fonts.drawing
def plot_paper_fig5(item: ScenarioResult, path: Path) -> Path:
    """The paper's Fig. 5 (U1 = 10 V, U2 = 15 V): wheel speeds, trajectory, heading, CM speed."""
    fig = Figure(figsize=SIZE_2X2_IN)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.07, top=0.89, wspace=0.25, hspace=0.3)
    (ax_wheels, ax_xy), (ax_theta, ax_v) = fig.subplots(2, 2)
    shown = curves(item)
    draw_wheel_speeds(ax_wheels, shown, "(a) angular velocities")
    draw_paths(ax_xy, shown, "(b) trajectory")
    draw_series(ax_theta, shown, "theta", "(c) orientation")
    draw_series(ax_v, shown, "v", "(d) velocity of the centre of mass")
    _figure_legend(fig, [name for name, _ in shown])
    fig.suptitle(fonts.drawable(f"Paper Fig. 5, every simulator: {item.scenario.name}"))
    return save_figure(fig, path, dpi=DPI)


@fonts.drawing
def plot_paper_fig6(items: Sequence[ScenarioResult], path: Path) -> Path:
    """The paper's Fig. 6: (a) trajectories, (b) left-wheel force F1, one colour per mu.

    Drawn in order of increasing friction coefficient; line style says the simulator.
    """
    if not items:
        raise ValueError("plot_paper_fig6 needs at least one result")
    ordered = sorted(items, key=lambda item: item.scenario.friction_coefficient)
    colours = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, len(ordered)))
    fig = Figure(figsize=SIZE_1X2_IN)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.12, top=0.86, wspace=0.25)
    ax_xy, ax_force = fig.subplots(1, 2)
    handles: list[Line2D] = []
    names: list[str] = []
    for item, colour in zip(ordered, colours, strict=True):
        for name, trajectory in curves(item):
            if name == ALIGNED:
                continue
            linestyle = style(name).linestyle
            ax_xy.plot(trajectory.x, trajectory.y, color=colour, linestyle=linestyle)
            ax_force.plot(trajectory.t, trajectory.F1, color=colour, linestyle=linestyle)
            if name not in names:
                names.append(name)
        handles.append(
            Line2D([], [], color=colour, label=f"μ = {item.scenario.friction_coefficient:g}")
        )
    handles += [Line2D([], [], color="black", linestyle=style(n).linestyle, label=style(n).label)
                for n in names]  # fmt: skip
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.legend(handles=handles, loc="best", fontsize="x-small")
    _finish(ax_xy, "(a) trajectories", "x (m)", "y (m)", legend=False)
    _finish(ax_force, "(b) left wheel force", "time (s)", _axis_label("F1"), legend=False)
    names = ", ".join(i.scenario.name for i in ordered)
    fig.suptitle(fonts.drawable(f"Paper Fig. 6, every simulator: {names}"), wrap=True)
    return save_figure(fig, path, dpi=DPI)
