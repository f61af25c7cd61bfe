"""Tests of the report: figures, Markdown, CSV, the all-or-nothing write, and verdicts."""

from __future__ import annotations

import csv
import functools
import math
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from matplotlib.figure import Figure
from matplotlib.image import imread

from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.compare.outputs import plots, report
from ddxval.compare.pipeline.checks import check
from ddxval.compare.pipeline.results import Check, ScenarioResult, SuiteResult, verdict
from ddxval.files import DIR_MODE, FILE_MODE
from tests.conftest import synthetic_item, synthetic_suite

PAPER_SET = {
    "paper_10_10": (10.0, 10.0, 0.6, (4,)),
    "paper_10_15": (10.0, 15.0, 0.6, (5, 6)),
    "paper_10_15_mu05": (10.0, 15.0, 0.5, (6,)),
    "paper_10_15_mu07": (10.0, 15.0, 0.7, (6,)),
    "paper_10_15_mu08": (10.0, 15.0, 0.8, (6,)),
}


@functools.cache
def _paper_items() -> tuple[ScenarioResult, ...]:
    return tuple(synthetic_item(name, *args[:3], paper_figures=args[3], budget=args[2] == 0.6)
                 for name, args in PAPER_SET.items())  # fmt: skip


def paper_suite() -> SuiteResult:
    """The paper's five scenarios, synthetic, one failed regression check on mu = 0.8."""
    items = list(_paper_items())
    failing = Check(
        "paper_10_15_mu08",
        "mujoco",
        "position_error_final_m",
        "regression",
        False,
        "position_error_final_m = 0.1 > max 0.05 (tolerances.toml: a band)",
    )
    return synthetic_suite(items, [*check(synthetic_suite(items)), failing])


def assert_valid_png(path: Path, size_in: tuple[float, float]) -> None:
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    pixels = imread(path)
    width, height = (round(side * plots.DPI) for side in size_in)
    assert pixels.shape[:2] == (height, width)
    assert float(np.var(pixels[..., :3])) > 1e-3, "image is blank"


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> tuple[SuiteResult, Path]:
    result = paper_suite()
    shot = tmp_path_factory.mktemp("shot") / "viewer.png"
    plots.plot_scenario(result.scenarios[0], shot)
    out_dir = tmp_path_factory.mktemp("out") / "report"
    report.write_report(result, out_dir, findings=["Friction mu changes nothing here."],
                        screenshot=shot)  # fmt: skip
    return result, out_dir


def test_plot_functions_write_images_of_the_stated_size(tmp_path: Path) -> None:
    items = {item.scenario.name: item for item in paper_suite().scenarios}
    fig6_inputs = [items[name] for name in PAPER_SET if 6 in PAPER_SET[name][3]]
    cases = [
        (plots.plot_scenario(items["paper_10_15"], tmp_path / "s.png"), plots.SIZE_SCENARIO_IN),
        (plots.plot_paper_fig4(items["paper_10_10"], tmp_path / "4.png"), plots.SIZE_1X2_IN),
        (plots.plot_paper_fig5(items["paper_10_15"], tmp_path / "5.png"), plots.SIZE_2X2_IN),
        (plots.plot_paper_fig6(fig6_inputs, tmp_path / "6.png"), plots.SIZE_1X2_IN),
    ]
    for path, size_in in cases:
        assert_valid_png(path, size_in)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["4.png", "5.png", "6.png", "s.png"]


def test_plot_paper_fig6_needs_results(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="at least one"):
        plots.plot_paper_fig6([], tmp_path / "6.png")


def test_the_aligned_reference_is_drawn_where_there_is_a_budget() -> None:
    with_budget, without = (
        synthetic_item("a", 10, 15, 0.6, budget=True),
        synthetic_item("b", 10, 15, 0.6),
    )
    assert [name for name, _ in plots.curves(with_budget)] == [
        "reference", "mujoco", "reference_aligned"]  # fmt: skip
    assert [name for name, _ in plots.curves(without)] == ["reference", "mujoco"]


def test_report_has_every_figure_the_scenarios_declare(built: tuple[SuiteResult, Path]) -> None:
    result, out_dir = built
    figures = out_dir / report.FIGURES
    assert out_dir.stat().st_mode & 0o777 == DIR_MODE
    assert (out_dir / "report.md").stat().st_mode & 0o777 == FILE_MODE
    for item in result.scenarios:
        assert_valid_png(figures / f"scenario_{item.scenario.name}.png", plots.SIZE_SCENARIO_IN)
    assert_valid_png(figures / "paper_fig4.png", plots.SIZE_1X2_IN)
    assert_valid_png(figures / "paper_fig5.png", plots.SIZE_2X2_IN)
    assert_valid_png(figures / "paper_fig6.png", plots.SIZE_1X2_IN)
    assert (figures / "rerun_viewer.png").is_file()


def test_markdown_links_exactly_the_files_written(built: tuple[SuiteResult, Path]) -> None:
    _, out_dir = built
    text = (out_dir / "report.md").read_text()
    links = re.findall(r"\]\(([^)#][^)]*)\)", text)
    assert links
    for link in links:
        assert (out_dir / link).is_file(), link
    written = {p.relative_to(out_dir).as_posix() for p in out_dir.rglob("*") if p.is_file()}
    assert written == set(links) | {"report.md"}


def test_markdown_states_divergence_beside_uncertainties(built: tuple[SuiteResult, Path]) -> None:
    result, out_dir = built
    text = (out_dir / "report.md").read_text()
    assert "Friction mu changes nothing here." in text
    assert "| `git commit` | abc123 |" in text
    assert "reference numerical uncertainty | mujoco numerical uncertainty" in text
    for item in result.scenarios:
        assert f"### Scenario `{item.scenario.name}`" in text
    # Divergence 1/0.3 = 3.3x the MuJoCo uncertainty: neither noise nor clearly model form.
    assert "| 3.33 | unclear |" in text
    assert "FAIL (1)" in text
    assert "- [regression] paper_10_15_mu08: position_error_final_m = 0.1 > max 0.05" in text


def test_markdown_tells_physics_from_regression_checks(built: tuple[SuiteResult, Path]) -> None:
    result, out_dir = built
    text = (out_dir / "report.md").read_text()
    physics = [c for c in result.checks if c.kind == "physics"]
    # two budgets (mu = 0.6): "budget closes", and a checked prediction for each of the two
    # steps above 0.1 mm (the dt step has no prediction)
    assert len(physics) == 6 and all(c.passed for c in physics)
    assert f"| physics | {len(physics)} | {len(physics)} | 0 |" in text
    assert "| regression | 1 | 0 | 1 |" in text
    assert "**physics**" in text and "**regression**" in text


def test_markdown_has_a_table_per_budget_and_a_summary(built: tuple[SuiteResult, Path]) -> None:
    result, out_dir = built
    text = (out_dir / "report.md").read_text()
    assert "## Error budgets" in text
    budgets = [item for item in result.scenarios if item.budget is not None]
    assert len(budgets) == 2
    for item in budgets:
        assert f"| [`{item.scenario.name}`](#scenario-{item.scenario.name}) | check |" in text
    # the synthetic budget's rows: linear creep takes 90% of the gap, the radius the rest
    assert text.count("| linear creep | MuJoCo's friction is a linear damper") == 2
    assert text.count("| MuJoCo dt -> 0 | MuJoCo's first-order time stepping") == 2


def test_csv_has_one_row_per_scenario_simulator_and_metric(
    built: tuple[SuiteResult, Path],
) -> None:
    result, out_dir = built
    with (out_dir / "results.csv").open(newline="") as file:
        rows = list(csv.DictReader(file))
    assert tuple(rows[0]) == report.CSV_COLUMNS
    expected = {(i.scenario.name, "mujoco", key): value for i in result.scenarios
                for key, value in i.comparisons["mujoco"].metrics.items()}  # fmt: skip
    got = {(r["scenario"], r["simulator"], r["metric"]): float(r["value"]) for r in rows}
    assert got == expected


@pytest.mark.parametrize("function", ["plot_scenario", "plot_paper_fig5"])
def test_crash_mid_report_keeps_previous_report(
    built: tuple[SuiteResult, Path], monkeypatch: pytest.MonkeyPatch, function: str
) -> None:
    result, out_dir = built
    before = {p: p.read_bytes() for p in out_dir.rglob("*") if p.is_file()}
    siblings = sorted(out_dir.parent.iterdir())

    def broken(*args: object) -> Path:
        raise RuntimeError("plot crashed")

    monkeypatch.setattr(plots, function, broken)
    with pytest.raises(RuntimeError, match="plot crashed"):
        report.write_report(result, out_dir)
    assert {p: p.read_bytes() for p in out_dir.rglob("*") if p.is_file()} == before
    assert sorted(out_dir.parent.iterdir()) == siblings


def test_rewrite_replaces_the_previous_report(tmp_path: Path) -> None:
    items = list(_paper_items())
    out_dir = tmp_path / "report"
    report.write_report(synthetic_suite(items[:1]), out_dir)
    (out_dir / "stale.txt").write_text("from an earlier run")
    path = report.write_report(synthetic_suite(items[1:2]), out_dir)
    assert path == out_dir / "report.md"
    assert not (out_dir / "stale.txt").exists()
    assert "paper_10_15" in path.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["report"]


def test_duplicate_scenario_names_are_refused(tmp_path: Path) -> None:
    item = synthetic_item("twice", 10.0, 10.0, 0.6)
    with pytest.raises(ValueError, match="distinct"):
        report.write_report(synthetic_suite([item, item]), tmp_path / "report")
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
    assert verdict(divergence, [reference, mujoco]) == expected
    assert verdict(divergence, [reference, mujoco], "it travels 0 m") == "not applicable"


SIZES = st.one_of(st.just(0.0), st.floats(1e-100, 1e100))
"""Metric magnitudes far from underflow and overflow, so scaling by 2**±20 is exact."""


@given(SIZES, SIZES, SIZES, st.integers(-20, 20))
def test_verdict_does_not_depend_on_units(
    divergence: float, reference: float, mujoco: float, exponent: int
) -> None:
    scale = 2.0**exponent  # exact in binary floating point
    scaled = verdict(divergence * scale, [reference * scale, mujoco * scale])
    assert scaled == verdict(divergence, [reference, mujoco])


def test_figures_drawn_in_parallel_are_the_figures_drawn_one_by_one(tmp_path: Path) -> None:
    result = synthetic_suite(list(_paper_items())[:3])
    serial = report.write_report(result, tmp_path / "serial", workers=1).parent
    parallel = report.write_report(result, tmp_path / "parallel", workers=2).parent
    files = sorted(p.relative_to(serial) for p in serial.rglob("*.png"))
    assert files and files == sorted(p.relative_to(parallel) for p in parallel.rglob("*.png"))
    for name in files:
        assert (serial / name).read_bytes() == (parallel / name).read_bytes(), name


def test_budget_chart_shows_picometre_gaps_and_the_tolerance() -> None:
    """A spin in place ends picometres apart: every bar must stand above the axis floor, and the
    closure tolerance (1 um, far above them all) must lie inside the axis."""
    item = synthetic_item("tiny", 10.0, 15.0, 0.6, budget=True)
    assert item.budget is not None
    steps = tuple(
        BudgetStep(step.name, None, (0.0, 0.0), (gap_m, 0.0), gap_m, 0.0, 0.0)
        for step, gap_m in zip(item.budget.steps, (4e-15, 6e-13, 2e-13), strict=True)
    )
    budget = Budget("tiny", "check", (2e-12, 0.0), steps, 2e-13, 1e-14, item.budget.aligned)
    ax = Figure().add_subplot()
    plots.draw_budget(ax, budget)
    bottom, top = ax.get_ylim()
    assert bottom < 4e-15  # the smallest gap
    assert top > budget.tolerance_m == 1e-6


@pytest.mark.parametrize("low, high", [(1e-12, 1e-4), (3e-6, 2e-4), (1e-10, 1e3)])
def test_log_axes_label_the_default_ticks_in_plain_text(low: float, high: float) -> None:
    """PowerOfTenFormatter labels exactly the ticks matplotlib's default formatter labels, with
    the same numbers, but as plain text (no mathtext to parse)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.ticker import LogFormatterSciNotation

    labels = {}
    for formatter in (LogFormatterSciNotation, plots.PowerOfTenFormatter):
        fig = Figure()
        FigureCanvasAgg(fig)
        ax = fig.subplots()
        ax.set_yscale("log")
        ax.set_ylim(low, high)
        ax.yaxis.set_major_formatter(formatter())
        ax.yaxis.set_minor_formatter(formatter(labelOnlyBase=False))
        fig.canvas.draw()
        ticks = [*ax.yaxis.get_major_ticks(), *ax.yaxis.get_minor_ticks()]
        labels[formatter] = [t.label1.get_text() for t in ticks]
    default, plain = labels.values()
    assert any(default) and not any("$" in text for text in plain)
    for mathtext, text in zip(default, plain, strict=True):
        assert bool(mathtext) == bool(text)
        if text:  # e.g. $\mathdefault{2\times10^{-5}}$ -> 2×10⁻⁵
            digits = str.maketrans("⁻⁰¹²³⁴⁵⁶⁷⁸⁹", "-0123456789")
            expected = re.sub(r"[^0-9\-.×]", "", mathtext.replace(r"\times", "×"))
            assert text.translate(digits) == expected, (mathtext, text)
    assert plots.PowerOfTenFormatter()(1e-5) == "10⁻⁵"
    assert plots.PowerOfTenFormatter(labelOnlyBase=False)(2e-5) == "2×10⁻⁵"
    assert plots.PowerOfTenFormatter()(1.0) == "10⁰"


def test_the_scenario_table_names_the_options_set_away_from_their_defaults() -> None:
    from ddxval import paper_scenario
    from ddxval.mjcf.options import MujocoOptions

    pyramid = MujocoOptions(cone="pyramidal")
    scenario = paper_scenario("p", 10.0, 15.0).with_options("mujoco", pyramid)
    assert report._options_summary(scenario, "mujoco") == (
        "mujoco: variant planar, integrator implicitfast, timestep_s 0.001, cone pyramidal")
    assert report._options_summary(scenario, "reference") == "reference: defaults"
def test_a_log_axis_over_many_decades_has_no_minor_ticks() -> None:
    # 2 ... 9 times each power of ten up to six decades, as matplotlib's own locator places
    # them (within the view: 8 a decade); none over seven decades.
    locator = plots.FewMinorTicks(10.0, subs=None)
    narrow = locator.tick_values(1e-6, 1e-4)
    inside = narrow[(narrow >= 1e-6) & (narrow <= 1e-4)]
    np.testing.assert_allclose(inside, [m * 10.0**e for e in (-6, -5) for m in range(2, 10)])
    assert locator.tick_values(1e-13, 1e-6).size == 0
    fig = Figure()
    ax = fig.subplots()
    plots._log_y(ax)
    ax.set_ylim(1e-13, 1e-5)
    assert ax.yaxis.get_minorticklocs().size == 0
