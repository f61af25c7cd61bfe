"""Scenario files: mapping TOML onto Scenario, validation messages, and the built-in suite."""

from __future__ import annotations

import dataclasses
import math
import typing
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ddxval.compare.inputs.scenario_file import (
    PARAMETER_KEYS,
    builtin_scenario,
    builtin_scenarios,
    kind_of,
    load_scenario_file,
    scenario_from_table,
    scenario_table,
)
from ddxval.compare.simulators import registered
from ddxval.errors import ParameterError
from ddxval.mjcf.options import MujocoOptions
from ddxval.mjcf.simulate import mujoco_options
from ddxval.parameters import RobotParameters
from ddxval.reference.options import ReferenceOptions
from ddxval.reference.simulator import reference_options
from ddxval.soft_contact import SoftConstraint
from ddxval.voltage import Constant, PiecewiseLinear, Sine, Step

VALID = """
[[scenario]]
name = "demo"
duration_s = 5.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
"""

FULL = """
[[scenario]]
name = "full"
description = "every key set"
duration_s = 12.0
sample_period_s = 0.02
mu = 0.7
left_voltage = { type = "table", times_s = [0.0, 1.0, 4.0], voltages_V = [0.0, 6.0, -3.0] }

[scenario.right_voltage]
type = "sine"
offset_V = 5.0
amplitude_V = 2.0
frequency_Hz = 0.5
phase_rad = 0.25

[scenario.parameters]
mass_kg = 6.0
half_axle_m = 0.2

[scenario.reference]
contact_law = "coulomb"
slip_scale_m_s = 0.02
method = "Radau"
rtol = 1e-6
atol = 1e-9

[scenario.mujoco]
variant = "free"
casters = 1
wheel_geometry = "cylinder"
timestep_s = 0.002
integrator = "rk4"
solref = [0.01, 0.9]
solimp = [0.8, 0.9, 0.002, 0.4, 3.0]
impratio = 10.0
noslip_iterations = 5
cone = "pyramidal"
condim = 6
torsional_friction_m = 0.02
rolling_friction_m = 0.001
solver = "pgs"
iterations = 9
ls_iterations = 7
"""


def write(directory: Path, text: str, name: str = "scenarios.toml") -> Path:
    path = directory / name
    path.write_text(text, encoding="utf-8")
    return path


def test_minimal_file_takes_the_defaults(tmp_path: Path) -> None:
    (scenario,) = load_scenario_file(write(tmp_path, VALID))
    assert scenario.name == "demo"
    assert scenario.description == ""
    assert scenario.duration_s == 5.0
    assert scenario.sample_period_s == 0.01
    assert scenario.left_voltage == Constant(10.0)
    assert scenario.right_voltage == Constant(15.0)
    assert scenario.parameters == RobotParameters()
    assert scenario.options == {}
    assert reference_options(scenario) == ReferenceOptions()
    assert mujoco_options(scenario) == MujocoOptions()
    assert (scenario.budget, scenario.group, scenario.baseline) == ("", "", "")


def test_every_key_reaches_its_field(tmp_path: Path) -> None:
    (scenario,) = load_scenario_file(write(tmp_path, FULL))
    assert scenario.description == "every key set"
    assert scenario.duration_s == 12.0
    assert scenario.sample_period_s == 0.02
    assert scenario.parameters == RobotParameters(
        friction_coefficient=0.7, mass_kg=6.0, half_axle_m=0.2
    )
    assert scenario.left_voltage == PiecewiseLinear((0.0, 1.0, 4.0), (0.0, 6.0, -3.0))
    assert scenario.right_voltage == Sine(5.0, 2.0, 0.5, 0.25)
    assert reference_options(scenario) == ReferenceOptions(
        contact_law="coulomb", slip_scale_m_s=0.02, method="Radau", rtol=1e-6, atol=1e-9
    )
    assert mujoco_options(scenario) == MujocoOptions(
        variant="free",
        casters=1,
        wheel_geometry="cylinder",
        timestep_s=0.002,
        integrator="rk4",
        solref=(0.01, 0.9),
        solimp=(0.8, 0.9, 0.002, 0.4, 3.0),
        impratio=10.0,
        noslip_iterations=5,
        cone="pyramidal",
        condim=6,
        torsional_friction_m=0.02,
        rolling_friction_m=0.001,
        solver="pgs",
        iterations=9,
        ls_iterations=7,
    )
    # and back: the scenario's table reads to the same scenario
    assert scenario_from_table("again", scenario_table(scenario)) == scenario


@pytest.mark.parametrize(
    ("table", "expected"),
    [
        ('{ type = "constant", voltage_V = -4 }', Constant(-4.0)),
        ('{ type = "step", before_V = 0, after_V = 15, time_s = 0.5 }', Step(0.0, 15.0, 0.5)),
        (
            '{ type = "ramp", start_V = 0, end_V = 12, start_s = 1, end_s = 3 }',
            PiecewiseLinear((1.0, 3.0), (0.0, 12.0)),
        ),
        (
            '{ type = "table", times_s = [0, 2], voltages_V = [1, 5] }',
            PiecewiseLinear((0.0, 2.0), (1.0, 5.0)),
        ),
        (
            '{ type = "sine", offset_V = 1, amplitude_V = 2, frequency_Hz = 3 }',
            Sine(1.0, 2.0, 3.0, 0.0),
        ),
    ],
)
def test_each_voltage_type(tmp_path: Path, table: str, expected: object) -> None:
    text = VALID.replace('{ type = "constant", voltage_V = 10.0 }', table)
    (scenario,) = load_scenario_file(write(tmp_path, text))
    assert scenario.left_voltage == expected


def test_several_scenarios_keep_file_order(tmp_path: Path) -> None:
    text = VALID + VALID.replace('"demo"', '"second"') + VALID.replace('"demo"', '"third"')
    assert [s.name for s in load_scenario_file(write(tmp_path, text))] == [
        "demo",
        "second",
        "third",
    ]


BAD_CASES = [
    # (replace this, with that, fragments the message must contain)
    ("duration_s = 5.0", "duraton_s = 5.0", ["duraton_s", "a known key", "duration_s, "]),
    ("duration_s = 5.0", "duration_s = -5.0", ["duration_s = -5.0", "> 0"]),
    ("duration_s = 5.0", 'duration_s = "5"', ["duration_s = '5'", "a finite number"]),
    ("duration_s = 5.0", "duration_s = 5.0\nmu = 0.0", ["mu = 0.0", "> 0"]),
    ("duration_s = 5.0", "duration_s = 5.0\nmu = -0.1", ["mu = -0.1", "> 0"]),
    ('name = "demo"', 'name = "demo 1"', ["name = 'demo 1'", "letters, digits"]),
    ("right_voltage", "#", ["right_voltage = None", "a table (required key)"]),
    (
        "voltage_V = 10.0 }",
        "volts = 10.0 }",
        ["left_voltage.volts", "a known key: type, voltage_V"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "square", voltage_V = 10.0',
        ["left_voltage.type = 'square'", "'constant', 'step', 'ramp', 'table', 'sine'"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "table", times_s = [0, 2, 1], voltages_V = [0, 1, 2]',
        ["left_voltage.times_s[2] = 1", "strictly increasing"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "table", times_s = [0, 1], voltages_V = [0, 1, 2]',
        ["left_voltage.voltages_V", "2 values, one per time"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "table", times_s = [0, "one"], voltages_V = [0, 1]',
        ["left_voltage.times_s", "an array of finite numbers"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "ramp", start_V = 0, end_V = 1, start_s = 3, end_s = 2',
        ["left_voltage.end_s = 2", "> start_s = 3"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "step", before_V = 0, after_V = 1',
        ["left_voltage.time_s = None", "required"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "step", before_V = 0, after_V = 1, time_s = 7.5',
        ["left_voltage change time = 7.5", "<= duration_s = 5.0"],
    ),
    (
        'type = "constant", voltage_V = 10.0',
        'type = "sine", offset_V = 0, amplitude_V = 1, frequency_Hz = 0',
        ["left_voltage.frequency_Hz = 0", "> 0"],
    ),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nreference = { contact_law = "stribeck" }',
        ["reference.contact_law = 'stribeck'", "'paper', 'coulomb', 'rigid', 'soft'"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nreference = { tolerance = 1e-6 }",
        ["reference.tolerance",
         "contact_law, slip_scale_m_s, soft, soft_effects, bounce_speed_m_s, method"],
    ),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nmujoco = { variant = "floating" }',
        ["mujoco.variant = 'floating'", "'planar', 'free'"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nmujoco = { timestep = 0.001 }",
        ["mujoco.timestep", "timestep_s"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nmujoco = { timestep_s = 0.02 }",
        ["mujoco.timestep_s = 0.02", "0 < timestep_s <= 0.01"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nmujoco = { casters = true }",
        ["mujoco.casters = True", "an integer"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nmujoco = { solref = [0.02] }",
        ["mujoco.solref", "two numbers"],
    ),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nmujoco = { solimp = ["a", 1, 1, 1, 1] }',
        ["mujoco.solimp", "an array of finite numbers"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nsample_period_s = 0.0125",
        ["sample_period_s = 0.0125", "whole multiple of mujoco.timestep_s = 0.001"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nparameters = { mass_kg = -5.0 }",
        ["parameters.mass_kg = -5.0", "> 0"],
    ),
    (
        "duration_s = 5.0",
        "duration_s = 5.0\nparameters = { friction_coefficient = 0.5 }",
        ["parameters.friction_coefficient = 0.5", "top-level mu key"],
    ),
    ("[[scenario]]", "[scenario]", ["scenario", "[[scenario]] tables"]),
    ("[[scenario]]", "version = 2\n[[scenario]]", ["version = 2", "only [[scenario]]"]),
    ("[[scenario]]", "[[scenario]\n", ["TOML syntax", "valid TOML"]),
    ("duration_s = 5.0", 'duration_s = 5.0\nbudget = "always"', ["budget = 'always'", "'check'"]),
    ("duration_s = 5.0", "duration_s = 5.0\nbudget = true", ["budget = True", "a string"]),
    ("duration_s = 5.0", 'duration_s = 5.0\ngroup = "a b"', ["group = 'a b'", "letters"]),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nbaseline = "nowhere"',
        ["baseline = 'nowhere'", "a scenario defined alongside: demo"],
    ),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nbaseline = "demo"',
        ["baseline = 'demo'", "another scenario"],
    ),
    ("duration_s = 5.0", "duration_s = 5.0\npaper_figures = [3]", ["paper_figures", "4, 5, 6"]),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nreference = { soft_effects = ["gravity"] }',
        ["reference.soft_effects = 'gravity'", "'rolling_radius', 'side_slip'"],
    ),
    (
        "duration_s = 5.0",
        'duration_s = 5.0\nreference = { soft_effects = ["contact_inertia"] }',
        ["reference.soft_effects", "only together with side_slip"],
    ),
    (
        "voltage_V = 15.0 }",
        "voltage_V = 15.0 }\n[scenario.reference.soft]\nsolref = [0.02, -1.0]",
        ["reference.soft.solref[1] = -1.0", "> 0"],
    ),
    ("duration_s = 5.0", "duration_s = 5.0\nthird = { speed = 1 }", ["third", "a known key"]),
    ("voltage_V = 15.0 }", 'voltage_V = 15.0 }\nmujoco = { cone = "round" }',
     ["mujoco.cone = 'round'", "'elliptic', 'pyramidal'"]),
    ("voltage_V = 15.0 }", "voltage_V = 15.0 }\nmujoco = { condim = 5 }",
     ["mujoco.condim = 5", "3, 4 or 6"]),
    ("voltage_V = 15.0 }", "voltage_V = 15.0 }\nmujoco = { iterations = 0 }",
     ["mujoco.iterations = 0", ">= 1"]),
    ("voltage_V = 15.0 }", "voltage_V = 15.0 }\nmujoco = { solver = 1 }",
     ["mujoco.solver", "a string"]),
]


@pytest.mark.parametrize(("old", "new", "fragments"), BAD_CASES)
def test_invalid_files_name_file_field_and_allowed(
    tmp_path: Path, old: str, new: str, fragments: list[str]
) -> None:
    assert old in VALID
    path = write(tmp_path, VALID.replace(old, new, 1))
    with pytest.raises(ParameterError) as caught:
        load_scenario_file(path)
    message = str(caught.value)
    assert str(path) in message
    for fragment in fragments:
        assert fragment in message


def test_error_names_the_scenario(tmp_path: Path) -> None:
    path = write(tmp_path, VALID.replace("duration_s = 5.0", "duration_s = 0.0"))
    with pytest.raises(ParameterError, match="scenario 'demo'"):
        load_scenario_file(path)


def test_a_half_valid_file_never_runs(tmp_path: Path) -> None:
    """One bad scenario after a good one: nothing is returned, the error points at the second."""
    bad = VALID.replace('"demo"', '"bad"').replace("voltage_V = 15.0", "voltage_V = inf")
    with pytest.raises(ParameterError, match=r"scenario 'bad': right_voltage\.voltage_V = inf"):
        load_scenario_file(write(tmp_path, VALID + bad))


def test_unnamed_scenario_is_named_by_position(tmp_path: Path) -> None:
    text = VALID + VALID.replace('name = "demo"\n', "")
    with pytest.raises(ParameterError, match=r"scenario #2: name = None"):
        load_scenario_file(write(tmp_path, text))


def test_duplicate_names_in_a_file(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match=r"name = 'demo'.*not used before"):
        load_scenario_file(write(tmp_path, VALID + VALID))


def test_every_options_field_of_every_simulator_has_a_file_form() -> None:
    """The file format follows the options records: each field's type maps to a TOML kind."""
    for simulator in registered().values():
        hints = typing.get_type_hints(simulator.options_type)
        for field in dataclasses.fields(simulator.options_type):
            assert kind_of(hints[field.name])[0], (simulator.name, field.name)
    parameter_fields = {f.name for f in dataclasses.fields(RobotParameters)}
    assert set(PARAMETER_KEYS) | {"friction_coefficient"} == parameter_fields


def test_a_soft_reference_takes_the_twins_constraint_settings(tmp_path: Path) -> None:
    text = VALID.replace(
        "duration_s = 5.0",
        """duration_s = 5.0
reference = { contact_law = "soft" }
mujoco = { solref = [0.005, 1.0], impratio = 2.0, timestep_s = 0.0005 }""",
    )
    (scenario,) = load_scenario_file(write(tmp_path, text))
    soft = reference_options(scenario).soft
    assert soft == SoftConstraint(solref=(0.005, 1.0), impratio=2.0, timestep_s=0.0005)
    # ... unless the file gives its own
    own = text.replace(
        'reference = { contact_law = "soft" }',
        'reference = { contact_law = "soft", soft = { impratio = 3.0 } }',
    )
    (scenario,) = load_scenario_file(write(tmp_path, own))
    assert reference_options(scenario).soft == SoftConstraint(impratio=3.0)


def test_study_keys_reach_their_fields(tmp_path: Path) -> None:
    text = VALID + VALID.replace('"demo"', '"other"').replace(
        "duration_s = 5.0",
        """duration_s = 5.0
budget = "check"
group = "pair"
baseline = "demo"
paper_figures = [6, 5]""",
    )
    _, other = load_scenario_file(write(tmp_path, text))
    assert (other.budget, other.group, other.baseline) == ("check", "pair", "demo")
    assert other.paper_figures == (5, 6)


def test_files_that_are_not_scenario_text_get_one_line_errors(tmp_path: Path) -> None:
    binary = tmp_path / "garbage.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    cases = [(binary, "UTF-8 text"), (tmp_path / "missing.toml", "an existing scenario file"),
             (tmp_path, "not a directory")]  # fmt: skip
    for path, fragment in cases:
        with pytest.raises(ParameterError) as caught:
            load_scenario_file(path)
        message = str(caught.value)
        assert str(path) in message and fragment in message and "\n" not in message


def test_every_builtin_scenario_survives_its_table() -> None:
    """scenario_table writes what scenario_from_table reads back equal (results bundles)."""
    for scenario in builtin_scenarios():
        table = scenario_table(scenario)
        assert scenario_from_table("round trip", table) == scenario


finite = st.floats(-50.0, 50.0, allow_nan=False)


@settings(max_examples=50, deadline=None)
@given(
    duration_s=st.integers(1, 36000).map(lambda n: n / 10.0),
    mu=st.floats(0.01, 2.0),
    left_V=finite,
    right_V=finite,
)
def test_round_trip_of_written_values(
    tmp_path_factory: pytest.TempPathFactory,
    duration_s: float,
    mu: float,
    left_V: float,
    right_V: float,
) -> None:
    """Values written with repr() come back exactly (TOML floats are IEEE doubles)."""
    text = f"""
[[scenario]]
name = "random"
duration_s = {duration_s!r}
mu = {mu!r}
left_voltage = {{ type = "constant", voltage_V = {left_V!r} }}
right_voltage = {{ type = "step", before_V = {right_V!r}, after_V = {left_V!r}, time_s = 0.1 }}
"""
    (scenario,) = load_scenario_file(write(tmp_path_factory.mktemp("round"), text))
    assert scenario.duration_s == duration_s
    assert scenario.friction_coefficient == mu
    assert scenario.left_voltage == Constant(left_V)
    assert scenario.right_voltage == Step(right_V, left_V, 0.1)


# ---- the built-in suite ----------------------------------------------------------------------

PAPER_CASES = {
    # name suffix: (U1 V, U2 V, mu), from the paper's Sect. 4 (Figs. 4 to 6)
    "10_10": (10.0, 10.0, 0.6),
    "10_15": (10.0, 15.0, 0.6),
    "10_15_mu05": (10.0, 15.0, 0.5),
    "10_15_mu07": (10.0, 15.0, 0.7),
    "10_15_mu08": (10.0, 15.0, 0.8),
}
BEYOND_PAPER = ["spin_in_place", "reversal", "slalom", "low_friction_step"]


def test_builtin_suite_declares_its_studies() -> None:
    """Budgets, groups and baselines are declared in the files, and refer to real scenarios."""
    scenarios = {s.name: s for s in builtin_scenarios()}
    assert all(s.baseline in scenarios for s in scenarios.values() if s.baseline)
    groups: dict[str, list[str]] = {}
    for s in scenarios.values():
        if s.group:
            groups.setdefault(s.group, []).append(s.name)
    assert all(len(members) >= 2 for members in groups.values())
    checked = [s for s in scenarios.values() if s.budget == "check"]
    assert len(checked) >= 10
    assert {4, 5, 6} <= {f for s in scenarios.values() for f in s.paper_figures}


@pytest.mark.parametrize("law", ["paper", "coulomb"])
@pytest.mark.parametrize("suffix", list(PAPER_CASES))
def test_paper_cases_and_their_coulomb_twins(law: str, suffix: str) -> None:
    left_V, right_V, mu = PAPER_CASES[suffix]
    scenario = builtin_scenario(f"{law}_{suffix}")
    assert scenario.duration_s == 20.0
    assert scenario.left_voltage == Constant(left_V)
    assert scenario.right_voltage == Constant(right_V)
    assert scenario.parameters == RobotParameters(friction_coefficient=mu)
    assert reference_options(scenario) == ReferenceOptions(contact_law=law)
    assert mujoco_options(scenario) == MujocoOptions()


OWN_TIMESTEPS = {"pyramidal_defaults_10_15": 0.002, "pyramidal_skid_low_mu": 0.00025}


def test_builtin_suite_sampling_and_durations() -> None:
    for scenario in builtin_scenarios():
        assert scenario.sample_period_s == 0.01
        # 10 steps of the 1 ms MuJoCo timestep per output sample (5 of MuJoCo's own default
        # 2 ms where the twin runs at MuJoCo's defaults, 40 of 0.25 ms where its 1 ms error is
        # no power law of dt)
        timestep = mujoco_options(scenario).timestep_s
        assert timestep == OWN_TIMESTEPS.get(scenario.name, 0.001)
        assert scenario.description
    for name in BEYOND_PAPER:
        scenario = builtin_scenario(name)
        assert 10.0 <= scenario.duration_s <= 20.0
        assert reference_options(scenario).contact_law == "coulomb"


def test_slalom_is_antiphase_about_10_V() -> None:
    """U1 = 10 + 3 cos(2 pi 0.2 t), U2 = 10 - 3 cos(...): U1 + U2 = 20 V at all times,
    U1 - U2 = 6 V at t = 0 and -6 V half a period (2.5 s) later."""
    slalom = builtin_scenario("slalom")
    t = np.linspace(0.0, 20.0, 2001)
    np.testing.assert_allclose(slalom.left_voltage(t) + slalom.right_voltage(t), 20.0)
    difference = slalom.left_voltage(np.array([0.0, 2.5])) - slalom.right_voltage(
        np.array([0.0, 2.5])
    )
    np.testing.assert_allclose(difference, [6.0, -6.0])


def test_low_friction_step_force_limit() -> None:
    """At mu = 0.05 each wheel carries at most mu*m*g/2 = 0.05*5*9.81/2 = 1.22625 N."""
    scenario = builtin_scenario("low_friction_step")
    assert scenario.friction_coefficient == 0.05
    limit_N = scenario.friction_coefficient * scenario.parameters.wheel_normal_load_N
    assert math.isclose(limit_N, 1.22625)
    assert scenario.left_voltage == Step(0.0, 10.0, 0.5)
    assert scenario.right_voltage == Step(0.0, 15.0, 0.5)


def test_unknown_builtin_name_lists_the_known_ones() -> None:
    with pytest.raises(ParameterError, match=r"paper_10_10, paper_10_15, .*low_friction_step"):
        builtin_scenario("paper_10_20")
