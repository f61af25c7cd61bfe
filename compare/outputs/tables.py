"""The Markdown tables shared by the report and the Rerun recording."""

from __future__ import annotations

import math
from collections.abc import Sequence

from ddxval.compare.outputs.findings import OwnBudget
from ddxval.compare.outputs.formatting import format_length
from ddxval.compare.pipeline.results import ScenarioResult
from ddxval.explanation import MAX_UNCERTAINTY_M
from ddxval.simulator import Failure


def _cell(text: object) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def markdown_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> list[str]:
    """A Markdown table of ``rows`` under ``header``, with the blank line after it."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(value) for value in row) + " |" for row in rows]
    return [*lines, ""]


def budget_table(item: ScenarioResult) -> list[str]:
    """The steps of a scenario's budget as a Markdown table (empty without a budget)."""
    budget = item.budget
    if budget is None:
        return []
    rows = [["start", "", "", "", "", format_length(math.hypot(*budget.divergence_m)), "", "", ""]]
    for step in budget.steps:
        rows.append([
            step.name,
            step.cause,
            format_length(step.predicted_m),
            format_length(step.modelled_m),
            "n/a" if math.isnan(step.prediction_error) else f"{step.prediction_error:.2%}",
            format_length(step.remaining_norm_m),
            format_length(step.remaining_along_m),
            format_length(step.remaining_cross_m),
            f"{step.heading_gap_rad:.3g}",
        ])  # fmt: skip
    header = ["step", "cause", "predicted shift", "modelled shift", "prediction off by",
              "gap left", "along MuJoCo's heading", "across", "heading gap (rad)"]  # fmt: skip
    residual = format_length(budget.residual_m)
    state = ("closed" if budget.closed else f"open: {residual} unexplained, its largest "
             f"remaining cause {budget.largest_open_cause}")  # fmt: skip
    unpredicted = [f"- {step.name}: no closed form, {step.unpredicted_because}."
                   for step in budget.steps if step.unpredicted_because]  # fmt: skip
    return [
        f"Error budget ({budget.role}, {state}; residual {residual} beside an uncertainty of "
        f"{format_length(budget.uncertainty_m)}):",
        "",
        *markdown_table(header, rows),
        *(["", *unpredicted] if unpredicted else []),
    ]


def own_budgets_table(budgets: Sequence[OwnBudget]) -> list[str]:
    """Two or more simulators' own budgets side by side: a column of steps (name: shift) per
    simulator, their divergences at the top and residuals, uncertainties and states at the
    bottom (empty with fewer than two)."""
    if len(budgets) < 2:
        return []
    depth = max(len(b.steps) for b in budgets)
    rows = [["divergence", *(format_length(b.divergence_m) for b in budgets)]]
    for n in range(depth):
        rows.append([f"step {n + 1}", *(
            f"{b.steps[n][0]}: {format_length(b.steps[n][1])}" if n < len(b.steps) else ""
            for b in budgets)])  # fmt: skip
    rows.append(["residual", *(format_length(b.residual_m) for b in budgets)])
    rows.append(["uncertainty", *(format_length(b.uncertainty_m) for b in budgets)])
    rows.append(["state", *("closed" if b.closed else "**open**" for b in budgets)])
    return [
        "Own budgets side by side (each simulator from the reference to its own run, its steps "
        "in order with the size of each shift):",
        "",
        *markdown_table(["", *(b.simulator for b in budgets)], rows),
    ]


def explanation_tables(item: ScenarioResult) -> list[str]:
    """Each other simulator's own explanation of its divergence (``Simulator.explain``), as a
    Markdown table of its steps (empty where none explained itself)."""
    lines: list[str] = []
    for simulator, explained in item.explanations.items():
        if isinstance(explained, Failure):
            lines += [f"{simulator}'s own error budget: none, {explained.message}.", ""]
            continue
        gap = explained.divergence_m
        rows = [["start", "", "", format_length(math.hypot(*gap))]]
        for step in explained.steps:
            gap = (gap[0] - step.shift_m[0], gap[1] - step.shift_m[1])
            rows.append([step.name, step.cause, format_length(step.shift_norm_m),
                         format_length(math.hypot(*gap))])  # fmt: skip
        residual = format_length(explained.residual_m)
        state = "closed" if explained.closed else f"open: {residual} unexplained"
        if explained.uncertainty_m > MAX_UNCERTAINTY_M:
            state = (f"open: its uncertainty is above the {format_length(MAX_UNCERTAINTY_M)} a "
                     "closure allows")  # fmt: skip
        lines += [
            f"{simulator}'s own error budget ({state}; residual {residual} beside an uncertainty "
            f"of {format_length(explained.uncertainty_m)}, tolerance "
            f"{format_length(explained.tolerance_m)}; {explained.method}):",
            "",
            *markdown_table(["step", "cause", "shift", "gap left"], rows),
        ]
        if explained.left_out:
            lines += [f"Not modelled by its steps: {explained.left_out}", ""]
    return lines
