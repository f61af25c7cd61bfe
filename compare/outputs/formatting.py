"""How lengths are written in reports, figures and findings: one rule, so that the same number
reads the same everywhere."""

from __future__ import annotations

import math

UNITS = ((1.0, "m"), (1e-3, "mm"), (1e-6, "µm"), (1e-9, "nm"), (1e-12, "pm"))
"""The units lengths are written in, largest first."""


def format_length(meters: float, digits: int = 4) -> str:
    """``meters`` in m, mm, µm, nm or pm, whichever keeps it between 1 and 1000 (m above, pm
    below; 0 in m), with ``digits`` significant digits; "n/a" for NaN."""
    if math.isnan(meters):
        return "n/a"
    size = abs(meters)
    scale, unit = next(((s, u) for s, u in UNITS if size >= s), UNITS[-1] if size else UNITS[0])
    return f"{meters / scale:.{digits}g} {unit}"
