"""Odd values in scenario files: nan/inf under the key written, names too
long for a file name refused before anything runs, a user's scenario that reuses a built-in
name without its content gets none of its bands, and names in any script draw without
missing-glyph warnings."""

from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib
import pytest

from ddxval import fonts
from ddxval.compare.cli import EXIT_INPUT, main
from ddxval.compare.inputs.scenario_file import (
    builtin_scenario,
    builtin_scenarios,
    load_scenario_file,
    scenario_content,
)
from ddxval.compare.pipeline.measure import measured_tolerances
from ddxval.compare.pipeline.tolerances import BUILTIN_TOLERANCES as DEFAULT_TOLERANCES
from ddxval.compare.pipeline.tolerances import load_tolerances
from ddxval.errors import ParameterError
from ddxval.scenario import MAX_NAME_BYTES
from tests.conftest import synthetic_item, synthetic_suite

TEMPLATE = """
[[scenario]]
name = "{name}"
duration_s = 2.0
left_voltage = {left}
right_voltage = {{ type = "constant", voltage_V = 10.0 }}
"""
CONSTANT = '{ type = "constant", voltage_V = 10.0 }'


def _file(tmp_path: Path, name: str = "s", left: str = CONSTANT) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(TEMPLATE.format(name=name, left=left), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("left", "field"),
    [
        ('{ type = "ramp", start_V = 0.0, end_V = 12.0, start_s = 1.0, end_s = nan }',
         "left_voltage.end_s = nan"),
        ('{ type = "ramp", start_V = 0.0, end_V = inf, start_s = 0.5, end_s = 1.0 }',
         "left_voltage.end_V = inf"),
        ('{ type = "step", before_V = 0.0, after_V = 1.0, time_s = -inf }',
         "left_voltage.time_s = -inf"),
        ('{ type = "sine", offset_V = 0.0, amplitude_V = nan, frequency_Hz = 1.0 }',
         "left_voltage.amplitude_V = nan"),
        ('{ type = "table", times_s = [0.0, inf], voltages_V = [0.0, 1.0] }',
         "left_voltage.times_s = [0.0, inf]"),
    ],
)
def test_nan_and_inf_are_refused_under_the_key_the_user_wrote(
    tmp_path: Path, left: str, field: str
) -> None:
    with pytest.raises(ParameterError) as caught:
        load_scenario_file(_file(tmp_path, left=left))
    assert field in str(caught.value) and "finite" in str(caught.value)


def test_a_name_too_long_for_a_file_name_is_refused_before_anything_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the longest file named after a scenario: ".scenario_<name>.png.<8 random>.tmp" <= 255 bytes
    assert MAX_NAME_BYTES == 255 - len(".scenario_.png.12345678.tmp") == 228
    load_scenario_file(_file(tmp_path, name="a" * MAX_NAME_BYTES))
    code = main(["run", "--file", str(_file(tmp_path, name="a" * 300)), "--tolerances", "none",
                 "--out", str(tmp_path / "out")])  # fmt: skip
    err = capsys.readouterr().err
    assert code == EXIT_INPUT and err.count("\n") == 1
    assert "300 bytes" in err and "at most 228 bytes" in err
    assert not (tmp_path / "out" / "bundle").exists()
    with pytest.raises(ParameterError, match="at most 228 bytes"):  # 3 bytes per CJK character
        load_scenario_file(_file(tmp_path, name="速" * 77))
    load_scenario_file(_file(tmp_path, name="速" * 76))


def test_a_scenario_that_reuses_a_builtin_name_gets_none_of_its_bands(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bands = load_tolerances(DEFAULT_TOLERANCES)
    builtin = builtin_scenario("paper_10_15")
    assert bands.applies_to(builtin)
    # the user's paper_10_15: same name, another friction coefficient
    (mine,) = load_scenario_file(_file(tmp_path, name="paper_10_15"))
    assert scenario_content(mine) != scenario_content(builtin)
    assert not bands.applies_to(mine)
    from ddxval.compare.pipeline.checks import regression_checks

    item = synthetic_item("paper_10_15", 10.0, 10.0, 0.6)
    assert not bands.applies_to(item.scenario)
    assert regression_checks(item, [bands]) == []


def test_every_builtin_scenario_is_the_one_its_bands_were_measured_on() -> None:
    # a changed default (a solver tolerance, a time step) changes a scenario's content: its
    # bands then no longer apply and must be measured again (ddxval tolerances --measure)
    bands = load_tolerances(DEFAULT_TOLERANCES)
    for scenario in builtin_scenarios():
        if scenario.name in bands.bounds:
            assert bands.contents.get(scenario.name) == scenario_content(scenario), scenario.name


def test_measured_bands_record_each_scenarios_content(tmp_path: Path) -> None:
    result = synthetic_suite([synthetic_item("circle", 10.0, 15.0, 0.6)])
    path = tmp_path / "bands.toml"
    path.write_text(measured_tolerances(result))
    bands = load_tolerances(path)
    assert bands.contents == {"circle": scenario_content(result.scenarios[0].scenario)}
    assert bands.applies_to(result.scenarios[0].scenario)


def test_cjk_names_draw_with_their_own_glyphs_and_no_warning(tmp_path: Path) -> None:
    from ddxval.compare.outputs import plots

    item = synthetic_item("速い_ロボット", 10.0, 15.0, 0.6)
    matplotlib.rcdefaults()  # whatever restored matplotlib's settings since plots was imported
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a missing-glyph warning fails the test
        plots.plot_scenario(item, tmp_path / "cjk.png")
    assert (tmp_path / "cjk.png").stat().st_size > 0
    if len(fonts.families()) > 1:  # a CJK font is installed (.ci/run installs fonts-noto-cjk)
        assert fonts.drawable("速い_ロボット") == "速い_ロボット"
    else:
        assert fonts.drawable("速い") == "<U+901F><U+3044>"
    assert fonts.drawable("plain θ") == "plain θ"
