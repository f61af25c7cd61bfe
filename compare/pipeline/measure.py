"""Regression bands measured from a results bundle: the script behind
``compare/pipeline/tolerances.toml``.

``ddxval tolerances --measure BUNDLE [--out F.toml]`` writes, for every scenario and every
metric (``metrics.METRICS``) that applies to it, a band around the divergence measured in the
bundle, with the reason:

- a divergence above ``MODEL_FORM_RATIO`` x the larger numerical uncertainty (model form) gets
  a band both ways, +-``RELATIVE_BAND`` of the value (at least +-10 x the uncertainty), so a
  change either way is noticed;
- a smaller one (numerical noise), or one at most ``FLOOR`` (round-off: a straight run's
  heading error of 5e-15 rad is not a model-form difference however small its own uncertainty
  is, and a band around it would fail on another machine's rounding), gets an upper bound
  only, max(2 x value, 10 x uncertainty, ``FLOOR``): what is noise now must stay noise.

These are regression checks: they say "unchanged", not "right"; the physics checks are the
error budgets' (``ddxval.compare.pipeline.checks``).
"""

from __future__ import annotations

import math
from pathlib import Path

from ddxval.compare.inputs.scenario_file import scenario_content
from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.pipeline.results import MODEL_FORM_RATIO, SuiteResult
from ddxval.files import write_bytes_atomically

RELATIVE_BAND = 0.10
FLOOR = 1e-9


def _bound(value: float, noise: float) -> tuple[float | None, float, str]:
    """(min or None, max, rule) for a measured value and its numerical uncertainty."""
    if math.isfinite(noise) and value > max(MODEL_FORM_RATIO * noise, FLOOR):
        half = max(RELATIVE_BAND * value, 10.0 * noise)
        return max(value - half, 0.0), value + half, f"model form, band +-{RELATIVE_BAND:.0%}"
    known = noise if math.isfinite(noise) else 0.0
    return None, max(2.0 * value, 10.0 * known, FLOOR), "noise level, upper bound only"


def measured_tolerances(result: SuiteResult, simulator: str = "mujoco") -> str:
    """The tolerance file (TOML text) measured from ``result`` for ``simulator``'s comparison."""
    commit = result.info.get("git commit", "unknown commit")
    versions = ", ".join(f"{k} {result.info[k]}" for k in ("mujoco", "numpy", "scipy")
                         if k in result.info)  # fmt: skip
    lines = [
        "# Regression bands for the built-in suite, measured from a results bundle by",
        "#     ddxval run --tolerances none && ddxval tolerances --measure out/bundle "
        "--out compare/pipeline/tolerances.toml",
        f"# (compare/pipeline/measure.py says how each band is drawn). Measured at {commit}, "
        f"{result.info.get('date', '')}; {versions}.",
        "# These catch change; the physics checks (error budgets) say what is right.",
        "",
        f'simulator = "{simulator}"',
        "",
    ]
    for item in result.scenarios:
        comparison = item.comparisons.get(simulator)
        if comparison is None:
            continue
        lines.append(f"# --- {item.scenario.name}: {item.scenario.description}")
        lines += [f"[{item.scenario.name}]", f'content = "{scenario_content(item.scenario)}"', ""]
        for key in METRICS:
            if key in comparison.not_applicable:
                continue
            value = float(comparison.metrics[key])
            own = (item.uncertainty(item.reference, key), item.uncertainty(simulator, key))
            noise = max((u for u in own if math.isfinite(u)), default=math.nan)
            low, high, rule = _bound(value, noise)
            lines.append(f"[{item.scenario.name}.{key}]")
            if low is not None:
                lines.append(f"min = {low:.6g}")
            lines.append(f"max = {high:.6g}")
            lines.append(f'why = "measured {value:.6g}, numerical uncertainty {noise:.3g}: {rule}"')
            lines.append("")
    return "\n".join(lines)


def write_measured_tolerances(result: SuiteResult, path: Path, simulator: str = "mujoco") -> Path:
    """Write ``measured_tolerances`` to ``path`` atomically."""
    return write_bytes_atomically(path, measured_tolerances(result, simulator).encode())
