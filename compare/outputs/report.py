"""The comparison report: Markdown with PNG figures, and every metric as CSV, from a run.

``write_report`` builds the whole report in a temporary directory beside ``out_dir`` and renames
it into place only when every file is written (``ddxval.files.atomic_directory``), so a crash
leaves the previous report untouched.
Layout of ``out_dir``:

- ``report.md``: the run (versions, commit), what was compared, a summary, the checks (physics
  and regression told apart), the error budgets (a table per budget and a summary of
  residuals), with three or more simulators a table "Between simulators" (every two
  compared simulators against each other), findings, the viewer screenshot, the paper's
  figures with every simulator, and one section per scenario with its figure and metrics table;
- ``results.csv``: one row per scenario, compared simulator and metric, columns ``CSV_COLUMNS``
  (every number of the run, with the rest, is in the bundle's ``results.json``);
- ``figures/``: ``scenario_<name>.png`` per scenario (its budget's waterfall included),
  ``paper_fig4.png`` ... for the scenarios that declare ``paper_figures``, and the screenshot.

With a result cache, a figure drawn before from the same results is copied from it instead of
drawn again (``figure_key``: the content hashes of the results it shows, the scenarios' names
and descriptions, the simulators' styles, the source that draws it, matplotlib's version and
the fonts); the report says which scenarios' results came from the cache, and from which run.
"""

from __future__ import annotations

import csv
import dataclasses
import hashlib
import io
import json
import math
import multiprocessing
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from importlib import metadata
from pathlib import Path
from typing import TypeVar

from ddxval.compare.analysis.budget import PREDICTION_FLOOR_M, PREDICTION_TOLERANCE
from ddxval.compare.outputs.commands import commands_text, robot_text
from ddxval.compare.outputs.findings import (
    STANDS_APART_RATIO,
    estimate_triangle,
    own_budget,
    triangles,
)
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.outputs.styles import curves, style
from ddxval.compare.outputs.tables import (
    budget_table,
    explanation_tables,
    markdown_table,
    own_budgets_table,
)
from ddxval.compare.pipeline.cache import FIGURE, ResultCache
from ddxval.compare.pipeline.checks import KINDS, coverage_line
from ddxval.compare.pipeline.content_hash import source_digest
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.results import (
    BUNDLE_ID,
    VERDICT_RULE,
    Check,
    PairComparison,
    ScenarioResult,
    SuiteResult,
    metric_unit,
    verdict,
)
from ddxval.explanation import CLOSURE_FACTOR, CLOSURE_FLOOR_M, MAX_UNCERTAINTY_M
from ddxval.files import atomic_directory, write_bytes_atomically
from ddxval.forking import end_with_parent, heap_frozen
from ddxval.interrupts import sigint_held
from ddxval.parameters import RobotParameters
from ddxval.scenario import Scenario
from ddxval.simulator import Failure

HEADLINE_METRICS = ("position_error_final_m", "drift_per_path_length", "frechet_m")
"""Metric keys shown in the summary table."""
CSV_COLUMNS = ("scenario", "simulator", "metric", "value", "reference_uncertainty",
               "simulator_uncertainty", "unit", "verdict")  # fmt: skip
FIGURES = "figures"
Drawing = tuple[str, tuple[object, ...]]
"""A figure to draw: the name of a ``plots`` function and its arguments (the path last);
``plots`` (and matplotlib, a second to load) is loaded only where a figure is drawn."""
Aside = TypeVar("Aside")
"""The value of the work ``draw_all`` runs beside the drawing."""

SHOWN_OPTIONS: dict[str, tuple[str, ...]] = {
    "reference": ("contact_law", "method", "rtol"),
    "mujoco": ("variant", "integrator", "timestep_s"),
}
"""The options that tell runs apart, per simulator, in the scenario table (all for others), and
beside them every other option set away from its default (the twin's cone, say)."""


def _number(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.3g}"


def _anchor(name: str) -> str:
    return f"scenario-{name.lower()}"


def _verdict(item: ScenarioResult, simulator: str, key: str) -> tuple[float, str]:
    comparison = item.comparisons[simulator]
    value = float(comparison.metrics.get(key, math.nan))
    uncertainties = [item.uncertainty(item.reference, key), item.uncertainty(simulator, key)]
    return value, verdict(value, uncertainties, comparison.not_applicable.get(key))


def _checks_of(result: SuiteResult, name: str) -> list[Check]:
    return [check for check in result.checks if check.scenario == name]


def _status(result: SuiteResult, item: ScenarioResult) -> str:
    failed = [c for c in _checks_of(result, item.scenario.name) if not c.passed]
    return f"FAIL ({len(failed)})" if failed or item.failures else "pass"


def _computed_section(result: SuiteResult) -> list[str]:
    """Which scenarios this run computed, and which it read back from the result cache."""
    reused = result.reused
    total = len(result.scenarios)
    if not reused:
        return [f"Computed by this run: all {total} scenarios.", ""]
    lines = [f"Computed by this run: {total - len(reused)} of {total} scenarios. Read back from "
             f"the result cache ({len(reused)}), as earlier runs computed them with the same "
             "content hash (scenario, options, simulators, package versions and source):",
             ""]  # fmt: skip
    for item in reused:
        lines.append(f"- [`{item.scenario.name}`](#{_anchor(item.scenario.name)}): computed by "
                     f"{item.reused.computed_by} at {item.reused.computed_at}")  # type: ignore[union-attr]  # fmt: skip
    return [*lines, ""]


def _run_section(result: SuiteResult) -> list[str]:
    if not result.info:
        return []
    rows = [[f"`{key}`", value] for key, value in result.info.items()]
    return ["## Run", "", *markdown_table(["key", "value"], rows)]


def _options_summary(scenario: Scenario, name: str) -> str:
    options = scenario.options.get(name)
    if options is None:
        return f"{name}: defaults"
    fields = [f.name for f in dataclasses.fields(options)]  # type: ignore[arg-type]
    keys = [key for key in SHOWN_OPTIONS.get(name, tuple(fields)) if key in fields]
    default = type(options)()
    keys += [key for key in fields
             if key not in keys and getattr(options, key) != getattr(default, key)]  # fmt: skip
    return f"{name}: " + ", ".join(f"{key} {getattr(options, key)}" for key in keys)


def _parameters_section(result: SuiteResult) -> list[str]:
    rows: list[list[str]] = []
    for field in dataclasses.fields(RobotParameters):
        values = sorted({getattr(i.scenario.parameters, field.name) for i in result.scenarios})
        rows.append([f"`{field.name}`", ", ".join(f"{value:g}" for value in values)])
    scenario_rows = []
    for item in result.scenarios:
        s = item.scenario
        options = "; ".join(_options_summary(s, name) for name in result.simulators)
        scenario_rows.append([f"`{s.name}`", s.description, robot_text(s), commands_text(s),
                              f"{s.duration_s:g}", f"{s.friction_coefficient:g}", options,
                              s.budget or "-"])  # fmt: skip
    header = ["scenario", "description", "robot", "commands", "duration (s)", "mu",
              "simulator options", "budget"]  # fmt: skip
    simulators = ", ".join(f"**{style(n).label}** (`{n}`)" for n in result.simulators)
    return [
        "## What was compared",
        "",
        f"Simulators: {simulators}; every other simulator is compared against "
        f"`{result.reference}`. Robot parameters (where a parameter lists several values, they "
        "differ between scenarios):",
        "",
        *markdown_table(["parameter", "value"], rows),
        "Scenarios and simulator options:",
        "",
        *markdown_table(header, scenario_rows),
    ]


def _summary_section(result: SuiteResult) -> list[str]:
    header = ["scenario", "reference law", "mu"]
    for simulator in result.compared:
        header += [f"{simulator}: `{key}`" for key in HEADLINE_METRICS]
    header += ["budget residual", "result"]
    rows = []
    for item in result.scenarios:
        reference = item.scenario.options.get(result.reference)
        law = getattr(reference, "contact_law", "default")
        cells: list[str] = [f"[`{item.scenario.name}`](#{_anchor(item.scenario.name)})", law,
                            f"{item.scenario.friction_coefficient:g}"]  # fmt: skip
        for simulator in result.compared:
            for key in HEADLINE_METRICS:
                if simulator not in item.comparisons:
                    cells.append("failed")
                    continue
                value, said = _verdict(item, simulator, key)
                cells.append("n/a" if said == "not applicable" else f"{_number(value)} ({said})")
        budget = item.budget
        cells.append(
            "-"
            if budget is None
            else f"{format_length(budget.residual_m)} ({'closed' if budget.closed else 'open'})"
        )
        cells.append(_status(result, item))
        rows.append(cells)
    return ["## Summary", "", *markdown_table(header, rows), f"Verdict rule: {VERDICT_RULE}.", ""]


BETWEEN_METRICS = ("position_error_final_m", "frechet_m", "final_heading_error_rad")
"""Metric keys shown for each pair of simulators in the table "Between simulators"."""


def _pair_cells(item: ScenarioResult, pair: PairComparison) -> list[str]:
    cells = []
    for key in BETWEEN_METRICS:
        value = float(pair.metrics.get(key, math.nan))
        if key not in pair.metrics or key in pair.not_applicable:
            cells.append("n/a")
            continue
        own = [item.uncertainty(pair.first, key), item.uncertainty(pair.second, key)]
        shown = format_length(value) if METRICS[key].unit == "m" else _number(value)
        cells.append(f"{shown} ({verdict(value, own)})")
    return cells


def _between_section(result: SuiteResult) -> list[str]:
    """With three or more simulators: every pair of the compared ones, against each other
    beside each one's final distance from the reference, and which of the three stands apart
    (``findings.Triangle``)."""
    rows = []
    for item in result.scenarios:
        apart = {(t.pair.first, t.pair.second): t for t in triangles(item)}
        for pair in item.pairs:
            triangle = apart.get((pair.first, pair.second))
            odd = triangle.stands_apart(item.reference) if triangle else ""
            from_reference = [format_length(item.comparisons[n].metrics.get(
                "position_error_final_m", math.nan)) if n in item.comparisons else "failed"
                for n in (pair.first, pair.second)]  # fmt: skip
            exact = estimate_triangle(item, pair) if triangle else None
            exact_odd = "-" if exact is None else exact.stands_apart(item.reference) or "none"
            rows.append([f"[`{item.scenario.name}`](#{_anchor(item.scenario.name)})",
                         f"{pair.first} - {pair.second}", *_pair_cells(item, pair),
                         *from_reference, odd or ("none" if triangle else "-"),
                         exact_odd, *_own_cells(item, pair)])  # fmt: skip
    if not rows:
        return []
    header = ["scenario", "pair", *(f"`{key}`" for key in BETWEEN_METRICS),
              "first from the reference (final)", "second from the reference (final)",
              "stands apart", "stands apart, solved exactly", "first's own budget",
              "second's own budget"]  # fmt: skip
    return [
        "## Between simulators",
        "",
        "Every two simulators other than the reference, measured against each other with the "
        "same metrics (on the first one's samples; verdicts against the larger of their two "
        "numerical uncertainties), beside each one's final distance from the reference. One of "
        f"three stands apart when the other two end closer to each other than 1/"
        f"{STANDS_APART_RATIO:g} of its distance from either: on their runs, and solved "
        "exactly (on their converged estimates, each one's numerical error removed). Each "
        "one's own budget (the suite's for the MuJoCo twin, `Simulator.explain` for a plugin): "
        "its divergence, its largest step and whether it closes.",
        "",
        *markdown_table(header, rows),
    ]


def _own_cells(item: ScenarioResult, pair: PairComparison) -> list[str]:
    cells = []
    for name in (pair.first, pair.second):
        budget = own_budget(item, name)
        if budget is None:
            cells.append("-")
            continue
        step, size = budget.largest
        state = "closed" if budget.closed else "**open**"
        cells.append(f"{format_length(budget.divergence_m)}: {step} {format_length(size)}, "
                     f"{state}")  # fmt: skip
    return cells


def _checks_section(result: SuiteResult) -> list[str]:
    counts = []
    for kind in KINDS:
        of_kind = [c for c in result.checks if c.kind == kind]
        if of_kind:
            passed = sum(c.passed for c in of_kind)
            counts.append([kind, str(len(of_kind)), str(passed), str(len(of_kind) - passed)])
    lines = [
        "## Checks",
        "",
        "Three kinds. **physics**: follows from first principles and holds whatever was measured "
        'before: every `budget = "check"` scenario\'s error budget closes (residual <= '
        f"max({CLOSURE_FLOOR_M * 1e6:g} µm, {CLOSURE_FACTOR:g} x the comparison's own "
        f"uncertainty)) and each of its steps above {PREDICTION_FLOOR_M * 1000:g} mm was "
        f"predicted in closed form within {PREDICTION_TOLERANCE:.0%}. **regression**: measured "
        "bands (the tolerance file, regenerated by `ddxval tolerances --measure BUNDLE`), which "
        "notice any change but cannot say it is right. **run**: every simulator simulated every "
        "scenario.",
        "",
    ]
    if counts:
        lines += markdown_table(["kind", "checks", "passed", "failed"], counts)
    lines += [f"By simulator: {coverage_line(result)}. A simulator with 0 checks is compared "
              "and shown, but nothing holds it to a band or a closing budget.", ""]  # fmt: skip
    failed = result.failed_checks
    if failed:
        lines += ["Failed checks:", ""]
        lines += [f"- [{c.kind}] {c.scenario}: {c.message}" for c in failed]
        lines.append("")
    elif result.checks:
        lines += ["Every check passed.", ""]
    else:
        lines += ["No checks were run on this result.", ""]
    return lines


def _budget_summary(result: SuiteResult) -> list[str]:
    budgets = [item.budget for item in result.scenarios if item.budget is not None]
    if not budgets:
        return _explanation_summary(result)
    rows = []
    for b in budgets:
        lengths = (math.hypot(*b.divergence_m), b.residual_m, b.residual_max_m, b.uncertainty_m,
                   b.tolerance_m)  # fmt: skip
        state = "closed" if b.closed else f"**open**: {b.largest_open_cause}"
        link = f"[`{b.scenario}`](#{_anchor(b.scenario)})"
        rows.append([link, b.role, *map(format_length, lengths), state])
    header = ["scenario", "role", "divergence", "residual (final)", "residual (max over run)",
              "uncertainty", "tolerance", "state"]  # fmt: skip
    return [
        "## Error budgets",
        "",
        "Each budget walks from the reference as configured to MuJoCo's equations, one "
        "modelling difference per step (re-simulated, and predicted beforehand in closed form), "
        "then moves MuJoCo from its timestep to its dt -> 0 limit; what is left is the residual. "
        "`check` budgets must close, `report` budgets show how far the explanation gets.",
        "",
        *markdown_table(header, rows),
        *_explanation_summary(result),
    ]


def _explanation_summary(result: SuiteResult) -> list[str]:
    """One row per other simulator's own explanation (``Simulator.explain``), if any."""
    rows = []
    for item in result.scenarios:
        link = f"[`{item.scenario.name}`](#{_anchor(item.scenario.name)})"
        for simulator, e in item.explanations.items():
            if isinstance(e, Failure):
                rows.append([link, simulator, "", "", "", "", f"**failed**: {e.message}"])
                continue
            lengths = (math.hypot(*e.divergence_m), e.residual_m, e.uncertainty_m, e.tolerance_m)
            rows.append([link, simulator, *map(format_length, lengths),
                         "closed" if e.closed else "**open**"])  # fmt: skip
    if not rows:
        return []
    header = ["scenario", "simulator", "divergence", "residual", "uncertainty", "tolerance",
              "state"]  # fmt: skip
    return [
        "Simulators that explain their own divergence from the reference (`Simulator.explain`: "
        "each from its own equations, step by step, by the same closure rule, its uncertainty "
        f"at most {format_length(MAX_UNCERTAINTY_M)}):",
        "",
        *markdown_table(header, rows),
    ]


def _metrics_table(item: ScenarioResult, simulator: str) -> list[str]:
    comparison = item.comparisons[simulator]
    rows = []
    for key in METRICS:
        value, said = _verdict(item, simulator, key)
        ref_unc = item.uncertainty(item.reference, key)
        own = item.uncertainty(simulator, key)
        noise = max((u for u in (ref_unc, own) if not math.isnan(u)), default=math.nan)
        ratio = abs(value) / noise if noise > 0 else math.nan
        reason = comparison.not_applicable.get(key)
        rows.append([f"`{key}`", METRICS[key].unit, "n/a" if reason else _number(value),
                     _number(ref_unc), _number(own), _number(ratio),
                     f"not applicable: {reason}" if reason else said])  # fmt: skip
    header = ["metric", "unit", f"{simulator} vs {item.reference}",
              f"{item.reference} numerical uncertainty", f"{simulator} numerical uncertainty",
              "divergence / larger uncertainty", "model form or noise?"]  # fmt: skip
    return markdown_table(header, rows)


def _scenario_section(result: SuiteResult, item: ScenarioResult, figure: str) -> list[str]:
    s = item.scenario
    lines = [f"### Scenario `{s.name}`", "", s.description or "(no description)", "",
             f"![{s.name}: every simulator, errors and budget]({figure})", ""]  # fmt: skip
    if item.reused is not None:
        lines += [f"Results {item.reused} (not simulated by this run).", ""]
    if item.failures:
        lines += ["Simulations that failed:", "", *(f"- {f}" for f in item.failures), ""]
    failed = [c for c in _checks_of(result, s.name) if not c.passed]
    if failed:
        lines += ["Failed checks:", "", *(f"- [{c.kind}] {c.message}" for c in failed), ""]
    elif _checks_of(result, s.name):
        lines += ["All checks passed.", ""]
    for simulator in item.comparisons:
        lines += _metrics_table(item, simulator)
    lines += budget_table(item) + explanation_tables(item)
    budgets = [b for name in result.simulators if (b := own_budget(item, name)) is not None]
    lines += own_budgets_table(budgets)
    return lines


def _csv(result: SuiteResult) -> bytes:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for item in result.scenarios:
        for simulator, comparison in item.comparisons.items():
            for key, value in comparison.metrics.items():
                ref_unc = item.uncertainty(item.reference, key)
                own = item.uncertainty(simulator, key)
                writer.writerow([item.scenario.name, simulator, key, repr(value),
                                 "" if math.isnan(ref_unc) else repr(ref_unc),
                                 "" if math.isnan(own) else repr(own), metric_unit(key),
                                 _verdict(item, simulator, key)[1]])  # fmt: skip
    return buffer.getvalue().encode()


def _paper_figures(
    result: SuiteResult, directory: Path, drawings: list[Drawing]
) -> list[tuple[str, str]]:
    """The paper figures the scenarios declare, added to ``drawings``; (path, caption) each."""
    by_figure: dict[int, list[ScenarioResult]] = {}
    for item in result.scenarios:
        if item.runs[item.reference].ok:
            for number in item.scenario.paper_figures:
                by_figure.setdefault(number, []).append(item)
    drawn = []
    for number, draw in ((4, "plot_paper_fig4"), (5, "plot_paper_fig5")):
        for item in by_figure.get(number, [])[:1]:
            path = f"{FIGURES}/paper_fig{number}.png"
            drawings.append((draw, (item, directory / path)))
            drawn.append((path, f"Fig. {number}, scenario `{item.scenario.name}`."))
    if by_figure.get(6):
        path = f"{FIGURES}/paper_fig6.png"
        drawings.append(("plot_paper_fig6", (by_figure[6], directory / path)))
        names = ", ".join(f"`{i.scenario.name}`" for i in by_figure[6])
        caption = f"Fig. 6 (friction coefficients), scenarios {names}: colour is mu, line style "
        drawn.append((path, caption + "the simulator."))
    return drawn


def figure_key(drawing: Drawing) -> str:
    """The content hash of what a figure draws: its function, the content hashes of the
    results it shows (a scenario's, or every scenario of a paper figure), their names and
    descriptions, the simulators' styles, the source that draws it (``content_hash``'s
    presentation digest), matplotlib's version and, where a name or description is not
    ASCII, the fonts that may draw it (``ddxval.fonts``: DejaVu Sans draws the rest); "" if a
    result shown has no content hash (then it is drawn each time)."""
    name, arguments = drawing
    shown = arguments[0]
    items: list[ScenarioResult] = list(shown) if isinstance(shown, list | tuple) else [shown]  # type: ignore[arg-type]
    if not all(item.content_hash for item in items):
        return ""
    texts = [[i.content_hash, i.scenario.name, i.scenario.description] for i in items]
    names = sorted({robot for item in items for robot, _ in curves(item)})
    document: dict[str, object] = {
        "figure": name,
        "results": texts,
        "styles": {robot: dataclasses.astuple(style(robot)) for robot in names},
        "source": source_digest(presentation=True),
        "matplotlib": metadata.version("matplotlib"),
    }
    if not all(text.isascii() for entry in texts for text in entry):
        from ddxval import fonts

        document["fonts"] = fonts.families()
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def _from_cache(drawings: Sequence[Drawing], cache: ResultCache | None) -> list[Drawing]:
    """Write each figure the cache holds (its PNG copied); the drawings still to draw."""
    if cache is None:
        return list(drawings)
    missing = []
    for drawing in drawings:
        key = figure_key(drawing)
        data = cache.read(FIGURE, key) if key else None
        if data is None:
            missing.append(drawing)
        else:
            write_bytes_atomically(drawing[1][-1], data)  # type: ignore[arg-type]
    return missing


def _into_cache(drawings: Sequence[Drawing], cache: ResultCache | None) -> None:
    """Keep each figure drawn in the cache (those whose results have a content hash)."""
    for drawing in drawings if cache is not None else ():
        key = figure_key(drawing)
        if key:
            cache.write(FIGURE, key, Path(drawing[1][-1]).read_bytes())  # type: ignore[union-attr, arg-type]


def _figures(
    drawings: Sequence[Drawing],
    workers: int | None,
    screenshot: Path | Callable[[], Path | None] | None,
    cache: ResultCache | None,
) -> Path | None:
    """Every figure, copied from the cache or drawn (and kept in it), a callable ``screenshot``
    made meanwhile (``draw_all``); returns what it made."""
    missing = _from_cache(drawings, cache)
    made = draw_all(missing, workers, aside=screenshot if callable(screenshot) else None)
    _into_cache(missing, cache)
    return made


_FORKED_DRAWINGS: list[Drawing] = []
"""The drawings of the ``draw_all`` call in progress: forked workers inherit the list and are
sent only indices into it (the figures' data is never pickled)."""


def _draw(drawing: Drawing) -> None:
    from ddxval.compare.outputs import plots

    name, arguments = drawing
    getattr(plots, name)(*arguments)


def _draw_forked(index: int) -> None:
    _draw(_FORKED_DRAWINGS[index])


def draw_all(
    drawings: Sequence[Drawing],
    workers: int | None = None,
    aside: Callable[[], Aside] | None = None,
) -> Aside | None:
    """Draw every figure, on ``workers`` processes (default: one per core, at most one per
    figure). Each figure costs about half a second of matplotlib, which draws in one thread at
    a time: the figures were the report's slowest part. The processes are forked, so they see
    the drawings in this process's memory and write their PNGs themselves; where the platform
    cannot fork, or with one worker, the figures are drawn here one after the other. An
    exception in any drawing is raised here.

    ``aside`` (if given) runs meanwhile on a thread of this process, started once the workers
    are forked (a fork then copies no thread in the middle of its work), and its value is
    returned: work that leaves the drawing processes a core (writing the Rerun recording, the
    viewer's screenshot) then costs no wall time of its own. Without workers it runs first.
    """
    workers = min(len(drawings), workers or os.cpu_count() or 1)
    if workers <= 1 or "fork" not in multiprocessing.get_all_start_methods():
        value = aside() if aside is not None else None
        for drawing in drawings:
            _draw(drawing)
        return value
    _FORKED_DRAWINGS[:] = drawings  # before the pool forks its workers, at the first submit
    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                               initializer=end_with_parent, initargs=(os.getpid(),))  # fmt: skip
    try:
        # Python forks every worker of a fork-context pool at the first submit: with SIGINT
        # held, the workers never see a Ctrl-C (ddxval.interrupts), which this process answers.
        with sigint_held(), heap_frozen():
            drawn = [pool.submit(_draw_forked, i) for i in range(len(drawings))]
        with ThreadPoolExecutor(1) as thread:
            beside = thread.submit(aside) if aside is not None else None
            for done in drawn:
                done.result()
            return beside.result() if beside is not None else None
    finally:
        pool.shutdown(cancel_futures=True)  # after an error or Ctrl-C: no drawing started anew
        _FORKED_DRAWINGS.clear()


def _markdown(
    result: SuiteResult,
    *,
    findings: Sequence[str],
    screenshot: str | None,
    paper: Sequence[tuple[str, str]],
    figures: dict[str, str],
    bundle_link: str | None,
) -> str:
    passed = sum(_status(result, item) == "pass" for item in result.scenarios)
    numbers = (
        f"Every number: [results.json]({bundle_link}) (the results bundle); "
        if (bundle_link)
        else ""
    )
    made_from = (f" Made from the bundle `{result.info[BUNDLE_ID]}`."
                 if BUNDLE_ID in result.info else "")  # fmt: skip
    lines = [
        "# ddxval cross-validation report",
        "",
        f"{len(result.scenarios)} scenarios on {len(result.simulators)} simulators, {passed} "
        f"passed every check they were held to. {numbers}per metric: "
        f"[results.csv](results.csv).{made_from}",
        "",
        f"Checked: {coverage_line(result)}.",
        "",
        *_computed_section(result),
    ]
    lines += _run_section(result)
    lines += _parameters_section(result)
    lines += _summary_section(result)
    lines += _between_section(result)
    lines += _checks_section(result)
    lines += _budget_summary(result)
    if findings:
        lines += ["## Findings", "", *(f"- {finding}" for finding in findings), ""]
    if screenshot is not None:
        lines += ["## Rerun viewer", "", f"![Rerun viewer screenshot]({screenshot})", ""]
    if paper:
        lines += ["## The paper's figures, every simulator overlaid", ""]
        for figure, caption in paper:
            lines += [f"![{caption}]({figure})", "", f"*{caption}*", ""]
    legend = "; ".join(f"{style(n).label}: {style(n).linestyle!r}" for n in result.simulators)
    lines += ["## Scenarios", "", f"Line styles: {legend}; the budget's aligned reference "
              "green dotted.", ""]  # fmt: skip
    for item in result.scenarios:
        lines += _scenario_section(result, item, figures[item.scenario.name])
    lines += ["## Metric definitions", ""]
    for key, metric in METRICS.items():
        lines.append(f"- `{key}` ({metric.unit}): {metric.description}")
    return "\n".join(lines) + "\n"


def write_report(
    result: SuiteResult,
    out_dir: Path,
    *,
    findings: Sequence[str] = (),
    screenshot: Path | Callable[[], Path | None] | None = None,
    bundle: Path | None = None,
    workers: int | None = None,
    cache: ResultCache | None = None,
) -> Path:
    """Write the report into ``out_dir`` (replacing any earlier one) and return its report.md.

    Args:
        result: the run, its checks included (``ddxval.compare.pipeline.checks``).
        out_dir: the report directory; its parent is created if needed.
        findings: sentences listed under "Findings".
        screenshot: a PNG of the Rerun viewer, copied into ``figures/``; or a function that
            makes it (or returns None: no screenshot), run while the figures are drawn
            (``draw_all``'s ``aside``: the viewer renders in a process of its own).
        bundle: the results bundle the run was written to, linked from the report.
        workers: processes drawing the figures (``draw_all``; default: one per core).
        cache: the result cache: figures it holds are copied, not drawn, and those drawn are
            kept in it (module docstring).
    """
    if not result.scenarios:
        raise ValueError("write_report needs at least one scenario")
    names = [item.scenario.name for item in result.scenarios]
    if len(set(names)) != len(names):
        raise ValueError("write_report needs results with distinct scenario names")
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    shot = None
    if screenshot is not None and not callable(screenshot):  # read first: fail before drawing
        shot = (Path(screenshot).suffix, Path(screenshot).read_bytes())
    with atomic_directory(out_dir) as built:
        (built / FIGURES).mkdir()
        figures = {}
        drawings: list[Drawing] = []
        for item in result.scenarios:
            figures[item.scenario.name] = f"{FIGURES}/scenario_{item.scenario.name}.png"
            drawings.append(("plot_scenario", (item, built / figures[item.scenario.name])))
        paper = _paper_figures(result, built, drawings)
        made = _figures(drawings, workers, screenshot, cache)
        if made is not None:
            shot = (made.suffix, made.read_bytes())
        shot_link = None
        if shot is not None:
            shot_link = f"{FIGURES}/rerun_viewer{shot[0]}"
            write_bytes_atomically(built / shot_link, shot[1])
        link = None
        if bundle is not None:
            link = os.path.relpath(Path(bundle).resolve() / "results.json", out_dir.resolve())
        write_bytes_atomically(built / "results.csv", _csv(result))
        markdown = _markdown(result, findings=findings, screenshot=shot_link, paper=paper,
                             figures=figures, bundle_link=link)  # fmt: skip
        write_bytes_atomically(built / "report.md", markdown.encode())
    return out_dir / "report.md"
