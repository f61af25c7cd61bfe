"""Run scenarios on both simulators and compare them: the suite's one pipeline.

scenario -> (bgmodel reference, MuJoCo twin) -> Trajectories -> metrics (+ each simulator's own
numerical uncertainty) -> ComparisonResult. Logging and reporting consume the results.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

import mjcf
from bgmodel.robot import simulate_reference
from compare.metrics import divergence
from compare.results import ComparisonResult
from compare.tolerances import Tolerances
from ddxval.scenario import Scenario
from ddxval.trajectory import Trajectory

LOOSE_RTOL_FACTOR = 100.0
"""The reference's uncertainty is estimated against a solve at rtol (and atol) x this factor."""

Simulator = Callable[[Scenario], Trajectory]
Progress = Callable[[str], None]


def reference_at_loose_tolerance(scenario: Scenario) -> Trajectory:
    """The reference re-run with rtol and atol loosened by ``LOOSE_RTOL_FACTOR``."""
    options = scenario.reference
    loose = replace(
        options, rtol=options.rtol * LOOSE_RTOL_FACTOR, atol=options.atol * LOOSE_RTOL_FACTOR
    )
    return simulate_reference(scenario.replace(reference=loose))


def half_timestep(scenario: Scenario) -> Scenario:
    """The scenario with MuJoCo's timestep halved."""
    return scenario.replace(
        mujoco=replace(scenario.mujoco, timestep_s=scenario.mujoco.timestep_s / 2)
    )


def mujoco_at_half_timestep(scenario: Scenario) -> Trajectory:
    """The MuJoCo twin re-run at half its timestep."""
    return mjcf.simulate(half_timestep(scenario))


def compare_scenario(
    scenario: Scenario,
    *,
    tolerances: Tolerances | None = None,
    reference: Simulator = simulate_reference,
    mujoco: Simulator = mjcf.simulate,
    mujoco_fine: Simulator = mujoco_at_half_timestep,
    uncertainty: bool = True,
) -> ComparisonResult:
    """Simulate ``scenario`` on both simulators and measure their divergence.

    ``reference`` and ``mujoco`` can be swapped for other simulators (tests use a deliberately
    broken one). With ``uncertainty``, each simulator is run a second time (reference at looser
    tolerances, MuJoCo at dt/2 through ``mujoco_fine``) and the same metrics between its two runs
    are recorded.
    """
    half_axle = scenario.parameters.half_axle_m
    ref = reference(scenario)
    muj = mujoco(scenario)
    metrics = divergence(ref, muj, half_axle_m=half_axle)
    ref_noise: dict[str, float] = {}
    muj_noise: dict[str, float] = {}
    if uncertainty:
        ref_noise = divergence(ref, reference_at_loose_tolerance(scenario), half_axle_m=half_axle)
        muj_noise = divergence(muj, mujoco_fine(scenario), half_axle_m=half_axle)
    failures = tolerances.check(scenario.name, metrics) if tolerances else []
    return ComparisonResult(scenario, ref, muj, metrics, ref_noise, muj_noise, failures)


def run_suite(
    scenarios: Sequence[Scenario],
    *,
    tolerances: Tolerances | None = None,
    progress: Progress | None = None,
    uncertainty: bool = True,
) -> list[ComparisonResult]:
    """``compare_scenario`` for each scenario, reporting progress one line per scenario.

    The MuJoCo runs go first, all at once on ``mujoco.rollout`` threads (``mjcf.simulate_batch``,
    the same numbers as the step loop); then each scenario's reference runs and metrics.
    """
    if progress:
        runs = "at dt and dt/2" if uncertainty else "at dt"
        progress(f"MuJoCo: {len(scenarios)} scenarios {runs}, batched on rollout threads")
    twins = mjcf.simulate_batch(scenarios)
    fine = [half_timestep(s) for s in scenarios] if uncertainty else []
    fine_twins = mjcf.simulate_batch(fine) if uncertainty else []
    results = []
    for index, scenario in enumerate(scenarios, start=1):
        result = compare_scenario(
            scenario,
            tolerances=tolerances,
            mujoco=_computed(twins[index - 1]),
            mujoco_fine=_computed(fine_twins[index - 1])
            if uncertainty
            else mujoco_at_half_timestep,
            uncertainty=uncertainty,
        )
        if progress:
            status = "ok" if not result.failures else f"FAILED ({len(result.failures)})"
            progress(
                f"[{index}/{len(scenarios)}] {scenario.name}: final position error "
                f"{result.metrics['position_error_final_m'] * 1000:.2f} mm, {status}"
            )
        results.append(result)
    return results


def _computed(trajectory: Trajectory) -> Simulator:
    """A stand-in simulator returning a trajectory already computed (by a batched run)."""
    return lambda _scenario: trajectory


def findings(results: Sequence[ComparisonResult]) -> list[str]:
    """Sentences worth reporting, computed from the results (only those the suite supports)."""
    named = {r.scenario.name: r for r in results}
    sentences = []
    key = "position_error_final_m"
    for name, result in named.items():
        if not name.startswith("paper_"):
            continue
        twin = named.get("coulomb_" + name.removeprefix("paper_"))
        if twin is None or result.metrics[key] <= 0:
            continue
        share = 1.0 - twin.metrics[key] / result.metrics[key]
        sentences.append(
            f"{name}: the contact law accounts for {share:.1%} of the final position divergence "
            f"({result.metrics[key] * 1000:.1f} mm with the paper law, "
            f"{twin.metrics[key] * 1000:.2f} mm with the matched coulomb law)."
        )
    for prefix in ("paper_10_15", "coulomb_10_15"):
        group = [r for n, r in named.items() if n == prefix or n.startswith(prefix + "_mu")]
        if len(group) < 2:
            continue
        mus = sorted(r.scenario.friction_coefficient for r in group)
        for simulator in ("mujoco", "reference"):
            spread = max(
                divergence(getattr(a, simulator), getattr(b, simulator))["position_error_max_m"]
                for a in group
                for b in group
                if a is not b
            )
            noise = max(
                (getattr(r, f"{simulator}_uncertainty").get("position_error_max_m", np.nan)
                 for r in group),
                default=np.nan,
            )  # fmt: skip
            label = "MuJoCo" if simulator == "mujoco" else "the reference"
            sentences.append(
                f"{prefix}, mu = {mus[0]:g} to {mus[-1]:g}: changing mu moves {label}'s "
                f"trajectory by at most {spread * 1000:.3g} mm (its own numerical uncertainty: "
                f"{noise * 1000:.3g} mm)."
            )
    planar = named.get("coulomb_10_15")
    for name, result in named.items():
        if planar is None or not name.startswith(("free_", "rigid_")):
            continue
        sentences.append(
            f"{name}: final position divergence {result.metrics[key] * 1000:.1f} mm, against "
            f"{planar.metrics[key] * 1000:.1f} mm for the planar twin with the coulomb law "
            "(coulomb_10_15): the cost of this change of assumption."
        )
    matched = [r for n, r in named.items() if n.startswith("coulomb_")]
    if matched and all("rolling_radius1_m" in r.mujoco.extras for r in matched):
        radius = matched[0].scenario.parameters.wheel_radius_m
        sink = np.mean([np.mean(r.mujoco.extras["sink1_m"]) for r in matched])
        shortening = np.mean([1 - np.mean(r.mujoco.extras["rolling_radius1_m"]) / radius
                              for r in matched])  # fmt: skip
        drifts = [r.metrics["drift_per_path_length"] for r in matched]
        sentences.append(
            f"Matched physics ({len(matched)} coulomb cases): MuJoCo's soft contact sinks each "
            f"wheel {sink * 1000:.3f} mm, so it rolls on r - sink/2, {shortening:.3%} short of r; "
            f"the remaining drift, {min(drifts):.3%} to {max(drifts):.3%} of path length, is of "
            "that size."
        )
    sentences += [s for r in results for s in _contact_findings(r)]
    return sentences


def _contact_findings(result: ComparisonResult) -> list[str]:
    """Contact effects in one scenario: side-slip beyond friction, wheel hop."""
    name = result.scenario.name
    muj = result.mujoco
    sentences = []
    parameters = result.scenario.parameters
    # The paper's model forbids side-slip (y_b' = 0) with whatever lateral force it takes; a
    # circle needs the centripetal force m v theta_dot, friction gives at most mu m g.
    ref = result.reference
    centripetal = parameters.mass_kg * np.max(np.abs(ref.v * ref.theta_dot))
    available = parameters.friction_coefficient * parameters.mass_kg * parameters.gravity_m_s2
    if centripetal > available:
        sentences.append(
            f"{name}: the reference's path needs up to {centripetal:.2f} N of centripetal force "
            f"(m v theta_dot) but friction provides at most mu m g = {available:.2f} N; the "
            "paper's no-side-slip constraint supplies it anyway, MuJoCo's robot slides outwards: a "
            "model-form divergence of the reference, not of the twin."
        )
    nominal = parameters.wheel_normal_load_N
    lifted = np.mean(np.minimum(muj.N1, muj.N2) < 0.1 * nominal)
    if lifted > 0.01:
        sentences.append(
            f"{name}: while its wheels slide, MuJoCo's soft contact pushes them off the floor: a "
            f"wheel's normal load is below 10% of m g / 2 in {lifted:.0%} of the samples (the "
            "reference keeps N = m g / 2 throughout)."
        )
    return sentences
