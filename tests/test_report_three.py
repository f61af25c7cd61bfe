"""The report and the paper's figures with three simulators: each drawn in its own style, and
the table "Between simulators" with the distances between the two compared ones."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from matplotlib.colors import to_rgb
from matplotlib.figure import Figure
from rerun.chunk import RrdReader

from ddxval.compare.outputs import plots, report
from ddxval.compare.outputs.rerun_log import metrics_markdown, write_recording
from ddxval.compare.outputs.styles import style
from ddxval.compare.pipeline.results import Run, ScenarioResult, SuiteResult
from ddxval.compare.pipeline.suite import compare_runs
from ddxval.explanation import ExplainedStep, Explanation
from tests.conftest import synthetic_item

THIRD = "third"
"""A third simulator (not registered: it gets the first spare style)."""
MEASURED = ("position_error_final_m", "final_heading_error_rad")


def three(name: str, mu: float, paper_figures: tuple[int, ...]) -> ScenarioResult:
    """The synthetic two-simulator scenario with a third simulator: MuJoCo's trajectory moved
    2 cm along y, so it lies 2 cm from MuJoCo at every sample."""
    item = synthetic_item(name, 10.0, 15.0, mu, paper_figures=paper_figures)
    mujoco = item.trajectory("mujoco")
    assert mujoco is not None
    third = dataclasses.replace(mujoco, simulator=THIRD, y=mujoco.y + 0.02)
    runs = {**item.runs, THIRD: Run(THIRD, third)}
    comparisons, pairs = compare_runs(item.scenario, runs, MEASURED)
    return dataclasses.replace(item, runs=runs, comparisons=comparisons, pairs=pairs)


def _captured(monkeypatch: pytest.MonkeyPatch) -> list[Figure]:
    """The figures the plot functions save, kept for inspection."""
    figures: list[Figure] = []
    save = plots.save_figure

    def keep(fig: Figure, path: Path, **options: object) -> Path:
        figures.append(fig)
        return save(fig, path, **options)

    monkeypatch.setattr(plots, "save_figure", keep)
    return figures


def test_paper_figures_draw_every_simulator_in_its_own_style(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    figures = _captured(monkeypatch)
    fig5 = three("paper_10_15", 0.6, (5, 6))
    plots.plot_paper_fig5(fig5, tmp_path / "5.png")
    plots.plot_paper_fig4(fig5, tmp_path / "4.png")
    for fig, title in ((figures[0], "(b) trajectory"), (figures[0], "(c) orientation"),
                       (figures[1], "(b) trajectory")):  # fmt: skip
        shown = {line.get_label(): line for line in
                 next(ax for ax in fig.axes if ax.get_title() == title).get_lines()}  # fmt: skip
        drawn = []
        for name in ("reference", "mujoco", THIRD):
            line = shown[style(name).label]
            assert to_rgb(line.get_color()) == pytest.approx(style(name).color)
            assert line.get_linestyle() == plots.matplotlib.lines.Line2D(
                [], [], linestyle=style(name).linestyle).get_linestyle()  # fmt: skip
            drawn.append((to_rgb(line.get_color()), line.get_linestyle()))
        assert len(set(drawn)) == 3, title
    # Fig. 6: colour is mu, the line style says the simulator: three line styles per mu
    items = [three(f"mu_{round(mu * 10)}", mu, (6,)) for mu in (0.5, 0.6, 0.7)]
    plots.plot_paper_fig6(items, tmp_path / "6.png")
    (ax_xy,) = [ax for ax in figures[2].axes if ax.get_title() == "(a) trajectories"]
    per_colour: dict[tuple[float, ...], set[object]] = {}
    for line in ax_xy.get_lines():
        per_colour.setdefault(to_rgb(line.get_color()), set()).add(line.get_linestyle())
    assert len(per_colour) == 3 and all(len(styles) == 3 for styles in per_colour.values())


def test_the_report_has_a_table_between_simulators(tmp_path: Path) -> None:
    item = three("paper_10_15", 0.6, ())
    result = SuiteResult([item], ["reference", "mujoco", THIRD], "reference")
    text = report.write_report(result, tmp_path / "report", workers=1).read_text()
    assert "## Between simulators" in text
    (row,) = [line for line in text.splitlines() if "| mujoco - third |" in line]
    # 2 cm apart at every sample (a shift along y), headings equal: the final heading error 0
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    assert cells[2].startswith("20 mm (") and cells[4].startswith("0 (")
    assert cells[3] == "n/a"  # the Frechet distance was not computed
    from_reference = item.comparisons["mujoco"].metrics["position_error_final_m"]
    assert cells[5] == report.format_length(from_reference)


def test_the_report_sets_both_twins_own_budgets_side_by_side(tmp_path: Path) -> None:
    # The synthetic item carries no suite budget; each simulator explains itself here, with
    # steps that add up to its divergence (residual 0) and a 0.1 um uncertainty.
    item = three("paper_10_15", 0.6, ())
    explained = {
        "mujoco": Explanation("mujoco", "by hand", (0.03, 0.0), (
            ExplainedStep("creep", "", (0.02, 0.0)), ExplainedStep("radius", "", (0.01, 0.0))),
            1e-7),
        THIRD: Explanation(THIRD, "by hand", (0.0, 0.02), (
            ExplainedStep("solver", "", (0.0, 0.025)),), 1e-7),
    }  # fmt: skip
    item = dataclasses.replace(item, explanations=explained)
    result = SuiteResult([item], ["reference", "mujoco", THIRD], "reference")
    text = report.write_report(result, tmp_path / "report", workers=1).read_text()
    lines = text.splitlines()
    start = lines.index("|  | mujoco | third |")
    assert lines[start + 2] == "| divergence | 30 mm | 20 mm |"
    assert lines[start + 3] == "| step 1 | creep: 20 mm | solver: 25 mm |"
    assert lines[start + 4] == "| step 2 | radius: 10 mm |  |"
    assert lines[start + 5] == "| residual | 0 µm | 5 mm |"
    assert lines[start + 7] == "| state | closed | **open** |"
    # and the table between simulators names each one's largest step
    (row,) = [line for line in lines if "| mujoco - third |" in line]
    assert row.endswith("| 30 mm: creep 20 mm, closed | 20 mm: solver 25 mm, **open** |")


def test_two_simulators_have_no_table_between_simulators(tmp_path: Path) -> None:
    item = synthetic_item("paper_10_15", 10.0, 15.0, 0.6)
    result = SuiteResult([item], ["reference", "mujoco"], "reference")
    text = report.write_report(result, tmp_path / "report", workers=1).read_text()
    assert "## Between simulators" not in text


def test_the_scenario_figure_draws_the_distance_between_simulators(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    figures = _captured(monkeypatch)
    plots.plot_scenario(three("paper_10_15", 0.6, ()), tmp_path / "s.png")
    (ax,) = [ax for ax in figures[0].axes
             if ax.get_title() == "distance from the reference and between simulators"]  # fmt: skip
    lines = {line.get_label(): line for line in ax.get_lines()}
    between = lines[f"{style('mujoco').label} - {style(THIRD).label}"]
    # the third simulator is MuJoCo moved 2 cm: 2 cm apart at every sample
    assert between.get_ydata() == pytest.approx(0.02, abs=1e-12)
    assert to_rgb(between.get_color()) == pytest.approx(plots.PAIR_GREY)
    assert set(lines) >= {style("mujoco").label, style(THIRD).label}


def test_the_recording_logs_the_distance_between_simulators(tmp_path: Path) -> None:
    item = three("paper_10_15", 0.6, ())
    result = SuiteResult([item], ["reference", "mujoco", THIRD], "reference")
    reader = RrdReader(write_recording(result, tmp_path / "three.rrd"))
    values: list[float] = []
    for chunk in reader.stream(store=reader.recordings()[0]).to_chunks():
        if chunk.entity_path == f"/paper_10_15/series/position_error/mujoco-{THIRD}":
            batch = chunk.to_record_batch()
            if "Scalars:scalars" in batch.schema.names:
                values += [v[0] for v in batch.column("Scalars:scalars").to_pylist()]
    # MuJoCo's trajectory moved 2 cm: 2 cm at each of its samples
    assert len(values) == item.trajectory("mujoco").t.size  # type: ignore[union-attr]
    np.testing.assert_allclose(values, 0.02, rtol=0.0, atol=1e-12)
    markdown = metrics_markdown(item)
    assert f"| metric | {THIRD} vs mujoco | mujoco uncertainty | {THIRD} uncertainty |" in markdown
