"""One Rerun recording for a whole run, with a blueprint of one tab per scenario.

Entity tree, for each scenario ``<s>`` and each robot ``<sim>`` (every simulator that ran, and
``reference_aligned``, the error budget's fully aligned reference, where there is a budget):

- ``/<s>/scene``: the 3D world, right-handed, z up, metres.
- ``/<s>/scene/<sim>/robot``: the robot's pose (``Transform3D``, one row per sample), placed
  so that its drawn axle sits where the simulator's axle is (a trajectory's x, y is the centre
  of mass, ``cm_ahead_of_axle_m`` ahead of the axle for a one-caster twin).
- ``/<s>/scene/<sim>/robot/{chassis,wheel_left,wheel_right,heading}``: static geometry in the
  body frame (x forward, y left, z up, origin on the ground below the axle midpoint).
- ``/<s>/scene/<sim>/path``: the whole centre-of-mass path, static, thin and dimmed.
- ``/<s>/scene/<sim>/trail``: the path as one short segment per sample; the 3D view shows every
  segment up to the time cursor, so the trail grows as time runs.
- ``/<s>/series/<name>/<sim>``: wheel speeds, currents, wheel forces, normal loads, slips,
  heading, and the extras both kinds of robot report where they have them (lateral velocity,
  contact sink, rolling radius).
- ``/<s>/series/position_error/<sim>``: each compared simulator's distance from the reference;
  with three or more simulators ``.../<first>-<second>`` (grey): between two compared ones.
- ``/<s>/series/budget_residual``: MuJoCo's dt -> 0 limit against the aligned reference, m.
- ``/<s>/metrics``: Markdown: the metrics beside both numerical uncertainties, and the budget.

Everything that varies is sent in columns on the ``sim_time`` duration timeline (seconds). Each
robot has one colour (``ddxval.compare.outputs.styles``) in the 3D scene and in every plot.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tempfile
import uuid
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from rerun.chunk import RrdReader

from ddxval.compare.outputs.styles import ALIGNED, PAIR_RGB, curves, style
from ddxval.compare.outputs.tables import budget_table, explanation_tables
from ddxval.compare.pipeline.cache import RECORDING, ResultCache
from ddxval.compare.pipeline.content_hash import source_digest
from ddxval.compare.pipeline.results import BUNDLE_ID, ScenarioResult, SuiteResult
from ddxval.files import atomic_file
from ddxval.parameters import RobotParameters
from ddxval.trajectory import SERIES, Trajectory

PROPERTIES = rr.RECORDING_PROPERTIES_PATH
"""Where a recording keeps its own properties (its start time...): a scenario's own recording
sends everything else into the suite's."""
TIMELINE = "sim_time"
"""The duration timeline every sample is logged on, seconds of simulated time."""

Color = tuple[int, int, int]
ERROR_COLOR: Color = (90, 90, 90)

CHASSIS_LENGTH_M = 0.2
"""Drawn chassis: a box 0.2 m long (along x), 0.04 m tall, spanning the axle between the wheels."""
CHASSIS_HEIGHT_M = 0.04
WHEEL_WIDTH_M = 0.02
"""Drawn wheel thickness; the wheel radius and the axle half-length come from the parameters."""

LOGGED_SERIES: tuple[str, ...] = ("w1", "w2", "i1", "i2", "F1", "F2", "N1", "N2", "slip1",
                                  "slip2", "theta")  # fmt: skip
"""The ``Trajectory`` series logged for every robot."""
LOGGED_EXTRAS: dict[str, str] = {
    "lateral_velocity_m_s": "m/s",
    "sink1_m": "m",
    "rolling_radius1_m": "m",
}
"""Extras logged where a robot has them, with their units."""
PLOT_ROWS: tuple[tuple[str, ...], ...] = (
    ("w1", "w2"),
    ("i1", "i2"),
    ("F1", "F2"),
    ("N1", "N2"),
    ("slip1", "slip2"),
    ("theta", "position_error", "lateral_velocity_m_s"),
    ("sink1_m", "rolling_radius1_m", "budget_residual"),
)
"""The time-series views of a scenario tab, row by row."""
PLOT_TITLES: dict[str, str] = {
    "w1": "left wheel speed w1",
    "w2": "right wheel speed w2",
    "i1": "left motor current i1",
    "i2": "right motor current i2",
    "F1": "left wheel force F1",
    "F2": "right wheel force F2",
    "N1": "left normal load N1",
    "N2": "right normal load N2",
    "slip1": "left slip",
    "slip2": "right slip",
    "theta": "heading",
    "position_error": "pos. error",
    "lateral_velocity_m_s": "side-slip velocity",
    "sink1_m": "left wheel sink",
    "rolling_radius1_m": "left rolling radius",
    "budget_residual": "budget residual",
}
UNITS: dict[str, str] = {**SERIES, **LOGGED_EXTRAS, "position_error": "m", "budget_residual": "m"}


def write_recording(
    result: SuiteResult,
    path: Path,
    *,
    application_id: str = "ddxval",
    cache: ResultCache | None = None,
) -> Path:
    """Write one .rrd holding every scenario of ``result`` and the default blueprint.

    The file is written under a temporary name next to ``path`` and renamed when complete.
    With a result cache, each scenario is logged once into a recording of its own, kept in the
    cache under ``segment_key``, and its chunks are sent into this one (they take its identity):
    a scenario logged before is not logged again. Returns ``path``.
    """
    items = result.scenarios
    if not items:
        raise ValueError("write_recording needs at least one scenario")
    names = [item.scenario.name for item in items]
    if len(set(names)) != len(names):
        raise ValueError(f"scenario names must be unique, got {names}")
    path = Path(path)
    with atomic_file(path) as tmp:
        _save(items, tmp, application_id, str(result.info.get(BUNDLE_ID, "")), cache)
    return path


def segment_key(item: ScenarioResult) -> str:
    """The content hash of what a scenario's part of the recording shows: its results' content
    hash, its name and description, the robots' styles, the source that logs it and Rerun's
    version; "" if its results have no content hash."""
    if not item.content_hash:
        return ""
    robots = sorted(name for name, _ in curves(item))
    document = {"segment": item.content_hash, "name": item.scenario.name,
                "description": item.scenario.description,
                "styles": {name: dataclasses.astuple(style(name)) for name in robots},
                "source": source_digest(presentation=True), "rerun": rr.__version__}  # fmt: skip
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _save(items: Sequence[ScenarioResult], file: Path, application_id: str, bundle_id: str,
          cache: ResultCache | None) -> None:  # fmt: skip
    """Log everything through a recording stream of our own (not the global one) into ``file``;
    the id of the bundle it shows is a property of the recording (``bundle``)."""
    recording = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    try:
        recording.save(file, default_blueprint=suite_blueprint(items))
        recording.send_recording_name("ddxval comparison suite")
        if bundle_id:
            recording.send_property("bundle", rr.AnyValues(id=bundle_id))
        with tempfile.TemporaryDirectory(dir=file.parent, prefix=".segments-") as segments:
            for item in items:
                key = segment_key(item) if cache is not None else ""
                if not key:
                    _log_scenario(recording, item)
                    continue
                segment = Path(segments) / f"{key}.rrd"
                _segment(item, segment, application_id, key, cache)  # type: ignore[arg-type]
                recording.send_chunks(chunk for chunk in RrdReader(segment).stream().to_chunks()
                                      if not chunk.entity_path.startswith(PROPERTIES))  # fmt: skip
    finally:
        recording.disconnect()  # flushes and closes the file


def _segment(item: ScenarioResult, segment: Path, application_id: str, key: str,
             cache: ResultCache) -> None:  # fmt: skip
    """Write ``item``'s own recording to ``segment``: from the cache, else logged and kept."""
    data = cache.read(RECORDING, key)
    if data is not None:
        segment.write_bytes(data)
        return
    own = rr.RecordingStream(application_id, recording_id=uuid.uuid4())
    try:
        own.save(segment)
        _log_scenario(own, item)
    finally:
        own.disconnect()
    cache.write(RECORDING, key, segment.read_bytes())


def suite_blueprint(items: Sequence[ScenarioResult], *, active: str | None = None) -> rrb.Blueprint:
    """One tab per scenario, named after it; ``active`` names the tab shown first (default: first).

    Side panels start collapsed and the time panel shows ``sim_time``, paused.
    """
    names = [item.scenario.name for item in items]
    active_index = 0 if active is None else names.index(active)
    tabs = rrb.Tabs(*(scenario_tab(item) for item in items), active_tab=active_index)
    return rrb.Blueprint(
        tabs,
        rrb.TimePanel(timeline=TIMELINE, play_state="paused", state="collapsed"),
        collapse_panels=True,
    )


def scenario_tab(item: ScenarioResult) -> rrb.Container:
    """3D scene over the metrics on the left; the time-series views on the right."""
    scenario = item.scenario.name
    robots = ", ".join(
        " ".join(filter(None, (style(n).label, _colour_name(n)))) for n, _ in curves(item)
    )
    scene = rrb.Spatial3DView(
        name=f"robots ({robots})",
        origin=f"/{scenario}/scene",
        eye_controls=_overview_eye(item),
        time_ranges=rrb.VisibleTimeRange(
            TIMELINE,
            start=rrb.TimeRangeBoundary.infinite(),
            end=rrb.TimeRangeBoundary.cursor_relative(),
        ),
    )
    metrics = rrb.TextDocumentView(name="metrics and budget", origin=f"/{scenario}/metrics")
    rows = [rrb.Horizontal(*(_plot_view(scenario, name) for name in row)) for row in PLOT_ROWS]
    return rrb.Horizontal(
        rrb.Vertical(scene, metrics, row_shares=[3, 2]),
        rrb.Vertical(*rows),
        column_shares=[1, 1],
        name=scenario,
    )


def _colour_name(name: str) -> str:
    return {"reference": "blue", "mujoco": "orange", ALIGNED: "green"}.get(name, "")


def _overview_eye(item: ScenarioResult) -> rrb.EyeControls3D:
    """An orbit camera south of every path and above them, looking at their centre."""
    shown = curves(item)
    if not shown:
        return rrb.EyeControls3D(kind=rrb.Eye3DKind.Orbital)
    x = np.concatenate([t.x for _, t in shown])
    y = np.concatenate([t.y for _, t in shown])
    centre = [(x.min() + x.max()) / 2, (y.min() + y.max()) / 2, 0.0]
    extent = max(float(np.ptp(x)), float(np.ptp(y)), 0.5)
    return rrb.EyeControls3D(
        kind=rrb.Eye3DKind.Orbital,
        position=[centre[0], centre[1] - 0.9 * extent, 1.0 * extent],
        look_target=centre,
        eye_up=[0.0, 0.0, 1.0],
    )


def _plot_view(scenario: str, name: str) -> rrb.TimeSeriesView:
    return rrb.TimeSeriesView(
        name=f"{PLOT_TITLES[name]} ({UNITS[name]})",
        origin=f"/{scenario}/series/{name}",
        plot_legend=rrb.PlotLegend(visible=False),
    )


def sim_time(t_s: np.ndarray) -> rr.TimeColumn:
    """The ``sim_time`` index column of sample times ``t_s`` (s), rounded to whole nanoseconds."""
    nanoseconds = np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)
    return rr.TimeColumn(TIMELINE, duration=nanoseconds.astype("timedelta64[ns]"))


def _log_scenario(recording: rr.RecordingStream, item: ScenarioResult) -> None:
    scenario = item.scenario.name
    recording.log(f"/{scenario}/scene", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    for name, trajectory in curves(item):
        s = style(name)
        base = f"/{scenario}/scene/{name}"
        _log_robot_geometry(recording, base, item.scenario.parameters, trajectory, s.rgb,
                            s.fill_mode)  # fmt: skip
        times = sim_time(trajectory.t)
        _log_motion(recording, base, trajectory, times, s.rgb)
        # One line style and one time column for all of the robot's series (built once: Rerun
        # converts each to Arrow when it is made).
        lines = _series_lines(s.rgb, s.label)
        shown = {series: trajectory.series(series) for series in LOGGED_SERIES}
        shown |= {extra: trajectory.extras[extra] for extra in LOGGED_EXTRAS
                  if extra in trajectory.extras}  # fmt: skip
        for series, values in shown.items():
            _log_series(recording, f"/{scenario}/series/{series}/{name}", times, values, lines)
    for name, (t, distance) in item.position_errors().items():
        label = f"{style(name).label} vs {style(item.reference).label}"
        path = f"/{scenario}/series/position_error/{name}"
        _log_series(recording, path, sim_time(t), distance, _series_lines(style(name).rgb, label))
    for (first, second), (t, distance) in item.pair_errors().items():
        label = f"{style(first).label} vs {style(second).label}"
        path = f"/{scenario}/series/position_error/{first}-{second}"
        _log_series(recording, path, sim_time(t), distance, _series_lines(PAIR_RGB, label))
    residual = item.budget_residual()
    if residual is not None:
        t, distance = residual
        lines = _series_lines(style(ALIGNED).rgb, "MuJoCo dt -> 0 vs aligned reference")
        _log_series(recording, f"/{scenario}/series/budget_residual", sim_time(t), distance, lines)
    recording.log(
        f"/{scenario}/metrics",
        rr.TextDocument(metrics_markdown(item), media_type=rr.MediaType.MARKDOWN),
        static=True,
    )


def _log_robot_geometry(
    recording: rr.RecordingStream,
    base: str,
    parameters: RobotParameters,
    trajectory: Trajectory,
    color: Color,
    fill_mode: str,
) -> None:
    """Chassis box, wheel cylinders and a heading arrow, true size, in the body frame (its
    origin the centre of mass, so the axle is drawn ``cm_ahead_of_axle_m`` behind it)."""
    r = parameters.wheel_radius_m
    l = parameters.half_axle_m  # noqa: E741 (the paper's symbol)
    axle_x = -float(trajectory.info.get("cm_ahead_of_axle_m", 0.0))
    robot = f"{base}/robot"
    recording.log(
        f"{robot}/chassis",
        rr.Boxes3D(
            half_sizes=[[CHASSIS_LENGTH_M / 2, l - WHEEL_WIDTH_M, CHASSIS_HEIGHT_M / 2]],
            centers=[[axle_x, 0.0, r]],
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
                centers=[[axle_x, side * l, r]],
                rotation_axis_angles=[rr.RotationAxisAngle(axis=[1.0, 0.0, 0.0], degrees=90.0)],
                colors=[_shade(color, 0.55)],
                fill_mode=fill_mode,
            ),
            static=True,
        )
    recording.log(
        f"{robot}/heading",
        rr.Arrows3D(
            origins=[[axle_x, 0.0, r + CHASSIS_HEIGHT_M / 2]],
            vectors=[[CHASSIS_LENGTH_M, 0.0, 0.0]],
            radii=[0.006],
            colors=[_shade(color, 0.55)],
        ),
        static=True,
    )


def _log_motion(
    recording: rr.RecordingStream,
    base: str,
    trajectory: Trajectory,
    times: rr.TimeColumn,
    color: Color,
) -> None:
    """Pose per sample (``times``: the trajectory's ``sim_time`` column), the static dimmed full
    path and the growing trail, all in columns."""
    n = trajectory.t.size
    ground = np.zeros(n)
    points = np.column_stack([trajectory.x, trajectory.y, ground])
    half = trajectory.theta / 2.0
    quaternions = np.column_stack([ground, ground, np.sin(half), np.cos(half)])  # xyzw about z
    recording.send_columns(
        f"{base}/robot",
        indexes=[times],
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


def _series_lines(color: Color, label: str) -> rr.SeriesLines:
    """How a robot's series are drawn: its colour, its label, 1.5 px wide."""
    return rr.SeriesLines(colors=[color], names=[label], widths=[1.5])


def _log_series(
    recording: rr.RecordingStream,
    path: str,
    times: rr.TimeColumn,
    values: np.ndarray,
    lines: rr.SeriesLines,
) -> None:
    """One series: its line style (static) and its values at ``times``, in one column."""
    recording.log(path, lines, static=True)
    recording.send_columns(path, indexes=[times], columns=rr.Scalars.columns(scalars=values))


def metrics_markdown(item: ScenarioResult) -> str:
    """The scenario's metrics beside each simulator's own uncertainty, and its budget."""
    scenario = item.scenario
    lines = [f"## {scenario.name}", ""]
    if scenario.description:
        lines += [scenario.description, ""]
    for failure in item.failures:
        lines += [f"**FAILED**: {failure}", ""]
    compared = [(item.reference, s, c.metrics, c.not_applicable)
                for s, c in item.comparisons.items()]  # fmt: skip
    compared += [(p.first, p.second, p.metrics, p.not_applicable) for p in item.pairs]
    for first, second, metrics, reasons in compared:
        lines += [f"| metric | {second} vs {first} | {first} uncertainty | {second} uncertainty |",
                  "|---|---:|---:|---:|"]  # fmt: skip
        for key, value in metrics.items():
            shown = "n/a" if key in reasons else _number(value)
            cells = [shown, _number(item.uncertainty(first, key)),
                     _number(item.uncertainty(second, key))]  # fmt: skip
            lines.append(f"| {key} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += budget_table(item) + explanation_tables(item)
    return "\n".join(lines) + "\n"


def _number(value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "n/a"
    if not math.isfinite(value):
        return str(value)
    return f"{value:.4g}"


def _shade(color: Color, factor: float) -> Color:
    """The colour darkened towards black (factor 1: unchanged)."""
    red, green, blue = color
    return (round(red * factor), round(green * factor), round(blue * factor))
