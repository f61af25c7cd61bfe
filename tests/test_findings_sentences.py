"""The findings' sentences as a reader sees them: a budget of picometres, a baseline that left
its options at their defaults, lengths of every size."""

from __future__ import annotations

import dataclasses

from ddxval.compare.analysis.budget import Budget, BudgetStep
from ddxval.compare.outputs.findings import baseline_findings, budget_sentence
from ddxval.compare.outputs.formatting import format_length
from ddxval.mjcf.options import MujocoOptions
from tests.conftest import circle_trajectory, synthetic_item, synthetic_suite


def _step(name: str, shift_m: float, left_m: float) -> BudgetStep:
    return BudgetStep(name, (shift_m, 0.0), (shift_m, 0.0), (left_m, 0.0), left_m, 0.0, 0.0)


def test_a_budget_of_picometres_names_its_steps() -> None:
    # A spin in place: the centre of mass ends 7.744 pm from the reference's, every step far
    # below the 0.1 um that a sentence leaves out elsewhere; the 7.5 pm step explains most of
    # it (1% of the divergence is 0.077 pm: both steps are above that).
    steps = (_step("linear creep", 7.5e-12, 0.244e-12), _step("MuJoCo dt -> 0", 0.2e-12, 0.044e-12))
    budget = Budget("spin_in_place", "check", (7.744e-12, 0.0), steps, 1e-11, 1e-12,
                    circle_trajectory("reference_aligned"))  # fmt: skip
    sentence = budget_sentence(budget)
    assert sentence == ("spin_in_place: of the 7.744 pm, 7.5 pm from linear creep, 0.2 pm "
                        "from MuJoCo dt -> 0; residual 0.044 pm (uncertainty 1 pm): closed.")


def test_a_budget_without_a_shifting_step_says_so() -> None:
    steps = (_step("linear creep", 0.0, 1e-6),)
    budget = Budget("still", "report", (1e-6, 0.0), steps, 1e-6, 0.0, circle_trajectory())
    assert budget_sentence(budget).startswith(
        "still: of the 1 µm, no step shifts it by 10 nm or more; residual 1 µm")


def test_lengths_read_between_1_and_1000_of_their_unit() -> None:
    assert [format_length(v) for v in (2.382, 0.0275, 3.2e-6, 3.3e-9, 7.744e-12, 0.0)] == [
        "2.382 m", "27.5 mm", "3.2 µm", "3.3 nm", "7.744 pm", "0 m"]  # fmt: skip


def test_a_baseline_comparison_names_only_what_differs() -> None:
    # The baseline leaves MuJoCo's options at their defaults; the variant writes them out,
    # changing one (the timestep): only that one is a difference.
    base = synthetic_item("base", 10.0, 15.0, 0.6)
    variant = synthetic_item("variant", 10.0, 15.0, 0.6)
    options = MujocoOptions(timestep_s=MujocoOptions().timestep_s / 2)
    changed = variant.scenario.with_options("mujoco", options).replace(baseline="base")
    variant = dataclasses.replace(variant, scenario=changed)
    (sentence,) = baseline_findings(synthetic_suite([base, variant]))
    assert "(mujoco.timestep_s 0.001 -> 0.0005)" in sentence, sentence
