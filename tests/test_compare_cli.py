"""The command line: stages on a results bundle, exit codes, refusals as one-line errors."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib.image
import mujoco
import pytest

from ddxval.compare import cli
from ddxval.compare.cli import (
    EXIT_CHECK_FAILED,
    EXIT_INPUT,
    EXIT_OK,
    EXIT_SIMULATION_FAILED,
    EXIT_USAGE,
    main,
)
from ddxval.compare.inputs.scenario_file import builtin_scenarios
from ddxval.compare.outputs.viewer import vulkan_drivers
from ddxval.compare.pipeline.bundle import read_bundle
from ddxval.mjcf.build import build_model
from ddxval.mjcf.options import MujocoOptions
from ddxval.simulator import Simulator

ONE = ["--scenario", "coulomb_10_15"]


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`ddxval run` on one built-in scenario: bundle, recording, report (no screenshot)."""
    out = tmp_path_factory.mktemp("run")
    assert main(["run", *ONE, "--out", str(out), "--no-screenshot"]) == EXIT_OK
    return out


def test_run_writes_bundle_recording_and_report(run_dir: Path) -> None:
    document = json.loads((run_dir / "bundle" / "results.json").read_text())
    assert [s["scenario"]["name"] for s in document["scenarios"]] == ["coulomb_10_15"]
    assert document["passed"] is True
    assert {c["kind"] for c in document["checks"]} == {"physics", "regression"}
    budget = document["scenarios"][0]["budget"]
    assert budget["closed"] is True and budget["residual_m"] < 1e-6
    step_keys = {"name", "predicted_m", "modelled_m", "remaining_m", "remaining_along_m",
                 "remaining_cross_m", "heading_gap_rad"}  # fmt: skip
    assert all(step_keys <= set(step) for step in budget["steps"])
    assert (run_dir / "ddxval.rrd").stat().st_size > 10_000
    text = (run_dir / "report" / "report.md").read_text()
    assert "coulomb_10_15" in text and "## Error budgets" in text
    # the run table records versions and the commit, not this machine's paths
    assert "| `mujoco` | " + mujoco.__version__ + " |" in text
    assert str(run_dir) not in text and "/work/" not in text


def _no_simulation(monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(*_args: object, **_kwargs: object) -> None:
        raise AssertionError("a stage simulated again")

    for name in ("simulate", "simulate_batch", "convergence"):
        monkeypatch.setattr(Simulator, name, refuse)
    from ddxval.reference import simulator as reference_simulator

    monkeypatch.setattr(reference_simulator, "simulate_reference", refuse)
    monkeypatch.setattr("ddxval.compare.analysis.budget.simulate_reference", refuse)


def test_check_report_and_record_read_the_bundle_without_simulating(
    run_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _no_simulation(monkeypatch)
    bundle = str(run_dir / "bundle")
    assert main(["check", bundle]) == EXIT_OK
    assert main(["report", bundle, "--out", str(tmp_path / "report")]) == EXIT_OK
    assert "coulomb_10_15" in (tmp_path / "report" / "report.md").read_text()
    assert main(["record", bundle, "--out", str(tmp_path / "again.rrd")]) == EXIT_OK
    assert (tmp_path / "again.rrd").stat().st_size > 10_000


def test_check_fails_on_a_band_the_bundle_breaks(run_dir: Path, tmp_path: Path) -> None:
    tight = tmp_path / "tight.toml"
    tight.write_text('[coulomb_10_15.position_error_final_m]\nmax = 1e-9\nwhy = "on purpose"\n')
    bundle = tmp_path / "bundle"
    import shutil

    shutil.copytree(run_dir / "bundle", bundle)
    assert main(["check", str(bundle), "--tolerances", str(tight)]) == EXIT_CHECK_FAILED
    stored = json.loads((bundle / "results.json").read_text())
    assert stored["passed"] is False
    assert any(not c["passed"] and c["kind"] == "regression" for c in stored["checks"])


def test_tolerances_measured_from_a_bundle_hold_on_it(run_dir: Path, tmp_path: Path) -> None:
    bands = tmp_path / "bands.toml"
    assert main(["tolerances", "--measure", str(run_dir / "bundle"), "--out", str(bands)]) == 0
    text = bands.read_text()
    assert 'simulator = "mujoco"' in text and "[coulomb_10_15.position_error_final_m]" in text
    copy = tmp_path / "bundle"
    import shutil

    shutil.copytree(run_dir / "bundle", copy)
    assert main(["check", str(copy), "--tolerances", str(bands)]) == EXIT_OK


def test_a_simulation_failure_is_recorded_and_the_rest_runs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    # 9e9 V sends MuJoCo's wheels beyond mjMAXVAL within about 2 s; the calm scenario is fine.
    monkeypatch.chdir(tmp_path)
    scenarios = tmp_path / "s.toml"
    scenarios.write_text("""
[[scenario]]
name = "calm"
duration_s = 2.0
left_voltage = { type = "constant", voltage_V = 1.0 }
right_voltage = { type = "constant", voltage_V = 1.0 }

[[scenario]]
name = "runaway"
duration_s = 4.0
left_voltage = { type = "constant", voltage_V = 9e9 }
right_voltage = { type = "constant", voltage_V = 9e9 }
""")
    out = tmp_path / "out"
    code = main(["run", "--file", str(scenarios), "--out", str(out), "--tolerances", "none",
                 "--no-screenshot"])  # fmt: skip
    assert code == EXIT_SIMULATION_FAILED
    result = read_bundle(out / "bundle")
    calm, runaway = result.scenarios
    assert calm.runs["mujoco"].ok and not calm.failures
    (failure,) = runaway.failures
    assert failure.simulator == "mujoco" and 0.5 < failure.time_s < 4.0
    assert "mjWARN" in failure.message
    text = (out / "report" / "report.md").read_text()
    assert "mujoco failed on runaway at t = " in text
    # MuJoCo's own warning text is neither printed (file descriptors 1 and 2, where its C code
    # writes) nor logged to MUJOCO_LOG.TXT in the working directory: the failure says it
    printed = capfd.readouterr()
    assert "Nan, Inf or huge value" not in printed.out + printed.err
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_a_screenshot_that_fails_costs_the_run_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    def broken(*args: object, **kwargs: object) -> None:
        raise RuntimeError("the viewer broke")

    monkeypatch.setattr("ddxval.compare.outputs.viewer.screenshot", broken)
    out = tmp_path / "out"
    # without the budgets coulomb_10_15's "budget closes" check fails, and says why
    run = ["run", *ONE, "--no-budget", "--screenshot", "--out", str(out)]
    assert main(run) == EXIT_CHECK_FAILED
    err = capsys.readouterr().err
    assert "note: no viewer screenshot (RuntimeError: the viewer broke)" in err
    assert "no budget: the run skipped the error budgets (ddxval run --no-budget)" in err
    assert read_bundle(out / "bundle").scenarios[0].scenario.name == "coulomb_10_15"
    assert "Rerun viewer screenshot" not in (out / "report" / "report.md").read_text()


def test_input_errors_are_one_line_with_their_own_exit_code(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    garbage = tmp_path / "garbage.toml"
    garbage.write_bytes(bytes(range(256)))
    existing_file = tmp_path / "a_file"
    existing_file.write_text("not a directory")
    cases = [
        (["run", "--file", str(garbage)], str(garbage)),
        (["run", *ONE, "--out", str(existing_file)], str(existing_file)),
        (["run", "--scenario", "nope"], "nope"),
        (["run", *ONE, "--tolerances", str(tmp_path / "missing.toml")], "missing.toml"),
        (["check", str(tmp_path / "no_bundle")], "no_bundle"),
        (["report", str(tmp_path / "no_bundle")], "no_bundle"),
        (["record", str(tmp_path / "no_bundle")], "no_bundle"),
        (["view", str(tmp_path / "none.rrd")], "none.rrd"),
        (["export-mjcf", "nope"], "nope"),
        (["export-mjcf", "paper_10_15", "--out", str(tmp_path)], str(tmp_path)),
    ]
    for argv, named in cases:
        assert main(argv) == EXIT_INPUT, argv
        err = capsys.readouterr().err.strip()
        assert err.startswith("ddxval: error:") and named in err, argv
        assert "\n" not in err and "Traceback" not in err, argv


def test_usage_errors_are_argparses(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--no-such-flag"])
    assert exit_info.value.code == EXIT_USAGE
    capsys.readouterr()


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exit_info:
        main(["--version"])
    assert exit_info.value.code == 0
    assert capsys.readouterr().out.strip() == f"ddxval {cli._version()}"


def test_exit_codes_are_documented_in_the_readme() -> None:
    readme = (Path(__file__).parent.parent / "README.md").read_text()
    for code in cli.EXIT_CODES:
        assert f"| {code} |" in readme


def test_export_mjcf_writes_the_model_the_twin_runs(tmp_path: Path) -> None:
    out = tmp_path / "free.xml"
    assert main(["export-mjcf", "free_one_caster_10_15", "--out", str(out)]) == EXIT_OK
    exported = mujoco.MjModel.from_xml_path(str(out))
    twin = build_model(builtin_scenarios()[0].parameters, MujocoOptions(variant="free", casters=1))
    assert exported.nbody == twin.nbody and exported.ngeom == twin.ngeom
    assert exported.opt.timestep == twin.opt.timestep
    for field in ("body_mass", "body_inertia", "geom_solref", "geom_friction", "dof_armature",
                  "actuator_gainprm", "actuator_dynprm"):  # fmt: skip
        assert (getattr(exported, field) == getattr(twin, field)).all(), field


def test_cli_lists_the_builtin_suite(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == EXIT_OK
    out = capsys.readouterr().out
    assert all(s.name in out for s in builtin_scenarios())


def test_cli_prints_the_derived_equations(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["equations", "--contact-law", "paper"]) == EXIT_OK
    # L di/dt = U - R i - k w, in the co-energy states (the flows) of the left motor part
    assert "df_left.L/dt = (left.U - R*f_left.L - f_left.J*k)/L" in capsys.readouterr().out
    assert main(["equations", "--contact-law", "soft"]) == EXIT_OK
    out = capsys.readouterr().out
    assert "df_chassis.m_u/dt" in out
    # the eliminated contact inertias' repeated sums are named once (bgmodel.shared): each
    # line readable, where written out the longest was 3 kB
    assert "where (sub-expressions the equations share):" in out
    assert max(len(line) for line in out.splitlines()) < 300


def test_cli_writes_the_papers_figures_from_the_reference(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["figures", "--out", str(tmp_path)]) == EXIT_OK
    written = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in written) == [
        "fig2_bond_graph.png",
        "fig2_bond_graph_cone.png",
        "fig2_bond_graph_normal.png",
        "fig2_bond_graph_soft.png",
        "fig4_equal_voltages.png",
        "fig5_different_voltages.png",
        "fig6_friction.png",
    ]
    assert all(Path(p).stat().st_size > 10_000 for p in written)


def test_view_screenshot_renders_the_recording(run_dir: Path, tmp_path: Path) -> None:
    if not vulkan_drivers() and not os.environ.get("CI"):
        pytest.skip("no Vulkan driver here for the headless viewer")
    png = tmp_path / "view.png"
    assert main(["view", str(run_dir / "ddxval.rrd"), "--screenshot", str(png), "--time", "5"]) == 0
    image = matplotlib.image.imread(png)[:, :, :3]
    assert image.shape == (700, 1200, 3) and image.std() > 0.05  # a real picture, not blank
