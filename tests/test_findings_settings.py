"""The findings on the twin's noslip and solver settings (``twin_settings``, ``findings``), on
hand-made budgets whose step sizes the sentences must carry."""

from __future__ import annotations

import numpy as np

from ddxval import paper_scenario
from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.compare.outputs.findings import settings_findings
from ddxval.compare.pipeline.results import ScenarioResult, SuiteResult
from ddxval.mjcf.options import MujocoOptions
from tests.conftest import circle_trajectory


def _step(name: str, size_m: float) -> BudgetStep:
    return BudgetStep(name, None, (size_m, 0.0), (0.0, 0.0), 0.0, 0.0, 0.0)


def _result(twin: MujocoOptions, steps: tuple[BudgetStep, ...]) -> SuiteResult:
    scenario = paper_scenario("s", 10.0, 15.0).with_options("mujoco", twin)
    aligned = circle_trajectory("reference_aligned")
    aligned.extras["lateral_velocity_m_s"] = np.full_like(aligned.t, -0.0134)
    budget = Budget("s", "check", (0.02, 0.0), steps, 1e-9, 1e-7, aligned)
    item = ScenarioResult(scenario, "reference", {}, {}, budget=budget)
    return SuiteResult([item], ["reference", "mujoco"], "reference")


def test_the_noslip_finding_says_what_it_does_with_its_sizes() -> None:
    """B = 2 / (dmax timeconst) = 2 / (0.95 x 0.02 s) = 105.3 /s; b/a = (1/m - l^2/Iz) /
    (1/m + l^2/Iz + rho^2/J) = 0.185 / 0.2274 = 0.813, a sweep leaving (b/a)^2 = 66%; the
    sizes are the budget's noslip steps' (11.1 mm, 324 um) and the aligned run's creep."""
    steps = (_step("noslip", 0.0111), _step("noslip stopping", 3.24e-4),
             _step("MuJoCo solver stopping", 0.0))  # fmt: skip
    (sentence,) = settings_findings(_result(MujocoOptions(noslip_iterations=10), steps))
    for part in ("s: MuJoCo's noslip (10 sweeps at most, stopping below 1e-06)",
                 "B = 105.3 /s", "up to 13.4 mm/s here", "moves the path by 11.1 mm",
                 "each leaving 66% of the wheels' longitudinal error", "stop 324 µm short"):
        assert part in sentence, part


def test_the_solver_finding_names_the_changed_settings_and_the_stopping() -> None:
    """CG with the default caps: only the solver differs; 5.55 um of a 20 mm divergence is
    0.03% of it. The defaults (Newton at 1e-8) get no sentence, whatever their step."""
    steps = (_step("MuJoCo solver stopping", 5.55e-6),)
    (sentence,) = settings_findings(_result(MujocoOptions(solver="cg"), steps))
    assert sentence == ("s: with solver cg, MuJoCo's solver stops 5.55 µm short of every step "
                        "solved exactly (0.03% of the divergence), the budget's MuJoCo solver "
                        "stopping step.")  # fmt: skip
    assert settings_findings(_result(MujocoOptions(), steps)) == []
    capped = settings_findings(_result(MujocoOptions(iterations=5, ls_iterations=5), steps))
    assert capped[0].startswith("s: with iterations 5, ls_iterations 5, MuJoCo's solver")
