"""Sweep-file values of the wrong kind: booleans where numbers belong,
integer options swept with integers, nan/inf refused under the key the user wrote, never a
numpy or scipy RuntimeWarning."""

from __future__ import annotations

import warnings
from pathlib import Path

import pyarrow as pa
import pytest

from ddxval.compare.simulators import REFERENCE, registered
from ddxval.compare.sweeps.spec import load_sweep
from ddxval.compare.sweeps.store import row_schema
from ddxval.errors import ParameterError

BASE = """
[sweep]
name = "t"

[base]
name = "base"
duration_s = 1.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
"""
RANDOM = '[random]\ndesign = "lhs"\npoints = 4\n[random.axes]\n'


def _load(tmp_path: Path, body: str):
    path = tmp_path / "s.toml"
    path.write_text(BASE + body)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a RuntimeWarning fails the test
        return load_sweep(path)


@pytest.mark.parametrize(
    ("body", "fragments"),
    [
        ("[grid]\nmu = { values = [true, 0.5] }", ["grid axis 'mu'", "values[0] = True",
                                                   "a finite number"]),
        ("[grid]\nU1_V = { values = [1.0, false] }", ["values[1] = False", "a finite number"]),
        ('[grid]\n"mujoco.noslip_iterations" = { values = [0, true] }',
         ["values[1] = True", "an integer"]),
        ("[grid]\nU1_V = { from = 0, to = nan, steps = 3 }", ["grid axis 'U1_V'", "to = nan"]),
        ("[grid]\nU1_V = { from = -inf, to = 1, steps = 3 }", ["from = -inf", "finite"]),
        ("[grid]\nmu = { values = [0.5, nan] }", ["values[1] = nan", "a finite number"]),
        ("[grid]\nU1_V = { from = -1.7e308, to = 1.7e308, steps = 3 }", ["to = 1.7e+308"]),
        ('[grid]\n"mujoco.noslip_iterations" = { from = 0, to = 3, steps = 3 }',
         ["steps = 3", "whole numbers", "steps = 4"]),
        (RANDOM + 'mu = { distribution = "normal", mean = nan, std = 0.1 }',
         ["random axis 'mu'", "mean = nan", "a finite number"]),
        (RANDOM + 'mu = { distribution = "normal", mean = 0.5, std = inf }', ["std = inf"]),
        (RANDOM + 'mu = { distribution = "uniform", low = 0.1, high = inf }', ["high = inf"]),
        (RANDOM + 'mu = { distribution = "normal", mean = 0.5, std = 0.1, high = -inf }',
         ["high = -inf"]),
        (RANDOM + 'mu = { distribution = "uniform", low = -1.7e308, high = 1.7e308 }',
         ["high = 1.7e+308"]),
        (RANDOM + 'mu = { distribution = "lognormal", median = 0.5, sigma = 1e300 }',
         ["sigma = 1e+300"]),
        (RANDOM + 'mu = { distribution = "normal", mean = 0.5, std = 0.01, low = 50.0,'
         " high = 60.0 }", ["low = 50.0", "hold some probability"]),
        (RANDOM + '"mujoco.noslip_iterations" = { distribution = "uniform", low = 0, high = 3 }',
         ["mujoco.noslip_iterations", "an integer", "use [grid]"]),
    ],
)
def test_values_of_the_wrong_kind_are_refused_under_the_key_written(
    tmp_path: Path, body: str, fragments: list[str]
) -> None:
    with pytest.raises(ParameterError) as caught:
        _load(tmp_path, body)
    message = str(caught.value)
    assert "\n" not in message
    assert str(tmp_path / "s.toml") in message
    for fragment in fragments:
        assert fragment in message, (fragment, message)


@pytest.mark.parametrize(
    "body",
    [
        '[grid]\n"mujoco.noslip_iterations" = { values = [0, 1, 3] }',
        '[grid]\n"mujoco.noslip_iterations" = { from = 0, to = 2, steps = 3 }',
    ],
)
def test_an_integer_option_is_swept_with_integers(tmp_path: Path, body: str) -> None:
    spec = _load(tmp_path, body)
    values = spec.grid[0].values
    assert all(type(v) is int for v in values)
    points = list(spec.points())
    assert [p.scenario.options["mujoco"].noslip_iterations for p in points] == list(values)
    assert len({p.hash for p in points}) == len(points)
    schema = row_schema(spec, list(registered()), REFERENCE)
    assert schema.field("mujoco.noslip_iterations").type == pa.int64()


def test_casters_are_swept_with_integers_on_the_free_chassis(tmp_path: Path) -> None:
    body = ('[grid]\n"mujoco.casters" = { values = [1, 2] }\n'
            '"mujoco.variant" = { values = ["free"] }')  # fmt: skip
    spec = _load(tmp_path, body)
    assert [p.scenario.options["mujoco"].casters for p in spec.points()] == [1, 2]


def test_integer_values_of_a_number_axis_are_the_same_points_as_floats(tmp_path: Path) -> None:
    ints = _load(tmp_path, "[grid]\nmu = { values = [1, 0.5] }")
    floats = _load(tmp_path, "[grid]\nmu = { values = [1.0, 0.5] }")
    assert [p.hash for p in ints.points()] == [p.hash for p in floats.points()]


def test_a_sweep_name_too_long_for_its_points_names_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text(BASE.replace('name = "t"', f'name = "{"s" * 230}"', 1)
                    + "[grid]\nmu = { values = [0.5] }")  # fmt: skip
    with pytest.raises(ParameterError, match=r"230 bytes.*at most 220 bytes"):
        load_sweep(path)
