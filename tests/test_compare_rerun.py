"""The suite's Rerun recording (read back from the .rrd) and the headless viewer screenshot."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import psutil
import pyarrow as pa
import pytest
from rerun.chunk import RrdReader

from compare import rerun_log
from compare.metrics import heading_error_rad, position_error_m
from compare.rerun_log import COLORS, metrics_markdown, write_recording
from compare.results import ComparisonResult
from compare.viewer import ViewerUnavailableError, screenshot
from ddxval.scenario import paper_scenario
from tests.conftest import circle_trajectory

Columns = dict[str, list[Any]]


def _result(name: str, radius_m: float, duration_s: float, n_samples: int) -> ComparisonResult:
    """Reference on a circle, MuJoCo on one 5 % wider, with made-up metrics."""
    return ComparisonResult(
        scenario=paper_scenario(name, 10.0, 15.0, duration_s=duration_s),
        reference=circle_trajectory("bgmodel", name, radius_m, 1.0, duration_s, n_samples),
        mujoco=circle_trajectory("mujoco", name, 1.05 * radius_m, 1.0, duration_s, n_samples),
        metrics={"final_position_error_m": 0.0375, "max_heading_error_rad": 0.125},
        reference_uncertainty={"final_position_error_m": 1.5e-7},
        mujoco_uncertainty={"final_position_error_m": 2.5e-4, "max_heading_error_rad": 3e-3},
    )


@pytest.fixture(scope="module")
def results() -> list[ComparisonResult]:
    return [_result("circle", 0.75, 10.0, 1001), _result("wide-turn", 1.5, 5.0, 401)]


@pytest.fixture(scope="module")
def rrd(results: list[ComparisonResult], tmp_path_factory: pytest.TempPathFactory) -> Path:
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


def test_time_series_in_columns_on_sim_time(rrd: Path, results: list[ComparisonResult]) -> None:
    table = _read(rrd)
    for result in results:
        name = result.scenario.name
        for simulator, trajectory in (("reference", result.reference), ("mujoco", result.mujoco)):
            t_ns = np.round(trajectory.t * 1e9)
            for series in ("w1", "w2", "i1", "i2", "F1", "F2", "theta"):
                columns = table[(f"/{name}/series/{series}/{simulator}", False)]
                assert np.array_equal(columns["sim_time"], t_ns)
                values = np.concatenate(columns["Scalars:scalars"])
                np.testing.assert_allclose(values, trajectory.series(series))
                style = table[(f"/{name}/series/{series}/{simulator}", True)]
                assert style["SeriesLines:colors"] == [[_rgba(COLORS[simulator])]]
        position = table[(f"/{name}/series/position_error", False)]
        assert len(position["sim_time"]) == result.reference.t.size
        np.testing.assert_allclose(
            np.concatenate(position["Scalars:scalars"]),
            position_error_m(result.reference, result.mujoco),
        )
        heading = table[(f"/{name}/series/heading_error", False)]
        np.testing.assert_allclose(
            np.concatenate(heading["Scalars:scalars"]),
            heading_error_rad(result.reference, result.mujoco),
        )


def test_poses_trails_and_true_size_geometry(rrd: Path, results: list[ComparisonResult]) -> None:
    table = _read(rrd)
    for result in results:
        name = result.scenario.name
        r = result.scenario.parameters.wheel_radius_m
        l = result.scenario.parameters.half_axle_m  # noqa: E741
        for simulator, trajectory in (("reference", result.reference), ("mujoco", result.mujoco)):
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
            assert chassis["Boxes3D:colors"] == [[_rgba(COLORS[simulator])]]
            for wheel, side in (("wheel_left", 1.0), ("wheel_right", -1.0)):
                cylinder = table[(f"{base}/robot/{wheel}", True)]
                assert cylinder["Cylinders3D:radii"][0][0] == pytest.approx(r)
                np.testing.assert_allclose(cylinder["Cylinders3D:centers"][0][0], [0, side * l, r])
    assert COLORS["reference"] != COLORS["mujoco"]


def test_metrics_panel(rrd: Path, results: list[ComparisonResult]) -> None:
    table = _read(rrd)
    for result in results:
        document = table[(f"/{result.scenario.name}/metrics", True)]
        assert document["TextDocument:media_type"] == [["text/markdown"]]
        assert document["TextDocument:text"] == [[metrics_markdown(result)]]
    text = metrics_markdown(results[0])
    assert "| final_position_error_m | 0.0375 | 1.5e-07 | 0.00025 |" in text
    assert "| max_heading_error_rad | 0.125 | n/a | 0.003 |" in text
    assert "PASSED" in text
    failed = ComparisonResult(
        results[0].scenario, results[0].reference, results[0].mujoco, {}, failures=["x > 1 m"]
    )
    assert "FAILED" in metrics_markdown(failed) and "- x > 1 m" in metrics_markdown(failed)


def test_blueprint_has_a_tab_per_scenario(rrd: Path, results: list[ComparisonResult]) -> None:
    table = _read(rrd, blueprint=True)
    tabs = [
        columns["ContainerBlueprint:display_name"][0][0]
        for columns in table.values()
        if "ContainerBlueprint:display_name" in columns
    ]
    assert sorted(tabs) == sorted(result.scenario.name for result in results)
    origins = [
        columns["ViewBlueprint:space_origin"][0][0]
        for columns in table.values()
        if "ViewBlueprint:space_origin" in columns
    ]
    for result in results:
        name = result.scenario.name
        assert f"/{name}/scene" in origins
        assert f"/{name}/metrics" in origins
        assert f"/{name}/series/position_error" in origins


def test_failed_write_leaves_no_file(
    tmp_path: Path, results: list[ComparisonResult], monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "suite.rrd"
    target.write_bytes(b"previous")

    def crash(*_: object) -> None:
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(rerun_log, "_log_result", crash)
    with pytest.raises(RuntimeError, match="simulated crash"):
        write_recording(results, target)
    assert target.read_bytes() == b"previous"
    assert [p.name for p in tmp_path.iterdir()] == ["suite.rrd"]


def test_rejects_empty_or_duplicate_scenarios(
    tmp_path: Path, results: list[ComparisonResult]
) -> None:
    with pytest.raises(ValueError, match="at least one"):
        write_recording([], tmp_path / "a.rrd")
    with pytest.raises(ValueError, match="unique"):
        write_recording([results[0], results[0]], tmp_path / "a.rrd")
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
        distance = np.abs(pixels - np.array(COLORS[simulator])).sum(axis=1)
        assert np.count_nonzero(distance < 30) > 200, f"no {simulator} colour drawn"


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
