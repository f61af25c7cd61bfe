"""A sweep in Rerun: its agreement maps, distributions and summary in one recording.

Entity tree (one entity per map and metric, all on one blueprint):

- ``/sweep/maps/<map>/<simulator>/<metric>/cells`` (with three or more simulators also
  ``/sweep/maps/<map>/<first>-<second>/<metric>/cells``, two compared ones against each
  other): the map as an image, one pixel per grid
  cell (worst case per cell, the report's colour scale; grey where no point has a value), the
  x axis to the right and the y axis up;
- ``.../tolerance``: the user's tolerance contour (white), ``.../boundary``: where
  v omega = mu g (red; the no-side-slip assumption fails beyond), ``.../failed``: cells with
  failed points (red crosses), all in the image's pixel coordinates;
- ``/sweep/distributions/<simulator>/<metric>``: a histogram (bar chart) of the metric;
- ``/sweep/summary``: Markdown: the axes, the colour scale of each map, the share of points
  within tolerance.

The blueprint has three tabs: the maps (a grid of 2D views), the distributions and the summary.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import contourpy
import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from matplotlib import colormaps

from ddxval.compare.sweeps.agreement import (
    PAIR_PREFIX,
    AgreementMap,
    Columns,
    agreement_map,
    compared,
    compared_pairs,
    design_rows,
    key_metrics,
    metric_summary,
    outline,
)
from ddxval.compare.sweeps.scales import COLORMAP, color_norm, histogram_bins, metric_label
from ddxval.compare.sweeps.spec import SweepSpec
from ddxval.compare.sweeps.store import SweepStore, metric_column
from ddxval.files import atomic_file

NO_VALUE_RGB = (128, 128, 128)
TOLERANCE_RGB = (255, 255, 255)
BOUNDARY_RGB = (230, 40, 40)


def _pixels(item: AgreementMap) -> tuple[np.ndarray, np.ndarray]:
    """Grid value -> pixel-coordinate maps of the two axes (cell centres at k + 0.5)."""

    def positions(values: np.ndarray) -> np.ndarray:
        if any(isinstance(v, str) for v in values):
            return np.arange(len(values), dtype=float)
        return values.astype(float)

    return positions(item.x), positions(item.y)


def _to_pixels(item: AgreementMap, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Axis values -> image pixel coordinates (x right, y down from the top row)."""
    gx, gy = _pixels(item)
    ny = len(gy)
    px = np.interp(x, gx, np.arange(len(gx))) + 0.5
    py = ny - (np.interp(y, gy, np.arange(ny)) + 0.5)
    return np.column_stack([px, py])


def _image(item: AgreementMap) -> np.ndarray:
    """The map's cells as RGB, shape (ny, nx, 3), row 0 the largest y."""
    norm = color_norm(item.values, item.metric)
    cmap = colormaps[COLORMAP]
    finite = np.isfinite(item.values)
    rgb = np.empty((*item.values.shape, 3), dtype=np.uint8)
    rgb[:] = NO_VALUE_RGB
    colours = cmap(norm(np.where(finite, item.values, np.nan)))[..., :3]
    rgb[finite] = np.round(255 * colours[finite]).astype(np.uint8)
    return rgb[::-1]


def _contour(x: np.ndarray, y: np.ndarray, z: np.ndarray, level: float) -> list[np.ndarray]:
    if not (np.nanmin(z) < level < np.nanmax(z)):
        return []
    lines = contourpy.contour_generator(x=x, y=y, z=z).lines(level)
    return [line for line in lines if len(line) > 1]  # type: ignore[union-attr]


def _log_map(recording: rr.RecordingStream, path: str, item: AgreementMap) -> None:
    recording.log(
        f"{path}/cells",
        rr.Image(_image(item), color_model="RGB", magnification_filter="Nearest"),
        static=True,
    )
    ny = len(item.y)
    if item.tolerance is not None:
        strips = [np.column_stack([line[:, 0], ny - line[:, 1]]) for line in outline(item.within)]
        if strips:
            recording.log(
                f"{path}/tolerance",
                rr.LineStrips2D(
                    strips,
                    colors=[TOLERANCE_RGB],
                    radii=[0.06],
                    labels=[f"tolerance {item.tolerance:g}"],
                ),
                static=True,
            )
    if item.boundary is not None:
        b = item.boundary
        strips = [
            _to_pixels(item, line[:, 0], line[:, 1]) for line in _contour(b.x, b.y, b.ratio, 1.0)
        ]
        if strips:
            recording.log(
                f"{path}/boundary",
                rr.LineStrips2D(
                    strips, colors=[BOUNDARY_RGB], radii=[0.05], labels=["v omega = mu g"]
                ),
                static=True,
            )
    rows, columns = np.nonzero(item.failed)
    if rows.size:
        centres = np.column_stack([columns + 0.5, ny - rows - 0.5])
        recording.log(
            f"{path}/failed",
            rr.Points2D(
                centres,
                colors=[BOUNDARY_RGB],
                radii=[0.2],
                labels=[f"{n} failed" for n in item.failed[rows, columns]],
            ),
            static=True,
        )


def _summary(spec: SweepSpec, maps: list[tuple[str, AgreementMap]], lines: list[str]) -> str:
    out = [f"# Sweep `{spec.name}`", "", *lines, "", "## Maps", ""]
    for path, item in maps:
        finite = item.values[np.isfinite(item.values)]
        scale = f"{finite.min():.3g} to {finite.max():.3g}" if finite.size else "no values"
        out.append(
            f"- `{path}`: {metric_label(item.metric)} over {item.spec.x} (right) and "
            f"{item.spec.y} (up), {COLORMAP} from {scale}"
        )
    return "\n".join(out)


def _entity_name(key: str) -> str:
    """A simulator's name, or a pair's as ``<first>-<second>`` (names have no "-")."""
    return key.removeprefix(PAIR_PREFIX).replace(".", "-")


def _maps(spec: SweepSpec, rows: Columns, keys: list[str]) -> list[tuple[str, AgreementMap]]:
    """(entity, map) of every map, simulator or pair (``keys``) and metric it has."""
    maps = []
    for map_spec in spec.maps:
        for key in keys:
            for metric in key_metrics(spec, key, map_spec.metrics):
                entity = f"/sweep/maps/{map_spec.slug}/{_entity_name(key)}/{metric}"
                maps.append((entity, agreement_map(spec, rows, map_spec, key, metric)))
    return maps


def write_sweep_recording(spec: SweepSpec, store: SweepStore, path: Path) -> Path:
    """Write the sweep's recording to ``path`` (atomically) and return it."""
    rows = design_rows(spec, store)
    simulators = compared(spec, rows)
    recording = rr.RecordingStream("ddxval", recording_id=uuid.uuid4())
    maps = _maps(spec, rows, [*simulators, *compared_pairs(spec, rows)])
    histograms = [
        (f"/sweep/distributions/{s}/{m}", s, m) for s in simulators for m in spec.map_metrics
    ]
    views = [
        rrb.Spatial2DView(origin=entity, name=f"{item.metric}: {item.spec.title}")
        for entity, item in maps
    ]
    tabs = [rrb.Grid(*views, name="maps")] if views else []
    tabs.append(
        rrb.Grid(
            *(rrb.BarChartView(origin=e, name=f"{s}: {m}") for e, s, m in histograms),
            name="distributions",
        )
    )
    tabs.append(rrb.TextDocumentView(origin="/sweep/summary", name="summary"))
    blueprint = rrb.Blueprint(rrb.Tabs(*tabs), collapse_panels=True)
    lines = []
    for simulator in simulators:
        for metric, tolerance in spec.tolerances.items():
            s = metric_summary(spec, rows, simulator, metric)
            lines.append(
                f"- {simulator}: {metric} <= {tolerance:g} at {s.within} of {s.count} points"
            )
    with atomic_file(path) as tmp:
        try:
            recording.save(tmp, default_blueprint=blueprint)
            recording.send_recording_name(f"ddxval sweep {spec.name}")
            for entity, item in maps:
                _log_map(recording, entity, item)
            for entity, simulator, metric in histograms:
                values = rows[metric_column(simulator, metric)].astype(float)
                values = values[np.isfinite(values)]
                if values.size:
                    counts, edges = np.histogram(values, bins=histogram_bins(values))
                    recording.log(
                        entity,
                        rr.BarChart(
                            counts, abscissa=(edges[1:] + edges[:-1]) / 2, color=[76, 114, 176]
                        ),
                        static=True,
                    )
            recording.log(
                "/sweep/summary",
                rr.TextDocument(_summary(spec, maps, lines), media_type=rr.MediaType.MARKDOWN),
                static=True,
            )
        finally:
            recording.disconnect()
    return Path(path)
