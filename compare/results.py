"""The typed record of one scenario compared across both simulators."""

from __future__ import annotations

from dataclasses import dataclass, field

from ddxval.scenario import Scenario
from ddxval.trajectory import Trajectory


@dataclass(frozen=True)
class ComparisonResult:
    """Both trajectories of one scenario and how far they diverge.

    Attributes:
        scenario: what was simulated.
        reference: the bond-graph reference's trajectory (at the scenario's tolerances).
        mujoco: the MuJoCo twin's trajectory (at the scenario's timestep).
        metrics: divergence between ``reference`` and ``mujoco`` (``compare.metrics``).
        reference_uncertainty: the same metrics between the reference at its tolerances and at
            looser ones: the reference's own numerical noise.
        mujoco_uncertainty: the same metrics between MuJoCo at dt and at dt/2.
        failures: tolerance checks that failed, one readable line each (empty: all passed).
    """

    scenario: Scenario
    reference: Trajectory
    mujoco: Trajectory
    metrics: dict[str, float]
    reference_uncertainty: dict[str, float] = field(default_factory=dict)
    mujoco_uncertainty: dict[str, float] = field(default_factory=dict)
    failures: list[str] = field(default_factory=list)
