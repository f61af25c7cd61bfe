"""One Rerun recording for the whole comparison suite, with a blueprint of one tab per scenario.

Entity tree, for each scenario ``<s>`` and simulator ``<sim>`` (``reference`` or ``mujoco``):

- ``/<s>/scene``: the 3D world, right-handed, z up, metres.
- ``/<s>/scene/<sim>/robot``: the robot's pose (``Transform3D``, one row per sample).
- ``/<s>/scene/<sim>/robot/{chassis,wheel_left,wheel_right,heading}``: static geometry in the
  body frame (x forward, y left, z up, origin on the ground below the axle midpoint).
- ``/<s>/scene/<sim>/path``: the whole centre-of-mass path, static, thin and dimmed.
- ``/<s>/scene/<sim>/trail``: the path as one short segment per sample; the 3D view shows every
  segment up to the time cursor, so the trail grows as time runs (no per-sample line strip).
- ``/<s>/series/<name>/<sim>``: wheel speeds, currents, wheel forces and heading.
- ``/<s>/series/position_error``, ``/<s>/series/heading_error``: MuJoCo against the reference.
- ``/<s>/metrics``: Markdown table of the metrics beside both simulators' numerical uncertainty.

Everything that varies is sent in columns on the ``sim_time`` duration timeline (seconds).
The reference is drawn in blue, MuJoCo in orange, in the 3D scene and in every plot.
"""

from __future__ import annotations

import math
import os
import uuid
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from compare.metrics import common_grid, heading_error_rad, position_error_m
from compare.results import ComparisonResult
from ddxval.parameters import RobotParameters
from ddxval.trajectory import SERIES, Trajectory

TIMELINE = "sim_time"
"""The duration timeline every sample is logged on, seconds of simulated time."""

Color = tuple[int, int, int]

SIMULATORS: tuple[str, ...] = ("reference", "mujoco")
COLORS: dict[str, Color] = {"reference": (31, 119, 180), "mujoco": (255, 127, 14)}
"""Reference blue, MuJoCo orange (matplotlib's first two cycle colours)."""
ERROR_COLOR: Color = (90, 90, 90)
"""Series comparing the two simulators (position and heading error), dark grey."""
LABELS: dict[str, str] = {"reference": "reference (bond graph)", "mujoco": "MuJoCo"}
FILL_MODES: dict[str, str] = {"reference": "solid", "mujoco": "densewireframe"}
"""MuJoCo's robot is drawn as a wireframe so that it stays visible where the two coincide."""

CHASSIS_LENGTH_M = 0.2
"""Drawn chassis: a box 0.2 m long (along x), 0.04 m tall, spanning the axle between the wheels."""
CHASSIS_HEIGHT_M = 0.04
WHEEL_WIDTH_M = 0.02
"""Drawn wheel thickness; the wheel radius and the axle half-length come from the parameters."""

TRAJECTORY_SERIES: tuple[str, ...] = ("w1", "w2", "i1", "i2", "F1", "F2", "theta")
"""The ``Trajectory`` series plotted for both simulators."""
PLOT_ROWS: tuple[tuple[str, ...], ...] = (
    ("w1", "w2"),
    ("i1", "i2"),
    ("F1", "F2"),
    ("theta", "position_error", "heading_error"),
)
"""The time-series views of a scenario tab, row by row."""
PLOT_TITLES: dict[str, str] = {
    "w1": "left wheel speed w1",
    "w2": "right wheel speed w2",
    "i1": "left motor current i1",
    "i2": "right motor current i2",
    "F1": "left wheel force F1",
    "F2": "right wheel force F2",
    "theta": "heading",
    "position_error": "pos. error",
    "heading_error": "head. error",
}
ERROR_UNITS: dict[str, str] = {"position_error": "m", "heading_error": "rad"}


def write_recording(
    results: Sequence[ComparisonResult], path: Path, *, application_id: str = "ddxval"
) -> Path:
    """Write one .rrd holding every scenario of ``results`` and the default blueprint.

    The file is written under a temporary name next to ``path`` and renamed when complete.
    Returns ``path``.
    """
    if not results:
        raise ValueError("write_recording needs at least one ComparisonResult")
    names = [result.scenario.name for result in results]
    if len(set(names)) != len(names):
        raise ValueError(f"scenario names must be unique, got {names}")
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    try:
        _save(results, tmp, application_id)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _save(results: Sequence[ComparisonResult], file: Path, application_id: str) -> None:
    """Log everything through a recording stream of our own (not the global one) into ``file``."""
    recording = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    try:
        recording.save(file, default_blueprint=suite_blueprint(results))
        recording.send_recording_name("ddxval comparison suite")
        for result in results:
            _log_result(recording, result)
    finally:
        recording.disconnect()  # flushes and closes the file


def suite_blueprint(
    results: Sequence[ComparisonResult], *, active: str | None = None
) -> rrb.Blueprint:
    """One tab per scenario, named after it; ``active`` names the tab shown first (default: first).

    Side panels start collapsed and the time panel shows ``sim_time``, paused.
    """
    names = [result.scenario.name for result in results]
    active_index = 0 if active is None else names.index(active)
    tabs = rrb.Tabs(*(scenario_tab(result) for result in results), active_tab=active_index)
    return rrb.Blueprint(
        tabs,
        rrb.TimePanel(timeline=TIMELINE, play_state="paused", state="collapsed"),
        collapse_panels=True,
    )


def scenario_tab(result: ComparisonResult) -> rrb.Container:
    """3D scene over the metrics on the left; wheel, motor and error plots on the right."""
    scenario = result.scenario.name
    scene = rrb.Spatial3DView(
        name="both robots (reference blue, MuJoCo orange)",
        origin=f"/{scenario}/scene",
        eye_controls=_overview_eye(result),
        time_ranges=rrb.VisibleTimeRange(
            TIMELINE,
            start=rrb.TimeRangeBoundary.infinite(),
            end=rrb.TimeRangeBoundary.cursor_relative(),
        ),
    )
    metrics = rrb.TextDocumentView(name="metrics", origin=f"/{scenario}/metrics")
    rows = [rrb.Horizontal(*(_plot_view(scenario, name) for name in row)) for row in PLOT_ROWS]
    return rrb.Horizontal(
        rrb.Vertical(scene, metrics, row_shares=[3, 2]),
        rrb.Vertical(*rows),
        column_shares=[1, 1],
        name=scenario,
    )


def _overview_eye(result: ComparisonResult) -> rrb.EyeControls3D:
    """An orbit camera south of both paths and above them, looking at their centre."""
    x = np.concatenate([result.reference.x, result.mujoco.x])
    y = np.concatenate([result.reference.y, result.mujoco.y])
    centre = [(x.min() + x.max()) / 2, (y.min() + y.max()) / 2, 0.0]
    extent = max(float(np.ptp(x)), float(np.ptp(y)), 0.5)
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=[centre[0], centre[1] - 0.9 * extent, 1.0 * extent],
        look_target=centre,
        eye_up=[0.0, 0.0, 1.0],
    )


def _plot_view(scenario: str, name: str) -> rrb.TimeSeriesView:
    unit = ERROR_UNITS.get(name) or SERIES[name]
    return rrb.TimeSeriesView(
        name=f"{PLOT_TITLES[name]} ({unit})",
        origin=f"/{scenario}/series/{name}",
        plot_legend=rrb.PlotLegend(visible=False),
    )


def sim_time(t_s: np.ndarray) -> rr.TimeColumn:
    """The ``sim_time`` index column of sample times ``t_s`` (s), rounded to whole nanoseconds."""
    nanoseconds = np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=nanoseconds.astype("timedelta64[ns]"))


def _log_result(recording: rr.RecordingStream, result: ComparisonResult) -> None:
    scenario = result.scenario.name
    recording.log(f"/{scenario}/scene", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for simulator, trajectory in zip(SIMULATORS, (result.reference, result.mujoco), strict=True):
        base = f"/{scenario}/scene/{simulator}"
        _log_robot_geometry(
            recording, base, result.scenario.parameters, COLORS[simulator], FILL_MODES[simulator]
        )
        _log_motion(recording, base, trajectory, COLORS[simulator])
        for name in TRAJECTORY_SERIES:
            path = f"/{scenario}/series/{name}/{simulator}"
            values = trajectory.series(name)
            _log_series(recording, path, trajectory.t, values, COLORS[simulator], LABELS[simulator])
    reference, _ = common_grid(result.reference, result.mujoco)
    errors = {
        "position_error": position_error_m(result.reference, result.mujoco),
        "heading_error": heading_error_rad(result.reference, result.mujoco),
    }
    for name, values in errors.items():
        label = f"{name.replace('_', ' ')}, MuJoCo vs reference"
        path = f"/{scenario}/series/{name}"
        _log_series(recording, path, reference.t, values, ERROR_COLOR, label)
    recording.log(
        f"/{scenario}/metrics",
        rr.TextDocument(metrics_markdown(result), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )


def _log_robot_geometry(
    recording: rr.RecordingStream,
    base: str,
    parameters: RobotParameters,
    color: Color,
    fill_mode: str,
) -> None:
    """Chassis box, wheel cylinders and a heading arrow, true size, in the body frame."""
    r = parameters.wheel_radius_m
    l = parameters.half_axle_m  # noqa: E741 (the paper's symbol)
    robot = f"{base}/robot"
    recording.log(
        f"{robot}/chassis",
        rr.Boxes3D(
            half_sizes=[[CHASSIS_LENGTH_M / 2, l - WHEEL_WIDTH_M, CHASSIS_HEIGHT_M / 2]],
            centers=[[0.0, 0.0, r]],
            colors=[color],
            fill_mode=fill_mode,
        ),
        static=True,
    )
    for name, side in (("wheel_left", 1.0), ("wheel_right", -1.0)):
        recording.log(
            f"{robot}/{name}",
            rr.Cylinders3D(
                lengths=[WHEEL_WIDTH_M],
                radii=[r],
                centers=[[0.0, side * l, r]],
                rotation_axis_angles=[rr.RotationAxisAngle(axis=[1.0, 0.0, 0.0], degrees=90.0)],
                colors=[_shade(color, 0.55)],
                fill_mode=fill_mode,
            ),
            static=True,
        )
    recording.log(
        f"{robot}/heading",
        rr.Arrows3D(
            origins=[[0.0, 0.0, r + CHASSIS_HEIGHT_M / 2]],
            vectors=[[CHASSIS_LENGTH_M, 0.0, 0.0]],
            radii=[0.006],
            colors=[_shade(color, 0.55)],
        ),
        static=True,
    )


def _log_motion(
    recording: rr.RecordingStream, base: str, trajectory: Trajectory, color: Color
) -> None:
    """Pose per sample, the static dimmed full path and the growing trail, all in columns."""
    n = trajectory.t.size
    ground = np.zeros(n)
    points = np.column_stack([trajectory.x, trajectory.y, ground])
    half = trajectory.theta / 2.0
    quaternions = np.column_stack([ground, ground, np.sin(half), np.cos(half)])  # xyzw about z
    recording.send_columns(
        f"{base}/robot",
        indexes=[sim_time(trajectory.t)],
        columns=rr.Transform3D.columns(translation=points, quaternion=quaternions),
    )
    recording.log(
        f"{base}/path",
        rr.LineStrips3D([points], colors=[_shade(color, 0.45)], radii=[0.003]),
        static=True,
    )
    segments = np.stack([points[:-1], points[1:]], axis=1)
    recording.send_columns(
        f"{base}/trail",
        indexes=[sim_time(trajectory.t[1:])],
        columns=rr.LineStrips3D.columns(strips=segments),
    )
    recording.log(
        f"{base}/trail",
        rr.LineStrips3D.from_fields(colors=[color], radii=[0.008]),
        static=True,
    )


def _log_series(
    recording: rr.RecordingStream,
    path: str,
    t: np.ndarray,
    values: np.ndarray,
    color: Color,
    label: str,
) -> None:
    recording.log(path, rr.SeriesLines(colors=[color], names=[label], widths=[1.5]), static=True)
    recording.send_columns(
        path,
        indexes=[sim_time(t)],
        columns=rr.Scalars.columns(scalars=values),
    )


def metrics_markdown(result: ComparisonResult) -> str:
    """The scenario's metrics as a Markdown table, beside each simulator's own uncertainty."""
    scenario = result.scenario
    lines = [f"## {scenario.name}", ""]
    if scenario.description:
        lines += [scenario.description, ""]
    lines += [
        "| metric | MuJoCo vs reference | reference uncertainty | MuJoCo uncertainty |",
        "|---|---:|---:|---:|",
    ]
    for name, value in result.metrics.items():
        cells = [
            _number(value),
            _number(result.reference_uncertainty.get(name)),
            _number(result.mujoco_uncertainty.get(name)),
        ]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines.append("")
    if result.failures:
        lines += ["**FAILED**", ""] + [f"- {failure}" for failure in result.failures]
    else:
        lines.append("**PASSED**: every tolerance check holds.")
    return "\n".join(lines) + "\n"


def _number(value: float | None) -> str:
    if value is None:
        return "n/a"
    if not math.isfinite(value):
        return str(value)
    return f"{value:.4g}"


def _shade(color: Color, factor: float) -> Color:
    """The colour darkened towards black (factor 1: unchanged)."""
    red, green, blue = color
    return (round(red * factor), round(green * factor), round(blue * factor))
