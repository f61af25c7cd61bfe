"""The comparison report: Markdown with PNG figures, plus every number as JSON and CSV.

``write_report`` builds the whole report in a temporary directory beside ``out_dir`` and renames
it into place only when every file is written, so a crash leaves the previous report untouched.
Layout of ``out_dir``:

- ``report.md``: parameters, summary, findings, Rerun screenshot, paper figures, one section per
  scenario with its figure and metrics table (divergence beside both numerical uncertainties);
- ``results.json``: ``{"extra": {...}, "verdict_rule": str, "scenarios": [...]}``, each scenario
  with its name, description, duration, voltages, ``parameters`` (mu is
  ``parameters.friction_coefficient``), ``reference_options`` (``contact_law``, solver),
  ``mujoco_options`` (``variant``, ``timestep_s``, ...), ``reference_info``, ``mujoco_info``,
  ``passed``, ``failures`` and ``metrics``: key -> ``{value, reference_uncertainty,
  mujoco_uncertainty, unit, verdict}``; numbers that are NaN, infinite or missing are ``null``;
- ``results.csv``: one row per scenario and metric, columns ``CSV_COLUMNS``;
- ``figures/``: ``scenario_<name>.png`` per scenario, ``paper_fig4.png`` ... when present,
  and the Rerun screenshot when given.

The paper figures are found by scenario name (``PAPER_FIG4``, ``PAPER_FIG5``, ``PAPER_FIG6``):
Fig. 4 needs ``paper_10_10``, Fig. 5 ``paper_10_15``, Fig. 6 at least two of the mu variants,
drawn in order of the scenarios' friction coefficients.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
import numbers
import os
import shutil
import tempfile
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from pathlib import Path

from compare import plots
from compare.metrics import METRICS
from compare.results import ComparisonResult
from ddxval.files import write_bytes_atomically
from ddxval.parameters import RobotParameters

PAPER_FIG4 = "paper_10_10"
PAPER_FIG5 = "paper_10_15"
PAPER_FIG6 = ("paper_10_15_mu05", "paper_10_15", "paper_10_15_mu07", "paper_10_15_mu08")

HEADLINE_METRICS = ("position_error_final_m", "drift_per_path_length", "frechet_m")
"""Metric keys shown in the summary table, where a result has them."""

MODEL_FORM_RATIO = 10.0
"""A divergence above this many times the larger numerical uncertainty is called model form."""

VERDICT_RULE = (
    f"model form: divergence > {MODEL_FORM_RATIO:g} x the larger numerical uncertainty; "
    "numerical noise: divergence <= the larger uncertainty; unclear: in between; "
    "no uncertainty: neither simulator's uncertainty was measured"
)

CSV_COLUMNS = (
    "scenario",
    "metric",
    "value",
    "reference_uncertainty",
    "mujoco_uncertainty",
    "unit",
    "verdict",
)

FIGURES = "figures"
DIR_MODE = 0o755
"""Permissions of the report directory (a temporary directory starts private)."""


def verdict(divergence: float, reference_uncertainty: float, mujoco_uncertainty: float) -> str:
    """Whether a divergence is model form or numerical noise (``VERDICT_RULE``); NaN: missing."""
    if math.isnan(divergence):
        return "n/a"
    known = [abs(u) for u in (reference_uncertainty, mujoco_uncertainty) if not math.isnan(u)]
    if not known:
        return "no uncertainty"
    noise = max(known)
    if abs(divergence) <= noise:
        return "numerical noise"
    if abs(divergence) > MODEL_FORM_RATIO * noise:
        return "model form"
    return "unclear"


def metric_unit_and_description(key: str) -> tuple[str, str]:
    """A metric's unit and description from ``compare.metrics.METRICS`` ("[unit] description").

    A key not listed there has no unit and is its own description.
    """
    text = METRICS.get(key)
    if text is None:
        return "", key
    if text.startswith("[") and "]" in text:
        unit, _, description = text[1:].partition("]")
        return unit.strip(), description.strip()
    return "", text.strip()


def _triple(result: ComparisonResult, key: str) -> tuple[float, float, float]:
    """(divergence, reference uncertainty, MuJoCo uncertainty); NaN where missing."""
    return (
        float(result.metrics.get(key, math.nan)),
        float(result.reference_uncertainty.get(key, math.nan)),
        float(result.mujoco_uncertainty.get(key, math.nan)),
    )


def _json_value(value: float | int | str) -> float | int | str | None:
    """A JSON-safe scalar: numpy numbers become Python ones, NaN and infinities null."""
    if isinstance(value, str):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    number = float(value)
    return number if math.isfinite(number) else None


def _number(value: float) -> str:
    return "n/a" if math.isnan(value) else f"{value:.3g}"


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(value) for value in row) + " |" for row in rows]
    return [*lines, ""]


def _by_name(results: Sequence[ComparisonResult]) -> dict[str, ComparisonResult]:
    named = {result.scenario.name: result for result in results}
    if len(named) != len(results):
        raise ValueError("write_report needs results with distinct scenario names")
    return named


def _scenario_record(result: ComparisonResult) -> dict[str, object]:
    scenario = result.scenario
    record: dict[str, object] = {
        "name": scenario.name,
        "description": scenario.description,
        "duration_s": scenario.duration_s,
        "sample_period_s": scenario.sample_period_s,
        "left_voltage": repr(scenario.left_voltage),
        "right_voltage": repr(scenario.right_voltage),
        "parameters": dataclasses.asdict(scenario.parameters),
        "reference_options": dataclasses.asdict(scenario.reference),
        "mujoco_options": dataclasses.asdict(scenario.mujoco),
        "reference_info": {k: _json_value(v) for k, v in result.reference.info.items()},
        "mujoco_info": {k: _json_value(v) for k, v in result.mujoco.info.items()},
        "passed": not result.failures,
        "failures": list(result.failures),
    }
    table: dict[str, dict[str, object]] = {}
    for key in result.metrics:
        value, ref_unc, mj_unc = _triple(result, key)
        table[key] = {
            "value": _json_value(value),
            "reference_uncertainty": _json_value(ref_unc),
            "mujoco_uncertainty": _json_value(mj_unc),
            "unit": metric_unit_and_description(key)[0],
            "verdict": verdict(value, ref_unc, mj_unc),
        }
    record["metrics"] = table
    return record


def _results_json(results: Sequence[ComparisonResult], extra: Mapping[str, str]) -> bytes:
    document = {
        "extra": dict(extra),
        "verdict_rule": VERDICT_RULE,
        "scenarios": [_scenario_record(result) for result in results],
    }
    return (json.dumps(document, indent=2, allow_nan=False) + "\n").encode()


def _results_csv(results: Sequence[ComparisonResult]) -> bytes:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for result in results:
        for key in result.metrics:
            value, ref_unc, mj_unc = _triple(result, key)
            writer.writerow(
                [
                    result.scenario.name,
                    key,
                    repr(value),
                    "" if math.isnan(ref_unc) else repr(ref_unc),
                    "" if math.isnan(mj_unc) else repr(mj_unc),
                    metric_unit_and_description(key)[0],
                    verdict(value, ref_unc, mj_unc),
                ]
            )
    return buffer.getvalue().encode()


def _paper_figures(
    named: Mapping[str, ComparisonResult],
) -> list[tuple[str, str, Callable[[Path], Path]]]:
    """(file name, caption, draw into a path) for each paper figure the results allow."""
    figures: list[tuple[str, str, Callable[[Path], Path]]] = []
    if PAPER_FIG4 in named:
        caption = f"Fig. 4 (equal voltages), scenario `{PAPER_FIG4}`."
        figures.append(
            ("paper_fig4.png", caption, partial(plots.plot_paper_fig4, named[PAPER_FIG4]))
        )
    if PAPER_FIG5 in named:
        caption = f"Fig. 5 (different voltages), scenario `{PAPER_FIG5}`."
        figures.append(
            ("paper_fig5.png", caption, partial(plots.plot_paper_fig5, named[PAPER_FIG5]))
        )
    results_mu = [named[name] for name in PAPER_FIG6 if name in named]
    if len(results_mu) >= 2:
        names = ", ".join(f"`{result.scenario.name}`" for result in results_mu)
        caption = (
            f"Fig. 6 (friction coefficients), scenarios {names}: colour is mu, "
            "solid the reference, dashed MuJoCo."
        )
        figures.append(("paper_fig6.png", caption, partial(plots.plot_paper_fig6, results_mu)))
    return figures


def _parameters_section(results: Sequence[ComparisonResult]) -> list[str]:
    rows: list[list[str]] = []
    for field in dataclasses.fields(RobotParameters):
        values = sorted({getattr(result.scenario.parameters, field.name) for result in results})
        rows.append([f"`{field.name}`", ", ".join(f"{value:g}" for value in values)])
    scenario_rows = []
    for result in results:
        s = result.scenario
        scenario_rows.append(
            [
                f"`{s.name}`",
                s.description,
                f"{s.duration_s:g}",
                s.reference.contact_law,
                f"{s.reference.method}, rtol {s.reference.rtol:g}",
                f"{s.friction_coefficient:g}",
                s.mujoco.variant,
                s.mujoco.integrator,
                f"{s.mujoco.timestep_s:g}",
            ]
        )
    header = [
        "scenario",
        "description",
        "duration (s)",
        "contact law",
        "reference solver",
        "mu",
        "MuJoCo variant",
        "integrator",
        "timestep (s)",
    ]
    return [
        "## What was compared",
        "",
        "Each scenario is simulated by the bond-graph reference and by the MuJoCo twin. "
        "Robot parameters (where a parameter lists several values, they differ between scenarios):",
        "",
        *_table(["parameter", "value"], rows),
        "Scenarios and simulator options:",
        "",
        *_table(header, scenario_rows),
    ]


def _summary_section(results: Sequence[ComparisonResult], headline: Sequence[str]) -> list[str]:
    shown = [key for key in headline if any(key in result.metrics for result in results)]
    rows = []
    for result in results:
        cells: list[str] = [
            f"[`{result.scenario.name}`](#scenario-{result.scenario.name.lower()})",
            result.scenario.reference.contact_law,
            f"{result.scenario.friction_coefficient:g}",
        ]
        for key in shown:
            value, ref_unc, mj_unc = _triple(result, key)
            if math.isnan(value):
                cells.append("n/a")
            else:
                cells.append(f"{_number(value)} ({verdict(value, ref_unc, mj_unc)})")
        failed = len(result.failures)
        cells.append(f"FAIL ({failed})" if failed else "pass")
        rows.append(cells)
    header = ["scenario", "contact law", "mu", *(f"`{key}`" for key in shown), "result"]
    return ["## Summary", "", *_table(header, rows)]


def _scenario_section(result: ComparisonResult, figure: str) -> list[str]:
    s = result.scenario
    lines = [
        f"### Scenario `{s.name}`",
        "",
        s.description or "(no description)",
        "",
        f"![{s.name}: trajectory, heading, wheel speeds, position error]({figure})",
        "",
    ]
    if result.failures:
        lines += ["Failed checks:", "", *(f"- {failure}" for failure in result.failures), ""]
    else:
        lines += ["All checks passed.", ""]
    rows = []
    for key in result.metrics:
        value, ref_unc, mj_unc = _triple(result, key)
        noise = max((u for u in (ref_unc, mj_unc) if not math.isnan(u)), default=math.nan)
        ratio = abs(value) / noise if noise > 0 else math.nan
        rows.append(
            [
                f"`{key}`",
                metric_unit_and_description(key)[0],
                _number(value),
                _number(ref_unc),
                _number(mj_unc),
                _number(ratio),
                verdict(value, ref_unc, mj_unc),
            ]
        )
    header = [
        "metric",
        "unit",
        "divergence",
        "reference numerical uncertainty",
        "MuJoCo numerical uncertainty",
        "divergence / larger uncertainty",
        "model form or noise?",
    ]
    return lines + _table(header, rows)


def _markdown(
    results: Sequence[ComparisonResult],
    *,
    findings: Sequence[str],
    screenshot: str | None,
    paper: Sequence[tuple[str, str]],
    scenario_figures: Mapping[str, str],
    extra: Mapping[str, str],
    headline: Sequence[str],
) -> str:
    passed = sum(not result.failures for result in results)
    lines = [
        "# ddxval cross-validation report: bond-graph reference vs MuJoCo twin",
        "",
        f"{len(results)} scenarios, {passed} passed all checks. "
        "Machine-readable results: [results.json](results.json), [results.csv](results.csv).",
        "",
    ]
    if extra:
        lines += [
            "## Run",
            "",
            *_table(["key", "value"], [[f"`{k}`", v] for k, v in extra.items()]),
        ]
    lines += _parameters_section(results)
    lines += _summary_section(results, headline)
    lines += [
        "A divergence is set beside the numerical uncertainty of each simulator: the same metric "
        "between the reference at its tolerances and at looser ones, and between MuJoCo at its "
        f"timestep dt and at dt/2. Verdict rule: {VERDICT_RULE}.",
        "",
    ]
    if findings:
        lines += ["## Findings", "", *(f"- {finding}" for finding in findings), ""]
    if screenshot is not None:
        lines += ["## Rerun viewer", "", f"![Rerun viewer screenshot]({screenshot})", ""]
    if paper:
        lines += [
            "## The paper's figures, both simulators overlaid",
            "",
            "Reference: blue solid; MuJoCo: orange dashed (Fig. 6: see its caption).",
            "",
        ]
        for figure, caption in paper:
            lines += [f"![{caption}]({figure})", "", f"*{caption}*", ""]
    lines += ["## Scenarios", "", "Reference: blue solid; MuJoCo: orange dashed.", ""]
    for result in results:
        lines += _scenario_section(result, scenario_figures[result.scenario.name])
    used = {key for result in results for key in result.metrics}
    defined = [key for key in METRICS if key in used]
    if defined:
        lines += ["## Metric definitions", ""]
    for key in defined:
        unit, description = metric_unit_and_description(key)
        lines.append(f"- `{key}`" + (f" ({unit})" if unit else "") + f": {description}")
    return "\n".join(lines) + "\n"


def _replace_dir(built: Path, out_dir: Path) -> None:
    """Rename ``built`` to ``out_dir``, removing an earlier report there.

    Between the two renames the earlier report sits in ``<out_dir>.old-*/``: a crash exactly
    there leaves it in that directory rather than deleting it.
    """
    if not out_dir.exists():
        os.replace(built, out_dir)
        return
    trash = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f"{out_dir.name}.old-"))
    os.replace(out_dir, trash / out_dir.name)
    os.replace(built, out_dir)
    shutil.rmtree(trash)


def write_report(
    results: Sequence[ComparisonResult],
    out_dir: Path,
    *,
    findings: Sequence[str] = (),
    screenshot: Path | None = None,
    extra: Mapping[str, str] | None = None,
    headline: Sequence[str] = HEADLINE_METRICS,
) -> Path:
    """Write the report into ``out_dir`` (replacing any earlier one) and return its report.md.

    Args:
        results: one per scenario, distinct scenario names, in report order.
        out_dir: the report directory; its parent is created if needed.
        findings: sentences computed by the caller, listed under "Findings".
        screenshot: a PNG of the Rerun viewer, copied into ``figures/``.
        extra: facts about the run (commit, date, versions...), shown and stored in the JSON.
        headline: metric keys for the summary table (those no result has are left out).
    """
    if not results:
        raise ValueError("write_report needs at least one result")
    named = _by_name(results)
    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    screenshot_file = None
    if screenshot is not None:
        screenshot_file = (Path(screenshot).suffix, Path(screenshot).read_bytes())
    built = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f"{out_dir.name}.tmp-"))
    try:
        (built / FIGURES).mkdir()
        scenario_figures: dict[str, str] = {}
        for name, result in named.items():
            scenario_figures[name] = f"{FIGURES}/scenario_{name}.png"
            plots.plot_scenario(result, built / scenario_figures[name])
        paper: list[tuple[str, str]] = []
        for file_name, caption, draw in _paper_figures(named):
            draw(built / FIGURES / file_name)
            paper.append((f"{FIGURES}/{file_name}", caption))
        shot_link = None
        if screenshot_file is not None:
            suffix, data = screenshot_file
            shot_link = f"{FIGURES}/rerun_viewer{suffix}"
            write_bytes_atomically(built / shot_link, data)
        write_bytes_atomically(built / "results.json", _results_json(results, extra or {}))
        write_bytes_atomically(built / "results.csv", _results_csv(results))
        markdown = _markdown(
            results,
            findings=findings,
            screenshot=shot_link,
            paper=paper,
            scenario_figures=scenario_figures,
            extra=extra or {},
            headline=headline,
        )
        write_bytes_atomically(built / "report.md", markdown.encode())
        os.chmod(built, DIR_MODE)
        _replace_dir(built, out_dir)
    except BaseException:
        shutil.rmtree(built, ignore_errors=True)
        raise
    return out_dir / "report.md"
