"""Simulators from outside: the example plugin of ``examples/unicycle`` (installed, found by its
entry point), a module loaded with ``--simulator module:attribute``, and plugins that break.
Every stage carries a plugin: scenario files, runs, metrics, bundle, checks, report, recording,
sweeps on a Dask cluster whose workers are other processes."""

from __future__ import annotations

import dataclasses
import json
import math
import os
import subprocess
import sys
import textwrap
from collections.abc import Iterator, Sequence
from importlib import metadata
from pathlib import Path

import pytest
from rerun.chunk import RrdReader

from ddxval.compare import simulators
from ddxval.compare.inputs.scenario_file import load_scenario_file
from ddxval.compare.outputs.report import write_report
from ddxval.compare.outputs.rerun_log import write_recording
from ddxval.compare.outputs.styles import style
from ddxval.compare.pipeline.bundle import read_bundle, write_bundle
from ddxval.compare.pipeline.checks import check, coverage_line
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.pipeline.tolerances import load_tolerances
from ddxval.compare.simulators import load, register, registered, unregister
from ddxval.compare.sweeps.spec import load_sweep
from ddxval.compare.sweeps.store import SweepStore
from ddxval.errors import ParameterError, SimulationError
from ddxval.scenario import Scenario, paper_scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory

EXAMPLE = Path(__file__).resolve().parent.parent / "examples" / "unicycle"

FILE = """
[[scenario]]
name = "turn"
duration_s = 12.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
reference = { contact_law = "coulomb" }
unicycle = { time_constant_s = 1.5 }

[[scenario]]
name = "straight"
duration_s = 6.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 10.0 }
"""

TOY = '''
"""A plugin that is a loose module, not an installed package: the reference's own kinematics
with a 1% larger wheel (so that it differs)."""
import dataclasses

from ddxval.reference.simulator import SIMULATOR as REFERENCE
from ddxval.simulator import Convergence, Simulator


@dataclasses.dataclass(frozen=True)
class ToyOptions:
    scale: float = 1.01


class Toy(Simulator):
    name = "toy"
    label = "toy wheel"
    options_type = ToyOptions

    def simulate(self, scenario):
        bigger = scenario.parameters.replace(wheel_radius_m=0.05 * self.options(scenario).scale)
        trajectory = REFERENCE.simulate(dataclasses.replace(scenario, parameters=bigger))
        return dataclasses.replace(trajectory, simulator=self.name)

    def convergence(self, scenarios, trajectories):
        return [Convergence("none", t, 0.0) for t in trajectories]


SIMULATOR = Toy()
'''


def _example_installed() -> bool:
    return any(p.name == "unicycle" for p in metadata.entry_points(group=simulators.GROUP))


@pytest.fixture
def unicycle() -> Iterator[Simulator]:
    """The installed example plugin, loaded by its entry point's name (as ``--simulator
    unicycle`` does; the tests' processes do not autoload plugins, conftest.py)."""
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


def _cli(args: Sequence[str], cwd: Path, autoload: bool = False) -> subprocess.CompletedProcess:
    env = dict(os.environ)
    if autoload:
        env.pop(simulators.NO_AUTOLOAD_VARIABLE, None)
    return subprocess.run([sys.executable, "-m", "ddxval.compare", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)  # fmt: skip


def test_the_built_in_simulators_are_entry_points_like_any_plugin() -> None:
    points = {p.name: p for p in metadata.entry_points(group=simulators.GROUP)}
    assert points["reference"].value == "ddxval.reference.simulator:SIMULATOR"
    assert points["mujoco"].value == "ddxval.mjcf.simulator:SIMULATOR"
    assert points["reference"].dist.name == points["mujoco"].dist.name == "ddxval"
    assert list(registered())[:2] == ["reference", "mujoco"]


def test_the_example_declares_its_entry_point(unicycle: Simulator) -> None:
    (point,) = [p for p in metadata.entry_points(group=simulators.GROUP) if p.name == "unicycle"]
    assert point.value == "ddxval_unicycle:SIMULATOR"
    assert list(registered()) == ["reference", "mujoco", "unicycle"]
    record = simulators.provenance("unicycle")
    assert record["distribution"] == "ddxval-unicycle"
    assert record["version"] == metadata.version("ddxval-unicycle")
    assert len(record["source"]) == 16 and json.loads(record["defaults"]) == {
        "time_constant_s": 1.7}  # fmt: skip
    assert load("unicycle") is unicycle  # loading again changes nothing


def test_a_plugin_goes_through_every_stage(unicycle: Simulator, tmp_path: Path) -> None:
    path = tmp_path / "scenarios.toml"
    path.write_text(FILE)
    turn, straight = load_scenario_file(path)
    assert turn.options["unicycle"] == unicycle.options_type(time_constant_s=1.5)
    assert "unicycle" not in straight.options  # its defaults then
    result = run_suite([turn, straight], budgets=False)
    assert result.simulators == ["reference", "mujoco", "unicycle"]
    item = result.by_name()["turn"]
    assert set(item.comparisons) == {"mujoco", "unicycle"}
    # Steady state of the kinematic unicycle: w = U k / (R B + k^2) = 16.667 and 25 rad/s,
    # yaw rate r (w2 - w1) / (2 l) = 0.05 * 8.333 / 0.3 = 1.3889 rad/s: the reference's too.
    run = item.runs["unicycle"].trajectory
    assert run.theta_dot[-1] == pytest.approx(1.38889, rel=1e-3)
    assert item.runs["unicycle"].uncertainty  # its own convergence method was used
    assert item.comparisons["unicycle"].metrics["position_error_final_m"] > 0
    assert result.info["simulator unicycle"].startswith(
        f"ddxval-unicycle {metadata.version('ddxval-unicycle')}; entry point unicycle")

    bundle = write_bundle(result, tmp_path / "bundle")
    again = read_bundle(bundle)
    assert again.simulators == result.simulators
    assert again.info["simulator unicycle"] == result.info["simulator unicycle"]
    assert again.by_name()["turn"].runs["unicycle"].trajectory.x[-1] == run.x[-1]

    bands = tmp_path / "unicycle.toml"
    bands.write_text('simulator = "unicycle"\n[turn.position_error_final_m]\nmax = 1e-9\n'
                     'why = "an impossible band, on purpose"\n')  # fmt: skip
    checked = check(again, [load_tolerances(bands)])
    failed = [c for c in checked if not c.passed]
    assert [(c.scenario, c.simulator, c.name) for c in failed] == [
        ("turn", "unicycle", "position_error_final_m")]  # fmt: skip
    again = again.__class__(again.scenarios, again.simulators, again.reference, again.info,
                            checked)  # fmt: skip
    assert coverage_line(again) == "mujoco: 0 checks; unicycle: 1 regression"

    report = write_report(again, tmp_path / "report").read_text()
    assert "**kinematic unicycle** (`unicycle`)" in report
    assert "| metric | unit | unicycle vs reference |" in report
    assert "Checked: mujoco: 0 checks; unicycle: 1 regression." in report
    recording = write_recording(again, tmp_path / "three.rrd")
    reader = RrdReader(recording)
    paths = {chunk.entity_path for chunk in reader.stream(store=reader.recordings()[0]).to_chunks()}
    assert "/turn/scene/unicycle/robot" in paths
    assert "/turn/series/position_error/unicycle" in paths


def test_ddxval_run_and_a_dask_sweep_load_plugins_in_every_process(
    unicycle: Simulator, tmp_path: Path
) -> None:
    # The installed example by its entry point's name, and a loose module of the current
    # directory by module:attribute; the sweep's LocalCluster workers are other processes,
    # which must load both (through DDXVAL_SIMULATORS and the sweep's worker plugin).
    (tmp_path / "toy_plugin.py").write_text(TOY)
    (tmp_path / "scenarios.toml").write_text(FILE)
    loading = ["--simulator", "unicycle", "--simulator", "toy_plugin:SIMULATOR"]
    run = _cli(["run", "--file", "scenarios.toml", "--scenario", "turn", "--tolerances", "none",
                "--no-screenshot", "--no-budget", "--out", "out", *loading], tmp_path)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "(mujoco: 0 checks; unicycle: 0 checks; toy: 0 checks)" in run.stderr
    results = json.loads((tmp_path / "out" / "bundle" / "results.json").read_text())
    assert results["simulators"] == ["reference", "mujoco", "unicycle", "toy"]
    assert "toy_plugin:SIMULATOR; source sha256" in results["info"]["simulator toy"]
    report = (tmp_path / "out" / "report" / "report.md").read_text()
    assert "Checked: mujoco: 0 checks; unicycle: 0 checks; toy: 0 checks." in report
    assert (tmp_path / "out" / "ddxval.rrd").stat().st_size > 0

    (tmp_path / "sweep.toml").write_text(textwrap.dedent("""
        [sweep]
        name = "plugins"
        chunk_size = 1
        metrics = ["position_error_final_m"]
        [base]
        name = "base"
        duration_s = 1.0
        left_voltage = { type = "constant", voltage_V = 10.0 }
        right_voltage = { type = "constant", voltage_V = 12.0 }
        [grid]
        "unicycle.time_constant_s" = { values = [1.0, 2.0] }
    """))
    sweep = _cli(["sweep", "sweep.toml", "--workers", "2", "--out", "sweep", "--no-report",
                  "--no-recording", *loading], tmp_path)  # fmt: skip
    assert sweep.returncode == 0, sweep.stderr
    sys.path.insert(0, str(tmp_path))
    try:
        load("toy_plugin:SIMULATOR")
        spec = load_sweep(tmp_path / "sweep.toml")  # the same hashes as the sweep's own
        rows = SweepStore(tmp_path / "sweep").read().to_pylist()
        assert sorted(r["hash"] for r in rows) == sorted(p.hash for p in spec.points())
    finally:
        unregister("toy")
        sys.path.remove(str(tmp_path))
    assert not any(r["failed"] for r in rows)
    # The unicycle's lag changes its divergence; the toy does not read it.
    unicycle_errors = {r["unicycle.position_error_final_m"] for r in rows}
    toy_errors = {r["toy.position_error_final_m"] for r in rows}
    assert len(unicycle_errors) == 2 and len(toy_errors) == 1


def test_installed_plugins_load_by_themselves(unicycle: Simulator, tmp_path: Path) -> None:
    listing = subprocess.run(
        [sys.executable, "-c", "from ddxval.compare.simulators import registered; "
         "print(list(registered()))"], cwd=tmp_path, capture_output=True, text=True,
        env={k: v for k, v in os.environ.items() if k != simulators.NO_AUTOLOAD_VARIABLE},
    )  # fmt: skip
    assert listing.stdout.strip() == "['reference', 'mujoco', 'unicycle']", listing.stderr


def test_a_file_naming_an_unloaded_simulator_says_how_to_load_it(tmp_path: Path) -> None:
    path = tmp_path / "scenarios.toml"
    path.write_text(FILE)
    with pytest.raises(ParameterError) as info:
        load_scenario_file(path)
    message = str(info.value)
    assert "\n" not in message and "'unicycle' is not" in message
    assert "--simulator module:attribute" in message and "ddxval.simulators" in message
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\nname = "s"\n[base]\nname = "b"\nduration_s = 1.0\n'
                     'left_voltage = { type = "constant", voltage_V = 1.0 }\n'
                     'right_voltage = { type = "constant", voltage_V = 1.0 }\n'
                     '[grid]\n"unicycle.time_constant_s" = { values = [1.0, 2.0] }\n')  # fmt: skip
    with pytest.raises(ParameterError, match="--simulator module:attribute"):
        load_sweep(sweep)
    result = _cli(["run", "--file", str(path), "--tolerances", "none"], tmp_path)
    assert result.returncode == 3
    assert result.stderr.count("\n") == 1 and "--simulator" in result.stderr


def test_bad_specs_are_refused_in_one_line(tmp_path: Path) -> None:
    for spec, says in [("no_such_module_xyz:SIM", "importable"), ("json:nothing", "attribute"),
                       ("json:dumps", "Simulator instance"), ("nope", "entry point")]:  # fmt: skip
        with pytest.raises(ParameterError, match=says):
            load(spec)
    result = _cli(["check", "--simulator", "json:dumps"], tmp_path)
    assert result.returncode == 3 and "Simulator instance" in result.stderr


@dataclasses.dataclass(frozen=True)
class NoOptions:
    """Options of a simulator that has none."""


class _Broken(Simulator):
    """A plugin that breaks in the method its name says (``works``: the reference itself)."""

    options_type = NoOptions

    def __init__(self, name: str) -> None:
        self.name = name  # type: ignore[misc]
        self.label = name  # type: ignore[misc]

    def simulate(self, scenario: Scenario) -> Trajectory:
        if self.name == "raises_in_simulate":
            raise ZeroDivisionError("a bug in simulate")
        trajectory = registered()["reference"].simulate(scenario)
        return dataclasses.replace(trajectory, simulator=self.name)

    def simulate_batch(self, scenarios: Sequence[Scenario]) -> list[Trajectory | Failure]:
        if self.name == "raises_in_batch":
            raise KeyError("a bug in simulate_batch")
        return super().simulate_batch(scenarios)

    def convergence(
        self, scenarios: Sequence[Scenario], trajectories: Sequence[Trajectory]
    ) -> list[Convergence | Failure]:
        if self.name == "raises_in_convergence":
            raise ValueError("a bug in convergence")
        if self.name == "returns_failure":
            return [Failure(self.name, s.name, math.nan, "no error estimate for this model")
                    for s in scenarios]  # fmt: skip
        return [Convergence("itself", t, 0.0) for t in trajectories]


def test_a_plugin_that_raises_or_fails_is_recorded_not_fatal(tmp_path: Path) -> None:
    names = ["raises_in_simulate", "raises_in_batch", "raises_in_convergence", "returns_failure",
             "works"]  # fmt: skip
    broken = [_Broken(name) for name in names]
    scenario = paper_scenario("p", 10.0, 15.0, duration_s=2.0)
    result = run_suite([scenario], simulators=[registered()["reference"], *broken], budgets=False)
    item = result.scenarios[0]
    messages = {f.simulator: f.message for f in item.failures}
    assert messages == {
        "raises_in_simulate": "simulate_batch raised ZeroDivisionError: a bug in simulate",
        "raises_in_batch": "simulate_batch raised KeyError: 'a bug in simulate_batch'",
        "raises_in_convergence": "convergence raised ValueError: a bug in convergence",
        "returns_failure": "convergence: no error estimate for this model",
    }
    assert item.runs["raises_in_convergence"].trajectory is not None  # the run itself stands
    assert item.comparisons["works"].metrics["position_error_final_m"] == 0.0
    runs = [c for c in check(result) if c.kind == "run"]
    assert sorted(c.simulator for c in runs if not c.passed) == sorted(messages)


def test_every_simulator_has_its_own_line_style() -> None:
    extra = [_Broken(f"extra_{i}") for i in range(8)]
    for simulator in extra:
        register(simulator)
    try:
        styles = [style(name) for name in registered()]
        assert len({(s.rgb, str(s.linestyle)) for s in styles}) == len(styles)
        assert len({str(s.linestyle) for s in styles}) >= 6  # not only the colour differs
    finally:
        for simulator in extra:
            unregister(simulator.name)


def test_a_simulation_error_is_still_a_failure_of_its_scenario_only() -> None:
    class OneBad(_Broken):
        def simulate(self, scenario: Scenario) -> Trajectory:
            if scenario.name == "bad":
                raise SimulationError(self.name, 0.5, "unstable")
            return super().simulate(scenario)

    good = paper_scenario("good", 10.0, 10.0, duration_s=1.0)
    bad = paper_scenario("bad", 5.0, 5.0, duration_s=1.0)
    result = run_suite([good, bad], simulators=[registered()["reference"], OneBad("works")],
                       budgets=False, uncertainty=False)  # fmt: skip
    assert [len(i.failures) for i in result.scenarios] == [0, 1]
    assert str(result.scenarios[1].failures[0]) == "works failed on bad at t = 0.5 s: unstable"


def test_a_sweep_point_hash_follows_a_plugins_source_and_defaults(tmp_path: Path) -> None:
    # The same simulator name from two modules whose code differs in one default: the points
    # must not share results (nor with a sweep without the plugin).
    sweep = tmp_path / "sweep.toml"
    sweep.write_text('[sweep]\nname = "s"\n[base]\nname = "b"\nduration_s = 1.0\n'
                     'left_voltage = { type = "constant", voltage_V = 1.0 }\n'
                     'right_voltage = { type = "constant", voltage_V = 1.0 }\n'
                     '[grid]\nU1_V = { values = [1.0, 2.0] }\n')  # fmt: skip
    hashes = [load_sweep(sweep).point(0).hash]
    sys.path.insert(0, str(tmp_path))
    try:
        for module, scale in (("toy_a", "1.01"), ("toy_b", "1.02")):
            (tmp_path / f"{module}.py").write_text(TOY.replace("1.01", scale))
            load(f"{module}:SIMULATOR")
            assert json.loads(simulators.provenance("toy")["defaults"]) == {"scale": float(scale)}
            hashes.append(load_sweep(sweep).point(0).hash)
            unregister("toy")
    finally:
        sys.path.remove(str(tmp_path))
    assert len(set(hashes)) == 3
