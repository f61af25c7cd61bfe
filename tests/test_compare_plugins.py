"""A third simulator: one module (tests/kinematic_simulator.py) plus a registration, and every
stage of the suite carries it: scenario files, runs, metrics, bundle, checks, report, viewer."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from ddxval.compare.inputs.scenario_file import load_scenario_file
from ddxval.compare.outputs.report import write_report
from ddxval.compare.outputs.rerun_log import write_recording
from ddxval.compare.pipeline.bundle import read_bundle, write_bundle
from ddxval.compare.pipeline.checks import check
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.pipeline.tolerances import load_tolerances
from ddxval.compare.simulators import register, registered, unregister
from ddxval.errors import ParameterError
from tests.kinematic_simulator import SIMULATOR, KinematicOptions

FILE = """
[[scenario]]
name = "turn"
duration_s = 12.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
reference = { contact_law = "coulomb" }
kinematic = { time_constant_s = 1.5 }

[[scenario]]
name = "straight"
duration_s = 6.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 10.0 }
"""


@pytest.fixture
def kinematic() -> Iterator[None]:
    register(SIMULATOR)
    try:
        yield
    finally:
        unregister(SIMULATOR.name)


def test_registration_puts_it_after_the_built_in_ones(kinematic: None) -> None:
    assert list(registered()) == ["reference", "mujoco", "kinematic"]
    with pytest.raises(ParameterError, match="a name no registered simulator has"):
        register(SIMULATOR)


def test_a_third_simulator_goes_through_every_stage(kinematic: None, tmp_path: Path) -> None:
    path = tmp_path / "scenarios.toml"
    path.write_text(FILE)
    turn, straight = load_scenario_file(path)
    assert turn.options["kinematic"] == KinematicOptions(time_constant_s=1.5)
    assert "kinematic" not in straight.options  # its defaults then
    result = run_suite([turn, straight], budgets=False)
    assert result.simulators == ["reference", "mujoco", "kinematic"]
    item = result.by_name()["turn"]
    assert set(item.comparisons) == {"mujoco", "kinematic"}
    # Steady state of the kinematic unicycle: w = U k / (R B + k^2) = 16.667 and 25 rad/s,
    # yaw rate r (w2 - w1) / (2 l) = 0.05 * 8.333 / 0.3 = 1.3889 rad/s: the reference's too.
    kinematic_run = item.runs["kinematic"].trajectory
    assert kinematic_run.theta_dot[-1] == pytest.approx(1.38889, rel=1e-3)
    assert item.runs["kinematic"].uncertainty  # its own convergence method was used
    assert item.comparisons["kinematic"].metrics["position_error_final_m"] > 0

    bundle = write_bundle(result, tmp_path / "bundle")
    again = read_bundle(bundle)
    assert again.simulators == result.simulators
    assert again.by_name()["turn"].runs["kinematic"].trajectory.x[-1] == kinematic_run.x[-1]

    bands = tmp_path / "kinematic.toml"
    bands.write_text('simulator = "kinematic"\n[turn.position_error_final_m]\nmax = 1e-9\n'
                     'why = "an impossible band, on purpose"\n')  # fmt: skip
    failed = [c for c in check(again, [load_tolerances(bands)]) if not c.passed]
    assert [(c.scenario, c.simulator, c.name) for c in failed] == [
        ("turn", "kinematic", "position_error_final_m")]  # fmt: skip

    report = write_report(again, tmp_path / "report").read_text()
    assert "**kinematic unicycle** (`kinematic`)" in report
    assert "| metric | unit | kinematic vs reference |" in report
    recording = write_recording(again, tmp_path / "three.rrd")
    reader = RrdReader(recording)
    paths = {chunk.entity_path for chunk in reader.stream(store=reader.recordings()[0]).to_chunks()}
    assert "/turn/scene/kinematic/robot" in paths
    assert "/turn/series/position_error/kinematic" in paths


def test_the_reference_cannot_be_unregistered() -> None:
    with pytest.raises(ParameterError, match="other than the reference"):
        unregister("reference")
