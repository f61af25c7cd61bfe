"""An open budget's largest remaining cause (``Budget.largest_open_cause``), on hand-made
budgets whose numbers decide the answer by the rule in its docstring."""

from __future__ import annotations

from ddxval import paper_scenario
from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.mjcf import simulate

ALIGNED = simulate(paper_scenario("tiny", 10.0, 10.0, duration_s=0.01))


def _step(name: str, predicted: float | None, modelled: float, left: float) -> BudgetStep:
    return BudgetStep(name, None if predicted is None else (predicted, 0.0), (modelled, 0.0),
                      (left, 0.0), left, 0.0, 0.0)  # fmt: skip


def _budget(steps: tuple[BudgetStep, ...], uncertainty_m: float) -> Budget:
    return Budget("s", "check", (1.0, 0.0), steps, steps[-1].remaining_norm_m, uncertainty_m,
                  ALIGNED)  # fmt: skip


def test_a_closed_budget_has_no_open_cause() -> None:
    budget = _budget((_step("linear creep", 0.5, 0.5, 1e-9),), 1e-8)  # 1 nm left, 1 um floor
    assert budget.closed and budget.largest_open_cause == ""


def test_an_uncertain_comparison_is_named_before_any_step() -> None:
    # 2 mm left, uncertainty 150 um > the 100 um the twin refines towards: the comparison
    # cannot resolve the residual (tolerance 1.5 mm < 2 mm, so open).
    budget = _budget((_step("normal dynamics", None, 0.3, 2e-3),), 1.5e-4)
    assert not budget.closed
    assert budget.largest_open_cause.startswith("numerical uncertainty: 0.00015 m")


def test_the_step_with_most_unverified_shift_is_named() -> None:
    # 50 um left, uncertainty 1 um. The creep step's prediction holds (2% off < 5%): 0 m
    # unverified. The cone step has no prediction: all its 80 um. The rolling-radius step
    # misses by 30 um of 300 um (10% > 5%): 30 um. The cone's 80 um >= half of 50 um: named.
    steps = (_step("linear creep", 0.102, 0.1, 0.9), _step("rolling radius", 3.3e-4, 3e-4, 0.5),
             _step("friction cone", None, 8e-5, 5e-5))  # fmt: skip
    budget = _budget(steps, 1e-6)
    assert [round(s.unverified_m, 12) for s in steps] == [0.0, 3e-5, 8e-5]
    assert budget.largest_open_cause == (
        "friction cone: 8e-05 m of its shift unverified (no closed-form prediction checks it)"
    )


def test_a_residual_no_step_can_account_for_is_a_cause_no_step_models() -> None:
    # 1 mm left; every prediction holds but the solver step's 1 nm, unpredicted and far less
    # than half of 1 mm: no step can account for the residual.
    steps = (_step("linear creep", 0.5, 0.5, 1e-3), _step("MuJoCo solver stopping", None, 1e-9,
                                                          1e-3))  # fmt: skip
    budget = _budget(steps, 1e-6)
    assert budget.largest_open_cause.startswith("a cause no step models")


def test_the_settled_start_is_no_candidate_cause() -> None:
    # 5 um left; the settled start's 12 um is unpredicted (more than half the residual), but
    # its shift is the twin's own start offset, which leaves nothing in the residual: the
    # other steps' predictions hold, so no step accounts for what is left.
    steps = (_step("linear creep", 0.5, 0.5, 1e-3), _step("settled start", None, 1.2e-5, 5e-6))
    budget = _budget(steps, 1e-8)
    assert not budget.closed
    assert budget.largest_open_cause.startswith("a cause no step models")
