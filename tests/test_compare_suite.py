"""The whole pipeline: both simulators, metrics, tolerances, the command line."""

from __future__ import annotations

import json
import os
from pathlib import Path

import matplotlib.image
import pytest

import mjcf
from bgmodel.robot import simulate_reference
from compare.cli import DEFAULT_TOLERANCES, main
from compare.scenario_file import builtin_scenario, builtin_scenarios
from compare.suite import compare_scenario, findings, run_suite
from compare.tolerances import load_tolerances
from compare.viewer import vulkan_drivers
from ddxval.scenario import Scenario
from ddxval.trajectory import Trajectory


@pytest.fixture(scope="module")
def tolerances():
    return load_tolerances(DEFAULT_TOLERANCES, {s.name for s in builtin_scenarios()})


@pytest.fixture(scope="module")
def suite_results(tolerances):
    """The built-in suite at its default settings (about 20 s on two cores)."""
    return run_suite(builtin_scenarios(), tolerances=tolerances)


def test_every_builtin_scenario_stays_within_its_tolerance_band(suite_results) -> None:
    failures = [line for r in suite_results for line in r.failures]
    assert failures == []


def test_every_scenario_and_headline_metric_has_a_bound(tolerances) -> None:
    names = [s.name for s in builtin_scenarios()]
    for name in names:
        for metric in ("position_error_final_m", "frechet_m", "wheel_speed_rms_rad_s"):
            assert tolerances.bound(name, metric) is not None, (name, metric)


def test_matched_physics_agrees_within_half_a_percent_of_path_length(suite_results) -> None:
    matched = [r for r in suite_results if r.scenario.name.startswith("coulomb_")]
    assert len(matched) == 5
    for result in matched:
        assert result.metrics["drift_per_path_length"] < 0.005, result.scenario.name


def test_divergences_stand_beside_each_simulators_own_noise(suite_results) -> None:
    for result in suite_results:
        assert set(result.reference_uncertainty) == set(result.metrics)
        assert set(result.mujoco_uncertainty) == set(result.metrics)
    # The paper law's divergence is model form: far above both simulators' numerical noise.
    paper = next(r for r in suite_results if r.scenario.name == "paper_10_15")
    noise = max(
        paper.reference_uncertainty["position_error_final_m"],
        paper.mujoco_uncertainty["position_error_final_m"],
    )
    assert paper.metrics["position_error_final_m"] > 10 * noise


def test_findings_quantify_the_contact_law_and_friction(suite_results) -> None:
    sentences = findings(suite_results)
    assert any("contact law accounts for" in s for s in sentences)
    assert any("changing mu moves MuJoCo" in s for s in sentences)


def test_a_wrong_motor_constant_in_one_simulator_fails_the_tolerances(tolerances) -> None:
    # 10% more motor constant in the twin only: steady speed U k / (R B + k^2) changes by
    # (1.1 (0.05 + 0.01) / (0.05 + 0.0121) - 1) = +6.3%, far outside the matched-physics band.
    scenario = builtin_scenario("coulomb_10_15")

    def broken_twin(s: Scenario) -> Trajectory:
        k = s.parameters.motor_constant_Nm_per_A
        return mjcf.simulate(
            s.replace(parameters=s.parameters.replace(motor_constant_Nm_per_A=1.1 * k))
        )

    result = compare_scenario(scenario, tolerances=tolerances, mujoco=broken_twin,
                              uncertainty=False)  # fmt: skip
    assert any("position_error_final_m" in line for line in result.failures)


def test_a_wrong_inertia_in_the_reference_fails_the_tolerances(tolerances) -> None:
    scenario = builtin_scenario("coulomb_10_10")

    def broken_reference(s: Scenario) -> Trajectory:
        return simulate_reference(
            s.replace(parameters=s.parameters.replace(rotor_inertia_kg_m2=0.3))
        )

    result = compare_scenario(scenario, tolerances=tolerances, reference=broken_reference,
                              uncertainty=False)  # fmt: skip
    assert result.failures


def test_cli_runs_one_scenario_and_writes_report_and_recording(tmp_path: Path) -> None:
    code = main(["run", "--scenario", "coulomb_10_15", "--out", str(tmp_path), "--no-screenshot"])
    assert code == 0
    data = json.loads((tmp_path / "report" / "results.json").read_text())
    assert [s["name"] for s in data["scenarios"]] == ["coulomb_10_15"]
    assert (tmp_path / "ddxval.rrd").stat().st_size > 10_000
    assert "coulomb_10_15" in (tmp_path / "report" / "report.md").read_text()
    # `ddxval view --screenshot` renders that recording in the real viewer, headless.
    if not vulkan_drivers() and not os.environ.get("CI"):
        pytest.skip("no Vulkan driver here for the headless viewer")
    png = tmp_path / "view.png"
    assert (
        main(["view", str(tmp_path / "ddxval.rrd"), "--screenshot", str(png), "--time", "5"]) == 0
    )
    image = matplotlib.image.imread(png)[:, :, :3]
    assert image.shape == (700, 1200, 3) and image.std() > 0.05  # a real picture, not blank


def test_cli_writes_the_papers_figures_from_the_reference(tmp_path: Path, capsys) -> None:
    assert main(["figures", "--out", str(tmp_path)]) == 0
    written = capsys.readouterr().out.split()
    assert sorted(Path(p).name for p in written) == [
        "fig2_bond_graph.png",
        "fig4_equal_voltages.png",
        "fig5_different_voltages.png",
        "fig6_friction.png",
    ]
    assert all(Path(p).stat().st_size > 10_000 for p in written)


def test_cli_exit_status_is_nonzero_when_a_tolerance_fails(tmp_path: Path) -> None:
    tight = tmp_path / "tight.toml"
    tight.write_text(
        '[coulomb_10_10.position_error_final_m]\nmax = 1e-9\nwhy = "impossibly tight, on purpose"\n'
    )
    code = main(["run", "--scenario", "coulomb_10_10", "--out", str(tmp_path / "o"),
                 "--tolerances", str(tight), "--no-screenshot", "--no-recording",
                 "--no-uncertainty"])  # fmt: skip
    assert code == 1


def test_cli_rejects_an_unknown_scenario_naming_the_choices(capsys) -> None:
    assert main(["run", "--scenario", "nope", "--no-screenshot"]) == 2
    err = capsys.readouterr().err
    assert "nope" in err and "paper_10_15" in err


def test_cli_lists_the_builtin_suite(capsys) -> None:
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    assert all(s.name in out for s in builtin_scenarios())


def test_cli_prints_the_derived_equations(capsys) -> None:
    assert main(["equations", "--contact-law", "paper"]) == 0
    assert "dp_L1/dt = U1 - R1*p_L1/L1 - k1*p_J1/J1" in capsys.readouterr().out
