"""Tests of the report: figures, Markdown, JSON and CSV, and the all-or-nothing write."""

from __future__ import annotations

import csv
import dataclasses
import functools
import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.image import imread

from compare import plots, report
from compare.metrics import METRICS, divergence
from compare.results import ComparisonResult
from ddxval.files import FILE_MODE
from ddxval.scenario import paper_scenario
from tests.conftest import circle_trajectory

PAPER_SET = {
    "paper_10_10": (10.0, 10.0, 0.6),
    "paper_10_15": (10.0, 15.0, 0.6),
    "paper_10_15_mu05": (10.0, 15.0, 0.5),
    "paper_10_15_mu07": (10.0, 15.0, 0.7),
    "paper_10_15_mu08": (10.0, 15.0, 0.8),
}


def synthetic_result(name: str, left_V: float, right_V: float, mu: float) -> ComparisonResult:
    """Two circles whose radius and phase differ a little, with metrics and uncertainties."""
    scenario = paper_scenario(name, left_V, right_V, mu=mu, duration_s=10.0)
    radius = 5.0 if left_V == right_V else 0.75 + 0.1 * mu
    reference = circle_trajectory("bgmodel", name, radius_m=radius, n_samples=501)
    reference = dataclasses.replace(reference, F1=mu * 24.5 * np.exp(-reference.t))
    mujoco = circle_trajectory("mujoco", name, radius_m=radius * 1.05, phase_rad=0.02)
    mujoco = dataclasses.replace(mujoco, F1=mu * 23.0 * np.exp(-1.2 * mujoco.t))
    metrics = divergence(reference, mujoco)
    return ComparisonResult(
        scenario=scenario,
        reference=reference,
        mujoco=mujoco,
        metrics=metrics,
        reference_uncertainty={key: value * 1e-6 for key, value in metrics.items()},
        mujoco_uncertainty={key: value * 0.3 for key, value in metrics.items()},
        failures=["position_error_final_m = 0.1 m > 0.05 m"] if mu > 0.75 else [],
    )


@functools.cache
def _paper_results() -> tuple[ComparisonResult, ...]:
    return tuple(synthetic_result(name, *args) for name, args in PAPER_SET.items())


def paper_results() -> list[ComparisonResult]:
    """The paper's five scenarios, synthetic (computed once: metrics take a moment)."""
    return list(_paper_results())


def assert_valid_png(path: Path, size_in: tuple[float, float]) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = imread(path)
    width, height = (round(side * plots.DPI) for side in size_in)
    assert pixels.shape[:2] == (height, width)
    assert float(np.var(pixels[..., :3])) > 1e-3, "image is blank"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[list[ComparisonResult], Path]:
    results = paper_results()
    shot = tmp_path_factory.mktemp("shot") / "viewer.png"
    plots.plot_scenario(results[0], shot)
    out_dir = tmp_path_factory.mktemp("out") / "report"
    report.write_report(
        results,
        out_dir,
        findings=["Friction mu changes the MuJoCo trajectories by 0.1 m."],
        screenshot=shot,
        extra={"commit": "abc123"},
    )
    return results, out_dir


def test_plot_functions_write_images_of_the_stated_size(tmp_path: Path) -> None:
    results = {result.scenario.name: result for result in paper_results()}
    fig6_inputs = [results[name] for name in report.PAPER_FIG6]
    cases = [
        (plots.plot_scenario(results["paper_10_15"], tmp_path / "s.png"), plots.SIZE_2X2_IN),
        (plots.plot_paper_fig4(results["paper_10_10"], tmp_path / "4.png"), plots.SIZE_1X2_IN),
        (plots.plot_paper_fig5(results["paper_10_15"], tmp_path / "5.png"), plots.SIZE_2X2_IN),
        (plots.plot_paper_fig6(fig6_inputs, tmp_path / "6.png"), plots.SIZE_1X2_IN),
    ]
    for path, size_in in cases:
        assert_valid_png(path, size_in)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["4.png", "5.png", "6.png", "s.png"]


def test_plot_paper_fig6_needs_results(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="at least one"):
        plots.plot_paper_fig6([], tmp_path / "6.png")


def test_report_has_every_figure(built: tuple[list[ComparisonResult], Path]) -> None:
    results, out_dir = built
    figures = out_dir / report.FIGURES
    assert out_dir.stat().st_mode & 0o777 == report.DIR_MODE
    assert (out_dir / "report.md").stat().st_mode & 0o777 == FILE_MODE
    for result in results:
        assert_valid_png(figures / f"scenario_{result.scenario.name}.png", plots.SIZE_2X2_IN)
    assert_valid_png(figures / "paper_fig4.png", plots.SIZE_1X2_IN)
    assert_valid_png(figures / "paper_fig5.png", plots.SIZE_2X2_IN)
    assert_valid_png(figures / "paper_fig6.png", plots.SIZE_1X2_IN)
    assert (figures / "rerun_viewer.png").is_file()


def test_markdown_links_exactly_the_files_written(
    built: tuple[list[ComparisonResult], Path],
) -> None:
    _, out_dir = built
    text = (out_dir / "report.md").read_text()
    links = re.findall(r"\]\(([^)#][^)]*)\)", text)
    assert links
    for link in links:
        assert (out_dir / link).is_file(), link
    written = {p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*") if p.is_file()}
    assert written == set(links) | {"report.md"}


def test_markdown_states_divergence_beside_uncertainties(
    built: tuple[list[ComparisonResult], Path],
) -> None:
    results, out_dir = built
    text = (out_dir / "report.md").read_text()
    assert "Friction mu changes the MuJoCo trajectories by 0.1 m." in text
    assert "| `commit` | abc123 |" in text
    assert "reference numerical uncertainty | MuJoCo numerical uncertainty" in text
    for result in results:
        assert f"### Scenario `{result.scenario.name}`" in text
    # Divergence 1/0.3 = 3.3x the MuJoCo uncertainty: neither noise nor clearly model form.
    assert "| 3.33 | unclear |" in text
    assert "FAIL (1)" in text


def test_json_round_trips_every_metric(built: tuple[list[ComparisonResult], Path]) -> None:
    results, out_dir = built
    document = json.loads((out_dir / "results.json").read_text())
    assert document["extra"] == {"commit": "abc123"}
    records = {record["name"]: record for record in document["scenarios"]}
    assert list(records) == [result.scenario.name for result in results]
    for result in results:
        record = records[result.scenario.name]
        assert record["parameters"]["friction_coefficient"] == result.scenario.friction_coefficient
        assert record["reference_options"]["contact_law"] == "paper"
        assert record["mujoco_options"]["timestep_s"] == result.scenario.mujoco.timestep_s
        assert record["mujoco_options"]["variant"] == result.scenario.mujoco.variant
        assert record["failures"] == result.failures
        assert record["passed"] == (not result.failures)
        assert set(record["metrics"]) == set(result.metrics)
        for key, value in result.metrics.items():
            entry = record["metrics"][key]
            assert entry["value"] == value
            assert entry["reference_uncertainty"] == result.reference_uncertainty[key]
            assert entry["mujoco_uncertainty"] == result.mujoco_uncertainty[key]


def test_csv_has_one_row_per_scenario_and_metric(
    built: tuple[list[ComparisonResult], Path],
) -> None:
    results, out_dir = built
    with (out_dir / "results.csv").open(newline="") as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == report.CSV_COLUMNS
    expected = {(r.scenario.name, key): value for r in results for key, value in r.metrics.items()}
    assert {(row["scenario"], row["metric"]): float(row["value"]) for row in rows} == expected


def test_non_finite_numbers_are_json_null(tmp_path: Path) -> None:
    result = synthetic_result("blown_up", 10.0, 15.0, 0.6)
    result.metrics["position_error_final_m"] = math.inf
    result.mujoco_uncertainty.clear()
    result.mujoco.info.update(steps=np.int64(20000), wall_time_s=np.float64(math.nan))
    report.write_report([result], tmp_path / "report")
    record = json.loads((tmp_path / "report" / "results.json").read_text())["scenarios"][0]
    entry = record["metrics"]["position_error_final_m"]
    assert entry["value"] is None
    assert entry["mujoco_uncertainty"] is None
    assert entry["verdict"] == "model form"
    assert record["mujoco_info"] == {"steps": 20000, "wall_time_s": None}
    assert not (tmp_path / "report" / report.FIGURES / "paper_fig4.png").exists()


@pytest.mark.parametrize("function", ["plot_scenario", "plot_paper_fig5"])
def test_crash_mid_report_keeps_previous_report(
    built: tuple[list[ComparisonResult], Path], monkeypatch: pytest.MonkeyPatch, function: str
) -> None:
    results, out_dir = built
    before = {p: p.read_bytes() for p in out_dir.rglob("*") if p.is_file()}
    siblings = sorted(out_dir.parent.iterdir())

    def broken(*args: object) -> Path:
        raise RuntimeError("plot crashed")

    monkeypatch.setattr(plots, function, broken)
    with pytest.raises(RuntimeError, match="plot crashed"):
        report.write_report(results, out_dir)
    assert {p: p.read_bytes() for p in out_dir.rglob("*") if p.is_file()} == before
    assert sorted(out_dir.parent.iterdir()) == siblings


def test_rewrite_replaces_the_previous_report(tmp_path: Path) -> None:
    results = paper_results()
    out_dir = tmp_path / "report"
    report.write_report(results[:1], out_dir)
    (out_dir / "stale.txt").write_text("from an earlier run")
    path = report.write_report(results[1:2], out_dir)
    assert path == out_dir / "report.md"
    assert not (out_dir / "stale.txt").exists()
    assert "paper_10_15" in path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


def test_duplicate_scenario_names_are_refused(tmp_path: Path) -> None:
    result = synthetic_result("twice", 10.0, 10.0, 0.6)
    with pytest.raises(ValueError, match="distinct"):
        report.write_report([result, result], tmp_path / "report")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("divergence", "reference", "mujoco", "expected"),
    [
        (1.0, 0.01, 0.05, "model form"),
        (1.0, 0.5, 0.2, "unclear"),
        (1.0, 1e-9, 2.0, "numerical noise"),
        (0.0, 0.0, 0.0, "numerical noise"),
        (1e-3, 0.0, 0.0, "model form"),
        (1.0, math.nan, 0.05, "model form"),
        (1.0, math.nan, math.nan, "no uncertainty"),
        (math.nan, 0.1, 0.1, "n/a"),
    ],
)
def test_verdict(divergence: float, reference: float, mujoco: float, expected: str) -> None:
    assert report.verdict(divergence, reference, mujoco) == expected


def test_metric_units_and_descriptions_come_from_metrics(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(METRICS, "frechet_m", "[m] discrete Frechet distance")
    monkeypatch.setitem(METRICS, "unitless", "no brackets here")
    assert report.metric_unit_and_description("frechet_m") == ("m", "discrete Frechet distance")
    assert report.metric_unit_and_description("unitless") == ("", "no brackets here")
    assert report.metric_unit_and_description("unknown_key") == ("", "unknown_key")
    result = synthetic_result("one", 10.0, 15.0, 0.6)
    result.metrics["unknown_key"] = 1.0
    path = report.write_report([result], tmp_path / "report")
    text = path.read_text()
    assert "| `frechet_m` | m | " in text
    assert "- `frechet_m` (m): discrete Frechet distance" in text
    assert "- `unknown_key`" not in text
    assert "| `unknown_key` |  | 1 | n/a | n/a | n/a | no uncertainty |" in text


SIZES = st.one_of(st.just(0.0), st.floats(1e-100, 1e100))
"""Metric magnitudes far from underflow and overflow, so scaling by 2**±20 is exact."""


@given(SIZES, SIZES, SIZES, st.integers(-20, 20))
def test_verdict_does_not_depend_on_units(
    divergence: float, reference: float, mujoco: float, exponent: int
) -> None:
    scale = 2.0**exponent  # exact in binary floating point
    scaled = report.verdict(divergence * scale, reference * scale, mujoco * scale)
    assert scaled == report.verdict(divergence, reference, mujoco)
