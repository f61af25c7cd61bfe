"""Sweep files: validation that names the file, axis, field and what is allowed; the design."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from ddxval.compare.sweeps.spec import DEFAULT_METRICS, load_sweep
from ddxval.errors import ParameterError

BUILTIN_SWEEPS = Path(__file__).resolve().parent.parent / "compare" / "sweeps"

BASE = """
[base]
name = "base"
duration_s = 2.0
left_voltage = { type = "constant", voltage_V = 10.0 }
right_voltage = { type = "constant", voltage_V = 15.0 }
"""


def _write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _sweep(tmp_path: Path, body: str, settings: str = 'name = "t"') -> Path:
    return _write(tmp_path, f"[sweep]\n{settings}\n{BASE}\n{body}")


@pytest.mark.parametrize(
    ("settings", "body", "fragments"),
    [
        (
            'name = "t"',
            "[grid]\nU3_V = { from = 0, to = 1, steps = 3 }",
            [
                "[grid]",
                "axis = 'U3_V'",
                "a known axis",
                "U1_V",
                "parameters.mass_kg",
                "mujoco.timestep_s",
            ],
        ),
        (
            'name = "t"',
            "[grid]\nmu = { from = 0.1, to = 1, steps = 1 }",
            ["grid axis 'mu'", "steps = 1", "an integer >= 2"],
        ),
        (
            'name = "t"',
            "[grid]\nmu = { from = -0.5, to = 1, steps = 4 }",
            ["grid axis 'mu' = -0.5", "mu = -0.5", "allowed"],
        ),
        (
            'name = "t"',
            "[grid]\nmu = { from = 0.1, to = 1, step = 4 }",
            ["grid axis 'mu'", "step = 4", "a known key: from, to, steps, scale, values"],
        ),
        (
            'name = "t"',
            '[grid]\n"mujoco.integrator" = { values = ["euler", "verlet"] }',
            ["grid axis 'mujoco.integrator' = 'verlet'", "mujoco.integrator", "'rk4'"],
        ),
        (
            'name = "t"',
            '[random]\ndesign = "lhs"\npoints = 8\n[random.axes]\n'
            'parameters.mass_kg = { distribution = "gamma", mean = 5.0 }',
            ["random axis 'parameters.mass_kg'", "distribution = 'gamma'", "'lognormal'"],
        ),
        (
            'name = "t"',
            '[random]\ndesign = "sobol"\npoints = 10\n[random.axes]\n'
            'mu = { distribution = "uniform", low = 0.2, high = 0.8 }',
            ["random.points = 10", "a power of 2"],
        ),
        (
            'name = "t"',
            '[random]\ndesign = "lhs"\npoints = 8\n[random.axes]\n'
            'parameters.mass_kg = { distribution = "normal", mean = 5.0, std = 5.0 }',
            ["random axis 'parameters.mass_kg' = ", "mass_kg", "allowed"],
        ),
        (
            'name = "t"\nmetrics = ["frechet"]',
            "[grid]\nmu = { values = [0.2, 0.4] }",
            ["[sweep]", "metrics = 'frechet'", "frechet_partial_m"],
        ),
        (
            'name = "t"\nbudget = true',
            "[grid]\nmu = { values = [0.2, 0.4] }",
            ["[sweep]", "budget = True", "uncertainty = true"],
        ),
        (
            'name = "t"\nchunks = 3',
            "[grid]\nmu = { values = [0.2, 0.4] }",
            ["[sweep]", "chunks = 3", "chunk_size"],
        ),
        (
            'name = "t"',
            '[grid]\nmu = { values = [0.2, 0.4] }\n[[map]]\nx = "mu"\ny = "U1_V"',
            ["map #1", "y = 'U1_V'", "a grid axis with two or more values: mu"],
        ),
        (
            'name = "t"',
            "[grid]\nmu = { values = [0.2, 0.4] }\n[tolerance]\nfrechet_m = 0.1",
            ["[tolerance]", "frechet_m = 0.1", "a metric this sweep computes"],
        ),
        ('name = "t"', "", ["grid = None", "a [grid] or a [random] design"]),
    ],
)
def test_bad_sweep_files_are_refused_naming_file_axis_field_and_allowed(
    tmp_path: Path, settings: str, body: str, fragments: list[str]
) -> None:
    path = _sweep(tmp_path, body, settings)
    with pytest.raises(ParameterError) as refused:
        load_sweep(path)
    message = str(refused.value)
    assert message.startswith(str(path)), message
    for fragment in fragments:
        assert fragment in message, (fragment, message)
    assert "\n" not in message


def test_an_unreadable_or_missing_sweep_file_is_one_clear_error(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="an existing sweep file"):
        load_sweep(tmp_path / "missing.toml")
    with pytest.raises(ParameterError, match="valid TOML"):
        load_sweep(_write(tmp_path, "[sweep\nname ="))
    with pytest.raises(ParameterError, match=r"\[base\].*left_voltage"):
        load_sweep(_write(tmp_path, '[sweep]\nname = "t"\n[base]\nname = "b"\nduration_s = 1.0'))


def test_a_grid_is_the_product_of_its_axes_first_axis_slowest(tmp_path: Path) -> None:
    spec = load_sweep(
        _sweep(
            tmp_path,
            "[grid]\nU1_V = { from = -10, to = 10, steps = 3 }\n"
            "mu = { values = [0.2, 0.6] }\n"
            '"parameters.mass_kg" = { from = 1, to = 100, steps = 3, '
            'scale = "log" }',
        )
    )
    assert spec.size == 3 * 2 * 3
    assert spec.grid[2].values == pytest.approx((1.0, 10.0, 100.0))
    assert spec.coordinates(0) == {"U1_V": -10.0, "mu": 0.2, "parameters.mass_kg": 1.0}
    assert spec.coordinates(4) == pytest.approx(
        {"U1_V": -10.0, "mu": 0.6, "parameters.mass_kg": 10.0}
    )
    point = spec.point(17)
    assert point.coordinates == pytest.approx(
        {"U1_V": 10.0, "mu": 0.6, "parameters.mass_kg": 100.0}
    )
    scenario = point.scenario
    assert scenario is not None and scenario.name == "t-17"
    assert scenario.left_voltage(3.0) == 10.0 and scenario.right_voltage(3.0) == 15.0
    assert scenario.friction_coefficient == 0.6 and scenario.parameters.mass_kg == 100.0
    assert spec.metrics == DEFAULT_METRICS and "frechet_m" not in spec.metrics


def test_a_latin_hypercube_puts_one_sample_in_each_stratum_within_bounds(tmp_path: Path) -> None:
    # LHS with n samples: each of the n equal-probability strata of every axis holds exactly
    # one sample. Uniform on [0.2, 0.8]: strata of width 0.6 / 8. The normal axis is truncated
    # to [4.5, 5.5]: every sample lies within.
    spec = load_sweep(
        _sweep(
            tmp_path,
            '[random]\ndesign = "lhs"\npoints = 8\nseed = 3\n'
            "[random.axes]\n"
            'mu = { distribution = "uniform", low = 0.2, high = 0.8 }\n'
            'parameters.mass_kg = { distribution = "normal", '
            "mean = 5.0, std = 1.0, low = 4.5, high = 5.5 }",
        )
    )
    samples = spec.random.samples  # type: ignore[union-attr]
    strata = np.floor((samples[:, 0] - 0.2) / (0.6 / 8)).astype(int)
    assert sorted(strata) == list(range(8))
    assert np.all((samples[:, 1] >= 4.5) & (samples[:, 1] <= 5.5))
    assert spec.size == 8 and spec.axes == ["mu", "parameters.mass_kg"]
    again = load_sweep(tmp_path / "s.toml").random.samples  # type: ignore[union-attr]
    np.testing.assert_array_equal(samples, again)  # the seed makes the design reproducible


def test_a_point_hash_depends_on_physics_and_options_not_names(tmp_path: Path) -> None:
    grid = "[grid]\nmu = { values = [0.2, 0.4] }"
    first = load_sweep(_sweep(tmp_path, grid)).point(1)
    renamed = load_sweep(
        _write(
            tmp_path,
            f'[sweep]\nname = "other"\n{BASE}\n{grid}'.replace(
                'name = "base"', 'name = "b2"\ndescription = "words"'
            ),
            "r.toml",
        )
    )
    assert renamed.point(1).hash == first.hash
    longer = load_sweep(
        _write(
            tmp_path,
            f'[sweep]\nname = "t"\n{BASE}\n{grid}'.replace("duration_s = 2.0", "duration_s = 2.5"),
            "l.toml",
        )
    )
    assert longer.point(1).hash != first.hash
    frechet = load_sweep(_sweep(tmp_path, grid, 'name = "t"\nmetrics = ["frechet_m"]'))
    assert frechet.point(1).hash != first.hash
    assert first.hash != load_sweep(tmp_path / "s.toml").point(0).hash


@pytest.mark.parametrize("path", sorted(BUILTIN_SWEEPS.glob("*.toml")), ids=lambda p: p.stem)
def test_the_builtin_sweeps_are_valid(path: Path) -> None:
    spec = load_sweep(path)
    assert spec.name == path.stem and spec.size > 0
    assert spec.point(0).scenario is not None and spec.point(spec.size - 1).scenario is not None
