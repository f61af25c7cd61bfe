"""The suite's Rerun recording (read back from the .rrd) and the headless viewer screenshot."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import psutil
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from ddxval.compare.outputs import rerun_log
from ddxval.compare.outputs.plots import curves
from ddxval.compare.outputs.rerun_log import metrics_markdown, write_recording
from ddxval.compare.outputs.styles import style
from ddxval.compare.outputs.viewer import ViewerUnavailableError, screenshot, settled_frame
from ddxval.compare.pipeline.cache import ResultCache
from ddxval.compare.pipeline.metrics import position_error_m
from ddxval.compare.pipeline.results import Run, ScenarioResult, SuiteResult
from ddxval.simulator import Failure
from tests.conftest import synthetic_item, synthetic_suite

Columns = dict[str, list[Any]]
ROBOTS = ("reference", "mujoco", "reference_aligned")


@pytest.fixture(scope="module")
def results() -> SuiteResult:
    """A circle with a budget (three robots), and a turn whose twin's CM is 0.1 m ahead of its
    axle, as a one-caster twin's is."""
    circle = synthetic_item("circle", 10.0, 15.0, 0.6, budget=True)
    turn = synthetic_item("wide-turn", 10.0, 15.0, 0.7)
    twin = turn.runs["mujoco"]
    offset = dataclasses.replace(twin.trajectory, info={"cm_ahead_of_axle_m": 0.1})
    turn = dataclasses.replace(
        turn, runs={**turn.runs, "mujoco": dataclasses.replace(twin, trajectory=offset)}
    )
    return synthetic_suite([circle, turn])


@pytest.fixture(scope="module")
def rrd(results: SuiteResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_recording(results, tmp_path_factory.mktemp("rerun") / "suite.rrd")


def _read(rrd: Path, *, blueprint: bool = False) -> dict[tuple[str, bool], Columns]:
    """(entity path, static) -> component -> values, concatenated over the store's chunks."""
    reader = RrdReader(rrd)
    store = reader.blueprints()[0] if blueprint else reader.recordings()[0]
    table: dict[tuple[str, bool], Columns] = {}
    for chunk in reader.stream(store=store).to_chunks():
        batch = chunk.to_record_batch()
        columns = table.setdefault((chunk.entity_path, chunk.is_static), {})
        for name, column in zip(batch.schema.names, batch.columns, strict=True):
            if name.startswith("rerun.controls"):
                continue
            if pa.types.is_duration(column.type) or pa.types.is_timestamp(column.type):
                column = column.cast(pa.int64())
            columns.setdefault(name, []).extend(column.to_pylist())
    return table


def _rgba(color: tuple[int, int, int]) -> int:
    red, green, blue = color
    return (red << 24) | (green << 16) | (blue << 8) | 0xFF


def test_one_recording_and_one_blueprint(rrd: Path) -> None:
    reader = RrdReader(rrd)
    assert [store.application_id for store in reader.recordings()] == ["ddxval"]
    assert len(reader.blueprints()) == 1
    assert not [p for p in rrd.parent.iterdir() if p.name.endswith(".tmp")]


def test_time_series_in_columns_on_sim_time(rrd: Path, results: SuiteResult) -> None:
    table = _read(rrd)
    for item in results.scenarios:
        name = item.scenario.name
        for simulator, trajectory in curves(item):
            t_ns = np.round(trajectory.t * 1e9)
            for series in ("w1", "w2", "i1", "i2", "F1", "F2", "N1", "N2", "slip1", "theta"):
                columns = table[(f"/{name}/series/{series}/{simulator}", False)]
                assert np.array_equal(columns["sim_time"], t_ns)
                values = np.concatenate(columns["Scalars:scalars"])
                np.testing.assert_allclose(values, trajectory.series(series))
                lines = table[(f"/{name}/series/{series}/{simulator}", True)]
                assert lines["SeriesLines:colors"] == [[_rgba(style(simulator).rgb)]]
        reference, twin = item.trajectory("reference"), item.trajectory("mujoco")
        position = table[(f"/{name}/series/position_error/mujoco", False)]
        assert len(position["sim_time"]) == reference.t.size
        np.testing.assert_allclose(np.concatenate(position["Scalars:scalars"]),
                                   position_error_m(reference, twin))  # fmt: skip
    # the budget's residual: MuJoCo's converged estimate against the aligned reference
    circle = results.by_name()["circle"]
    residual = table[("/circle/series/budget_residual", False)]
    target = circle.runs["mujoco"].convergence.converged
    np.testing.assert_allclose(np.concatenate(residual["Scalars:scalars"]),
                               np.hypot(target.x - circle.budget.aligned.x,
                                        target.y - circle.budget.aligned.y))  # fmt: skip
    assert ("/wide-turn/series/budget_residual", False) not in table


def test_poses_trails_and_true_size_geometry(rrd: Path, results: SuiteResult) -> None:
    table = _read(rrd)
    assert {path.split("/")[3] for path, _ in table if path.startswith("/circle/scene/")} == set(
        ROBOTS)  # fmt: skip
    for item in results.scenarios:
        name = item.scenario.name
        r = item.scenario.parameters.wheel_radius_m
        l = item.scenario.parameters.half_axle_m  # noqa: E741
        for simulator, trajectory in curves(item):
            base = f"/{name}/scene/{simulator}"
            pose = table[(f"{base}/robot", False)]
            assert np.array_equal(pose["sim_time"], np.round(trajectory.t * 1e9))
            translation = np.array([row[0] for row in pose["Transform3D:translation"]])
            np.testing.assert_allclose(translation[:, 0], trajectory.x, atol=1e-6)
            np.testing.assert_allclose(translation[:, 1], trajectory.y, atol=1e-6)
            quaternion = np.array([row[0] for row in pose["Transform3D:quaternion"]])
            heading = 2.0 * np.arctan2(quaternion[:, 2], quaternion[:, 3])
            np.testing.assert_allclose(np.cos(heading), np.cos(trajectory.theta), atol=1e-6)
            np.testing.assert_allclose(np.sin(heading), np.sin(trajectory.theta), atol=1e-6)

            trail = table[(f"{base}/trail", False)]
            assert len(trail["sim_time"]) == trajectory.t.size - 1
            last_segment = np.array(trail["LineStrips3D:strips"][-1][0])
            np.testing.assert_allclose(last_segment[-1, :2], [trajectory.x[-1], trajectory.y[-1]])
            path = np.array(table[(f"{base}/path", True)]["LineStrips3D:strips"][0][0])
            assert path.shape == (trajectory.t.size, 3)

            chassis = table[(f"{base}/robot/chassis", True)]
            half_x, half_y, _ = chassis["Boxes3D:half_sizes"][0][0]
            assert half_x == pytest.approx(rerun_log.CHASSIS_LENGTH_M / 2)
            assert half_y < l
            assert chassis["Boxes3D:colors"] == [[_rgba(style(simulator).rgb)]]
            # the pose is the CM; the drawn axle sits cm_ahead_of_axle_m behind it
            axle_x = -trajectory.info.get("cm_ahead_of_axle_m", 0.0)
            for wheel, side in (("wheel_left", 1.0), ("wheel_right", -1.0)):
                cylinder = table[(f"{base}/robot/{wheel}", True)]
                assert cylinder["Cylinders3D:radii"][0][0] == pytest.approx(r)
                np.testing.assert_allclose(cylinder["Cylinders3D:centers"][0][0],
                                           [axle_x, side * l, r])  # fmt: skip
    wheel = table[("/wide-turn/scene/mujoco/robot/wheel_left", True)]
    assert wheel["Cylinders3D:centers"][0][0][0] == pytest.approx(-0.1)
    assert len({style(robot).rgb for robot in ROBOTS}) == 3


def test_metrics_panel(rrd: Path, results: SuiteResult) -> None:
    table = _read(rrd)
    for item in results.scenarios:
        document = table[(f"/{item.scenario.name}/metrics", True)]
        assert document["TextDocument:media_type"] == [["text/markdown"]]
        assert document["TextDocument:text"] == [[metrics_markdown(item)]]
    circle = results.scenarios[0]
    text = metrics_markdown(circle)
    value = circle.comparisons["mujoco"].metrics["position_error_final_m"]
    ref, own = circle.uncertainty("reference", "position_error_final_m"), circle.uncertainty(
        "mujoco", "position_error_final_m")  # fmt: skip
    assert f"| position_error_final_m | {value:.4g} | {ref:.4g} | {own:.4g} |" in text
    assert "Error budget (check, closed" in text and "| rolling radius |" in text
    failed = ScenarioResult(circle.scenario, "reference",
                            {"reference": circle.runs["reference"],
                             "mujoco": Run("mujoco", None, Failure("mujoco", "circle", 2.5,
                                                                   "mjWARN_BADQACC"))},
                            {})  # fmt: skip
    assert "**FAILED**: mujoco failed on circle at t = 2.5 s: mjWARN_BADQACC" in metrics_markdown(
        failed)  # fmt: skip


def test_blueprint_has_a_tab_per_scenario(rrd: Path, results: SuiteResult) -> None:
    table = _read(rrd, blueprint=True)
    tabs = [
        columns["ContainerBlueprint:display_name"][0][0]
        for columns in table.values()
        if "ContainerBlueprint:display_name" in columns
    ]
    assert sorted(tabs) == sorted(item.scenario.name for item in results.scenarios)
    origins = [
        columns["ViewBlueprint:space_origin"][0][0]
        for columns in table.values()
        if "ViewBlueprint:space_origin" in columns
    ]
    for item in results.scenarios:
        name = item.scenario.name
        for origin in ("scene", "metrics", "series/position_error", "series/N1",
                       "series/slip1", "series/sink1_m", "series/budget_residual"):  # fmt: skip
            assert f"/{name}/{origin}" in origins


def test_failed_write_leaves_no_file(
    tmp_path: Path, results: SuiteResult, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "suite.rrd"
    target.write_bytes(b"previous")

    def crash(*_: object) -> None:
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(rerun_log, "_log_scenario", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        write_recording(results, target)
    assert target.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["suite.rrd"]


def test_rejects_empty_or_duplicate_scenarios(tmp_path: Path, results: SuiteResult) -> None:
    with pytest.raises(ValueError, match="at least one"):
        write_recording(synthetic_suite([]), tmp_path / "a.rrd")
    twice = synthetic_suite([results.scenarios[0], results.scenarios[0]])
    with pytest.raises(ValueError, match="unique"):
        write_recording(twice, tmp_path / "a.rrd")
    assert not list(tmp_path.iterdir())


def _screenshot_or_skip(rrd: Path, png: Path, **options: Any) -> Path:
    """Skip where the viewer cannot render, except in CI, where that is a failure."""
    try:
        return screenshot(rrd, png, **options)
    except ViewerUnavailableError as error:
        if os.environ.get("CI"):
            raise
        pytest.skip(f"the Rerun viewer cannot render here: {error}")


def _viewer_children() -> list[psutil.Process]:
    return [
        p for p in psutil.Process().children(recursive=True) if "rerun" in " ".join(p.cmdline())
    ]


def test_screenshot_of_the_real_viewer_is_not_blank(rrd: Path, tmp_path: Path) -> None:
    png = _screenshot_or_skip(rrd, tmp_path / "suite.png", time_s=2.5, scenario="wide-turn")
    assert not _viewer_children()
    assert [p.name for p in tmp_path.iterdir()] == ["suite.png"]
    image = matplotlib.image.imread(png)[:, :, :3]
    assert image.shape == (700, 1200, 3)
    assert image.std() > 0.05
    pixels = np.round(image.reshape(-1, 3) * 255).astype(np.int64)
    colours, counts = np.unique(pixels, axis=0, return_counts=True)
    assert len(colours) > 100
    assert counts.max() < 0.9 * len(pixels)
    for simulator in ("reference", "mujoco"):
        distance = np.abs(pixels - np.array(style(simulator).rgb)).sum(axis=1)
        assert np.count_nonzero(distance < 30) > 200, f"no {simulator} colour drawn"


def test_a_recording_of_one_scenario_shows_its_tab(tmp_path: Path) -> None:
    # the viewer sends a Tabs container's lone tab as a string, not a list: `ddxval run
    # --scenario NAME` once failed here ("no tab named NAME"), losing the run
    one = synthetic_suite([synthetic_item("circle", 10.0, 15.0, 0.6)])
    rrd = write_recording(one, tmp_path / "one.rrd")
    png = _screenshot_or_skip(rrd, tmp_path / "one.png", scenario="circle", settle_frames=0)
    assert matplotlib.image.imread(png).shape[:2] == (700, 1200)


def test_screenshot_unknown_scenario_fails_and_stops_viewer(rrd: Path, tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="no tab named 'nowhere'"):
        _screenshot_or_skip(rrd, tmp_path / "x.png", scenario="nowhere", settle_frames=0)
    assert not _viewer_children()
    assert not list(tmp_path.iterdir())


def test_screenshot_without_vulkan_driver_says_so(
    rrd: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("VK_DRIVER_FILES", str(tmp_path / "missing_icd.json"))
    with pytest.raises(ViewerUnavailableError, match="mesa-vulkan-drivers"):
        screenshot(rrd, tmp_path / "x.png")
    assert not list(tmp_path.iterdir())


def test_the_capture_waits_until_frames_stop_changing() -> None:
    frames = iter([b"empty", b"laid out", b"fitted", b"fitted", b"fitted", b"never taken"])
    taken: list[bytes] = []

    def take() -> bytes:
        taken.append(next(frames))
        return taken[-1]

    assert settled_frame(take, max_frames=30, stable=3) == b"fitted"
    assert taken == [b"empty", b"laid out", b"fitted", b"fitted", b"fitted"]
    # A viewer that never settles is captured after max_frames, one frame more.
    counter = iter(range(100))
    assert settled_frame(lambda: str(next(counter)).encode(), max_frames=4) == b"4"
    assert settled_frame(lambda: b"only", max_frames=0) == b"only"


def test_a_recording_from_cached_scenarios_holds_what_one_logged_afresh_holds(
    results: SuiteResult, tmp_path: Path
) -> None:
    # Each scenario's part is logged into a recording of its own, kept in the cache, and its
    # chunks sent into the suite's; the second time every part comes from the cache.
    keyed = dataclasses.replace(results, scenarios=[
        dataclasses.replace(item, content_hash=f"{i:032x}")
        for i, item in enumerate(results.scenarios)])  # fmt: skip
    cache = ResultCache(tmp_path / "cache")
    direct = _read(write_recording(keyed, tmp_path / "direct.rrd"))
    for name in ("first.rrd", "again.rrd"):
        table = _read(write_recording(keyed, tmp_path / name, cache=cache))
        assert table.keys() == direct.keys()
        for key, columns in direct.items():
            same = [c for c in columns if c != "RecordingInfo:start_time"]  # each its own
            assert {c: sorted(map(repr, table[key][c])) for c in same} == {
                c: sorted(map(repr, columns[c])) for c in same}, key  # fmt: skip
    assert sorted(p.suffix for p, _, _ in cache.usage()) == [".rrd", ".rrd"]
    assert [s.recording_id for s in RrdReader(tmp_path / "again.rrd").recordings()] != [
        s.recording_id for s in RrdReader(tmp_path / "first.rrd").recordings()]  # fmt: skip
