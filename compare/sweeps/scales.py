"""How a sweep's metrics are shown, in its report and in its recording alike: one colour map
and scale, one label per metric."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import LogNorm, Normalize

from ddxval.compare.pipeline.metrics import METRICS
from ddxval.compare.sweeps.spec import BUDGET_OPEN, BUDGET_RESIDUAL, OFF_CONTACT

COLORMAP = "viridis"
"""The colour map of every agreement map."""


CONSTANT_ULPS = 64
"""Values spread over fewer than this many floating-point steps are one value: e.g. a rigid
shift measured at every point, equal up to rounding. A histogram cannot make bins finer than
the numbers resolve, and their ranks would correlate with an axis by chance."""


def constant(values: np.ndarray) -> bool:
    """Whether the finite, non-empty ``values`` differ by rounding only (``CONSTANT_ULPS``)."""
    spread = float(np.max(values) - np.min(values))
    return spread < CONSTANT_ULPS * float(np.spacing(np.max(np.abs(values))))


def histogram_bins(values: np.ndarray) -> int:
    """Bins of a histogram of ``values`` (finite, not empty): about 5 points a bin, 5 to 30,
    one where they are ``constant``."""
    return 1 if constant(values) else min(30, max(5, values.size // 5))


def metric_unit(metric: str) -> str:
    """The unit of a metric column (a metric of ``METRICS``, or the budget residual)."""
    if metric == BUDGET_RESIDUAL:
        return "m"
    if metric in (BUDGET_OPEN, OFF_CONTACT):
        return "1"
    return METRICS[metric].unit


def metric_label(metric: str) -> str:
    """The metric with its unit, for axes and legends."""
    unit = metric_unit(metric)
    return f"{metric} ({unit})" if unit != "1" else metric


LOG_DECADES = 4
"""A colour scale spanning more than two decades is logarithmic, over at most this many."""


def color_norm(values: np.ndarray, metric: str) -> Normalize:
    """The colour scale of a map of ``metric``: linear, or logarithmic for values spanning
    decades (values more than ``LOG_DECADES`` below the largest share the lowest colour). The
    open/closed flag is on [0, 1] and the share of time off contact linear from 0: on a log
    scale (or one spanning only the values met) a cell that never leaves the floor would take
    the colour of one that leaves it 1.5% of the time, and an all-closed map a colour of "0.5"."""
    finite = values[np.isfinite(values)]
    if metric == BUDGET_OPEN:
        return Normalize(0.0, 1.0)
    if metric == OFF_CONTACT:
        return Normalize(0.0, max(float(finite.max()) if finite.size else 0.0, SHARE_SCALE_MIN))
    if finite.size and finite.max() > 0 and finite.max() / max(finite.min(), 1e-300) > 100:
        low = max(finite[finite > 0].min(), finite.max() * 10.0**-LOG_DECADES)
        return LogNorm(vmin=low, vmax=finite.max(), clip=True)
    if finite.size:
        return Normalize(vmin=finite.min(), vmax=max(finite.max(), finite.min() + 1e-300))
    return Normalize(0.0, 1.0)


SHARE_SCALE_MIN = 0.01
"""The smallest top of an off-contact map's scale: a map of wheels that never leave the floor
shows 0 on a scale to 1%, not a degenerate one."""
