"""How lengths are written in reports, figures and findings: one rule, so that the same number
reads the same everywhere."""

from __future__ import annotations

import math


def format_length(meters: float, digits: int = 4) -> str:
    """``meters`` in m, mm or µm, whichever keeps it between 1 and 1000 (µm below), with
    ``digits`` significant digits; "n/a" for NaN."""
    if math.isnan(meters):
        return "n/a"
    size = abs(meters)
    if size >= 1.0:
        return f"{meters:.{digits}g} m"
    if size >= 1e-3:
        return f"{meters * 1e3:.{digits}g} mm"
    return f"{meters * 1e6:.{digits}g} µm"
