"""The engine stands alone: it imports nothing of ddxval and reports failures in its own terms."""

from __future__ import annotations

import subprocess
import sys

import pytest

from bgmodel import BondGraph, SimulationFailedError, derive_equations, simulate
from bgmodel.expr import symbol


def test_engine_modules_import_without_ddxval() -> None:
    code = (
        "import sys\n"
        "import bgmodel, bgmodel.simulate, bgmodel.drawing, bgmodel.causality\n"
        "loaded = sorted(m for m in sys.modules if m.split('.')[0] == 'ddxval')\n"
        "assert not loaded, loaded\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_solver_failure_raises_the_engines_error_with_the_time_reached() -> None:
    # dx/dt = x^2, x(0) = 1 has the solution x = 1 / (1 - t): it blows up at t = 1, so the
    # solver must stop just short of t = 1 and the error must say so.
    g = BondGraph("blow-up")
    x = symbol("x", "state")
    g.integrate("x", x * x, initial=1.0)
    result = simulate(derive_equations(g), (0.0, 2.0), rtol=1e-8, atol=1e-10)
    assert not result.success
    with pytest.raises(SimulationFailedError) as info:
        result.raise_for_status()
    assert info.value.time_s == pytest.approx(1.0, abs=1e-3)
    assert info.value.reason == result.message
    assert f"t = {info.value.time_s:.6g} s" in str(info.value)
