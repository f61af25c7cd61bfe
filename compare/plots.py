"""PNG figures of one comparison: a 2x2 panel per scenario and the seed paper's Figs. 4, 5 and 6.

Every function takes ``ComparisonResult``s and a path, draws both simulators overlaid, writes the
PNG to a temporary name beside ``path``, renames it into place and returns
``path``. The reference (bond graph) is always blue solid and MuJoCo orange dashed, except in
Fig. 6, where colour is the friction coefficient and line style the simulator. Sizes are fixed,
``DPI`` times ``SIZE_2X2_IN`` or ``SIZE_1X2_IN`` (no tight bounding box), so pixel sizes are known.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from compare.metrics import common_grid, position_error_m
from compare.results import ComparisonResult
from ddxval.files import save_figure
from ddxval.trajectory import SERIES, Trajectory

DPI = 100
SIZE_2X2_IN = (12.0, 9.0)
SIZE_1X2_IN = (12.0, 5.0)
"""Permissions of a written PNG (a temporary file starts private)."""

REFERENCE_STYLE: dict[str, str] = {"color": "tab:blue", "linestyle": "-"}
MUJOCO_STYLE: dict[str, str] = {"color": "tab:orange", "linestyle": "--"}
REFERENCE_LABEL = "reference (bond graph)"
MUJOCO_LABEL = "MuJoCo"
OVERLAID = "both simulators overlaid"

_LABELS: dict[str, str] = {
    "theta": "heading θ",
    "v": "CM forward speed v",
    "F1": "left-wheel force F1",
}


def _simulators(result: ComparisonResult) -> list[tuple[Trajectory, dict[str, str], str]]:
    return [
        (result.reference, REFERENCE_STYLE, REFERENCE_LABEL),
        (result.mujoco, MUJOCO_STYLE, MUJOCO_LABEL),
    ]


def _title(result: ComparisonResult) -> str:
    scenario = result.scenario
    return f"{scenario.name}: {scenario.description}" if scenario.description else scenario.name


def _axis_label(name: str) -> str:
    return f"{_LABELS.get(name, name)} ({SERIES[name]})"


def _draw_trajectory(ax: Axes, result: ComparisonResult) -> None:
    for trajectory, style, label in _simulators(result):
        ax.plot(trajectory.x, trajectory.y, label=label, **style)
    ax.plot(result.reference.x[0], result.reference.y[0], "ko", markersize=5, label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def _draw_series(ax: Axes, result: ComparisonResult, name: str) -> None:
    for trajectory, style, label in _simulators(result):
        ax.plot(trajectory.t, trajectory.series(name), label=label, **style)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(_axis_label(name))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def _draw_wheel_speeds(ax: Axes, result: ComparisonResult) -> None:
    """w1 (left, circles) and w2 (right, triangles) for both simulators."""
    for trajectory, style, label in _simulators(result):
        every = max(1, trajectory.t.size // 12)
        for name, side, marker in (("w1", "left", "o"), ("w2", "right", "^")):
            ax.plot(
                trajectory.t,
                trajectory.series(name),
                marker=marker,
                markevery=every,
                markersize=4,
                label=f"{label} {name} ({side})",
                **style,
            )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("wheel angular speed (rad/s)")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")


def _draw_position_error(ax: Axes, result: ComparisonResult) -> None:
    t = common_grid(result.reference, result.mujoco)[0].t
    ax.plot(t, position_error_m(result.reference, result.mujoco), color="black")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("position error |MuJoCo - reference| (m)")
    ax.grid(True, alpha=0.3)


def _save(fig: Figure, path: Path) -> Path:
    return save_figure(fig, path, dpi=DPI)


def plot_scenario(result: ComparisonResult, path: Path) -> Path:
    """2x2 panel: x-y trajectory, heading, wheel speeds, position error vs time."""
    fig = Figure(figsize=SIZE_2X2_IN, layout="constrained")
    (ax_xy, ax_theta), (ax_wheels, ax_error) = fig.subplots(2, 2)
    _draw_trajectory(ax_xy, result)
    ax_xy.set_title("trajectory")
    _draw_series(ax_theta, result, "theta")
    ax_theta.set_title("heading")
    _draw_wheel_speeds(ax_wheels, result)
    ax_wheels.set_title("wheel speeds")
    _draw_position_error(ax_error, result)
    ax_error.set_title("position error")
    fig.suptitle(_title(result), wrap=True)
    return _save(fig, path)


def plot_paper_fig4(result_10_10: ComparisonResult, path: Path) -> Path:
    """The paper's Fig. 4 (U1 = U2 = 10 V): (a) wheel angular speeds, (b) trajectory."""
    fig = Figure(figsize=SIZE_1X2_IN, layout="constrained")
    ax_wheels, ax_xy = fig.subplots(1, 2)
    _draw_wheel_speeds(ax_wheels, result_10_10)
    ax_wheels.set_title("(a) angular velocities")
    _draw_trajectory(ax_xy, result_10_10)
    ax_xy.set_title("(b) trajectory")
    fig.suptitle(f"Paper Fig. 4, {OVERLAID}: {result_10_10.scenario.name}", wrap=True)
    return _save(fig, path)


def plot_paper_fig5(result_10_15: ComparisonResult, path: Path) -> Path:
    """The paper's Fig. 5 (U1 = 10 V, U2 = 15 V): wheel speeds, trajectory, heading, CM speed."""
    fig = Figure(figsize=SIZE_2X2_IN, layout="constrained")
    (ax_wheels, ax_xy), (ax_theta, ax_v) = fig.subplots(2, 2)
    _draw_wheel_speeds(ax_wheels, result_10_15)
    ax_wheels.set_title("(a) angular velocities")
    _draw_trajectory(ax_xy, result_10_15)
    ax_xy.set_title("(b) trajectory")
    _draw_series(ax_theta, result_10_15, "theta")
    ax_theta.set_title("(c) orientation")
    _draw_series(ax_v, result_10_15, "v")
    ax_v.set_title("(d) velocity of the centre of mass")
    fig.suptitle(f"Paper Fig. 5, {OVERLAID}: {result_10_15.scenario.name}", wrap=True)
    return _save(fig, path)


def plot_paper_fig6(results_mu: Sequence[ComparisonResult], path: Path) -> Path:
    """The paper's Fig. 6: (a) trajectories, (b) left-wheel force F1, one colour per mu.

    Results are drawn in order of increasing friction coefficient; the reference is solid and
    MuJoCo dashed.
    """
    if not results_mu:
        raise ValueError("plot_paper_fig6 needs at least one result")
    ordered = sorted(results_mu, key=lambda result: result.scenario.friction_coefficient)
    colours = matplotlib.colormaps["viridis"](np.linspace(0.0, 0.85, len(ordered)))
    fig = Figure(figsize=SIZE_1X2_IN, layout="constrained")
    ax_xy, ax_force = fig.subplots(1, 2)
    handles: list[Line2D] = []
    for result, colour in zip(ordered, colours, strict=True):
        for trajectory, style, _ in _simulators(result):
            linestyle = style["linestyle"]
            ax_xy.plot(trajectory.x, trajectory.y, color=colour, linestyle=linestyle)
            ax_force.plot(trajectory.t, trajectory.F1, color=colour, linestyle=linestyle)
        mu = result.scenario.friction_coefficient
        handles.append(Line2D([], [], color=colour, label=f"μ = {mu:g}"))
    handles.append(Line2D([], [], color="black", linestyle="-", label=REFERENCE_LABEL))
    handles.append(Line2D([], [], color="black", linestyle="--", label=MUJOCO_LABEL))
    ax_xy.set_aspect("equal", adjustable="datalim")
    ax_xy.set_xlabel("x (m)")
    ax_xy.set_ylabel("y (m)")
    ax_xy.set_title("(a) trajectories")
    ax_xy.grid(True, alpha=0.3)
    ax_xy.legend(handles=handles, loc="best", fontsize="small")
    ax_force.set_xlabel("time (s)")
    ax_force.set_ylabel(_axis_label("F1"))
    ax_force.set_title("(b) left wheel force")
    ax_force.grid(True, alpha=0.3)
    names = ", ".join(result.scenario.name for result in ordered)
    fig.suptitle(f"Paper Fig. 6, {OVERLAID}: {names}", wrap=True)
    return _save(fig, path)
