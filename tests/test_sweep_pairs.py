"""Sweeps with three or more simulators: the metrics between every two compared simulators in
each row (``pair.<first>.<second>.<metric>``), and an agreement map per pair in the report and
the recording, locally and on a Dask cluster."""

from __future__ import annotations

import math
import os
from collections.abc import Iterator
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest
from rerun.chunk import RrdReader

from ddxval.compare import simulators
from ddxval.compare.simulators import load, registered, unregister
from ddxval.compare.sweeps.agreement import compared_pairs, design_rows, versus
from ddxval.compare.sweeps.recording import write_sweep_recording
from ddxval.compare.sweeps.report import write_sweep_report
from ddxval.compare.sweeps.run import run_sweep
from ddxval.compare.sweeps.spec import load_sweep
from ddxval.compare.sweeps.store import SweepStore
from ddxval.simulator import Simulator

SWEEP = """
[sweep]
name = "pairs"
chunk_size = {chunk}
metrics = ["position_error_final_m", "final_heading_error_rad"]

[base]
name = "base"
duration_s = 1.0
left_voltage = {{ type = "constant", voltage_V = 10.0 }}
right_voltage = {{ type = "constant", voltage_V = 15.0 }}
reference = {{ contact_law = "coulomb", method = "BDF" }}

[grid]
U1_V = {{ values = [4.0, 12.0] }}
U2_V = {{ values = [12.0, 15.0] }}

[[map]]
x = "U1_V"
y = "U2_V"
"""
FINAL = "position_error_final_m"


def _spec(tmp_path: Path, chunk: int = 2) -> Path:
    path = tmp_path / "pairs.toml"
    path.write_text(SWEEP.format(chunk=chunk))
    return path


def test_a_sweep_stores_the_shift_between_two_shifted_copies(
    shifted_simulators: list[Simulator], tmp_path: Path
) -> None:
    # east is the reference moved 0.8 m east, north_east 14 mm further north: 14 mm apart at
    # every point, whatever the voltages (east_again, east's copy, is left out: fewer maps)
    unregister("east_again")
    spec = load_sweep(_spec(tmp_path))
    store = SweepStore(tmp_path / "out")
    assert run_sweep(spec, store, local=True, progress=False).complete
    rows = design_rows(spec, store)
    assert compared_pairs(spec, rows) == [
        "pair.mujoco.east", "pair.mujoco.north_east", "pair.east.north_east"]  # fmt: skip
    np.testing.assert_allclose(rows[f"pair.east.north_east.{FINAL}"], 0.014, atol=1e-12)
    np.testing.assert_allclose(rows["pair.east.north_east.final_heading_error_rad"], 0.0)
    # a pair has the computed metrics only: no share off the floor, no budget
    assert "pair.east.north_east.off_contact_share" not in rows
    report = write_sweep_report(spec, store, tmp_path / "report").read_text()
    assert "### east vs north_east: U2_V over U1_V" in report
    assert (tmp_path / "report/figures/map_U1_V__U2_V__pair_east_north_east.png").is_file()
    assert "| pair.east.north_east | position_error_final_m | m | 4 | 0.014 |" in report
    assert (tmp_path / "report/figures/distribution__pair_east_north_east.png").is_file()
    # a constant metric correlates with nothing: no rank correlation (n/a) for the pair
    assert "| pair.east.north_east | U1_V | n/a | n/a |" in report


def _example_installed() -> bool:
    return any(p.name == "unicycle" for p in metadata.entry_points(group=simulators.GROUP))


@pytest.fixture
def unicycle() -> Iterator[Simulator]:
    """The example plugin, loaded by its entry point's name (sent so to Dask workers)."""
    if not _example_installed():
        why = "examples/unicycle is not installed (pip install -e examples/unicycle)"
        if os.environ.get("CI"):
            pytest.fail(f"{why}: CI (.ci/run) installs it")
        pytest.skip(why)
    simulator = load("unicycle")
    try:
        yield simulator
    finally:
        unregister("unicycle")


def test_mujoco_against_the_unicycle_locally_and_on_dask(
    unicycle: Simulator, tmp_path: Path
) -> None:
    spec = load_sweep(_spec(tmp_path, chunk=1))
    local, dask = SweepStore(tmp_path / "local"), SweepStore(tmp_path / "dask")
    assert run_sweep(spec, local, local=True, progress=False).complete
    assert run_sweep(spec, dask, workers=2, progress=False).complete
    rows = design_rows(spec, local)
    assert compared_pairs(spec, rows) == ["pair.mujoco.unicycle"]
    # the pair's final distance is the distance between the two simulators' final positions,
    # each simulated here on its own, and obeys the triangle inequality with their distances
    # from the reference
    for index, point in enumerate(spec.points()):
        ends = [registered()[name].simulate(point.scenario).final_position_m  # type: ignore[arg-type]
                for name in ("mujoco", "unicycle")]  # fmt: skip
        expected = float(np.hypot(*(ends[0] - ends[1])))
        between = rows[f"pair.mujoco.unicycle.{FINAL}"][index]
        assert between == pytest.approx(expected, rel=1e-9, abs=1e-12)
        first, second = rows[f"mujoco.{FINAL}"][index], rows[f"unicycle.{FINAL}"][index]
        assert abs(first - second) - 1e-12 <= between <= first + second + 1e-12
        assert between > 0.0 and math.isfinite(between)
    on_dask = design_rows(spec, dask)
    np.testing.assert_array_equal(on_dask[f"pair.mujoco.unicycle.{FINAL}"],
                                  rows[f"pair.mujoco.unicycle.{FINAL}"])  # fmt: skip
    assert versus("pair.mujoco.unicycle") == "mujoco vs unicycle"
    reader = RrdReader(write_sweep_recording(spec, local, tmp_path / "sweep.rrd"))
    paths = {chunk.entity_path for chunk in reader.stream(store=reader.recordings()[0]).to_chunks()}
    base = "/sweep/maps/U1_V__U2_V"
    for key in ("mujoco", "unicycle", "mujoco-unicycle"):
        assert f"{base}/{key}/{FINAL}/cells" in paths, key
    assert f"{base}/mujoco-unicycle/off_contact_share/cells" not in paths
