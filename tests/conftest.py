"""Shared test helpers."""

from __future__ import annotations

import dataclasses
import gc
import math
import os
import signal
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

import matplotlib
import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, settings
from threadpoolctl import threadpool_limits

from ddxval.compare.analysis.budget import Budget, BudgetStep, clear_caches, unexplained_settings
from ddxval.compare.cli import GC_THRESHOLDS
from ddxval.compare.inputs.scenario_file import scenario_from_table
from ddxval.compare.pipeline.cache import DIRECTORY_VARIABLE, SIZE_VARIABLE
from ddxval.compare.pipeline.metrics import divergence
from ddxval.compare.pipeline.results import Check, Comparison, Run, ScenarioResult, SuiteResult
from ddxval.compare.pipeline.suite import run_suite
from ddxval.compare.simulators import (
    NO_AUTOLOAD_VARIABLE,
    REFERENCE,
    TWIN,
    register,
    registered,
    registry_kept,
    unregister,
)
from ddxval.reference.simulator import SIMULATOR as REFERENCE_SIMULATOR
from ddxval.scenario import Scenario, paper_scenario
from ddxval.simulator import Convergence, Failure, Simulator
from ddxval.trajectory import Trajectory

# The tests run on the built-in simulators alone, whatever plugins this environment has
# installed (CI installs examples/unicycle): plugin tests load theirs by name. Subprocesses
# (the CLI, Dask workers) inherit it.
os.environ.setdefault(NO_AUTOLOAD_VARIABLE, "1")
# BLAS on one thread, as in the ddxval command (``ddxval.compare.cli.process_settings``): with
# its worker threads, OpenBLAS spins on the cores the simulators need. Processes the tests
# start make their own settings.
threadpool_limits(limits=1, user_api="blas")
gc.set_threshold(*GC_THRESHOLDS)  # Python's collector as in the command, too
registered()  # the built-in simulators loaded once: every test starts from that registry
# Hypothesis' timing checks off for every property (a loaded machine makes an example slow,
# not wrong); the tests' own settings add to these.
settings.register_profile("ddxval", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.load_profile("ddxval")


# -- every test starts from the same process state, and leaves it as it found it -----------


def _handlers() -> dict[int, object]:
    """The Python-level disposition of every signal that has one."""
    found = {}
    for number in signal.valid_signals():
        try:
            handler = signal.getsignal(number)
        except (OSError, ValueError):
            continue
        if handler is not None:  # None: a handler set outside Python, which Python cannot set
            found[number] = handler
    return found


@pytest.fixture(autouse=True)
def signal_state() -> Iterator[None]:
    """Ctrl-C as a process started from a terminal has it: SIGINT raising KeyboardInterrupt and
    not blocked, whatever the test runner inherited (started with ``command &`` in a script,
    it ignores SIGINT; the Ctrl-C tests would then find it ignored, and so would the commands
    they start, which inherit it). Every disposition and the thread's mask are put back after."""
    handlers = _handlers()
    mask = signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        for number, handler in handlers.items():
            if signal.getsignal(number) is not handler:
                signal.signal(number, handler)  # type: ignore[arg-type]
        signal.pthread_sigmask(signal.SIG_SETMASK, mask)


@pytest.fixture(autouse=True)
def process_state(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """The environment, working directory, import path and modules, simulator registry,
    BLAS threads and matplotlib settings put back after each test, whatever it changed (a
    Dask LocalCluster sets OMP_NUM_THREADS, PYTHONHASHSEED... in this process for its workers;
    ``ddxval`` commands run here add to DDXVAL_SIMULATORS; loading a plugin by SPEC puts the
    working directory on the path); no figure left open; the budgets' cached runs forgotten
    (a test may have changed a simulator's code under them)."""
    environment, cwd, path, modules = dict(os.environ), os.getcwd(), sys.path[:], set(sys.modules)
    try:
        with registry_kept(), threadpool_limits(limits=1, user_api="blas"):
            with matplotlib.rc_context():
                yield
    finally:
        for name in set(os.environ) - set(environment):
            del os.environ[name]
        for name, value in environment.items():
            if os.environ.get(name) != value:
                os.environ[name] = value
        os.chdir(cwd)
        sys.path[:] = path
        made_here = Path(tmp_path_factory.getbasetemp())
        for name in set(sys.modules) - modules:  # modules the test wrote (plugins) and imported
            file = getattr(sys.modules[name], "__file__", None) or ""
            if Path(file).is_relative_to(made_here):
                del sys.modules[name]
        if "matplotlib.pyplot" in sys.modules:
            sys.modules["matplotlib.pyplot"].close("all")
        clear_caches()


@pytest.fixture(autouse=True, scope="session")
def session_result_cache(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The result cache of fixtures wider than a test (they are set up before any test's
    own): a temporary directory, never the user's cache."""
    directory = tmp_path_factory.mktemp("session-cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(DIRECTORY_VARIABLE, str(directory))
        patch.delenv(SIZE_VARIABLE, raising=False)
        yield directory


@pytest.fixture(autouse=True)
def own_result_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """Every test's result cache is its own, empty, under its tmp_path (the commands it runs,
    in this process or in processes it starts, inherit it): no test reads or writes the
    user's cache, and none sees another test's entries."""
    directory = tmp_path / "ddxval-cache"
    monkeypatch.setenv(DIRECTORY_VARIABLE, str(directory))
    return directory


def circle_trajectory(
    simulator: str = "synthetic",
    scenario: str = "circle",
    radius_m: float = 0.75,
    speed_m_s: float = 1.0,
    duration_s: float = 10.0,
    n_samples: int = 1001,
    phase_rad: float = 0.0,
) -> Trajectory:
    """A robot driving an anticlockwise circle at constant speed, starting at the origin heading +x.

    Closed form: theta = omega t + phase with omega = v/R, x = R sin(theta) - R sin(phase),
    y = R (cos(phase) - cos(theta)); the wheel speeds are (v -/+ l omega)/r with the paper's
    r = 0.05 m and l = 0.15 m; currents and forces are set to simple constants.
    """
    t = np.linspace(0.0, duration_s, n_samples)
    omega = speed_m_s / radius_m
    theta = omega * t + phase_rad
    ones = np.ones_like(t)
    return Trajectory(
        simulator=simulator,
        scenario=scenario,
        t=t,
        x=radius_m * (np.sin(theta) - np.sin(phase_rad)),
        y=radius_m * (np.cos(phase_rad) - np.cos(theta)),
        theta=theta,
        v=speed_m_s * ones,
        theta_dot=omega * ones,
        w1=(speed_m_s - 0.15 * omega) / 0.05 * ones,
        w2=(speed_m_s + 0.15 * omega) / 0.05 * ones,
        i1=1.0 * ones,
        i2=1.5 * ones,
        F1=0.0 * ones,
        F2=0.0 * ones,
        slip1=0.0 * ones,
        slip2=0.0 * ones,
        N1=24.525 * ones,
        N2=24.525 * ones,
    )


def shifted(trajectory: Trajectory, simulator: str, dx: float, dy: float) -> Trajectory:
    """``trajectory`` moved by (dx, dy) m, as ``simulator``'s."""
    return dataclasses.replace(trajectory, simulator=simulator, x=trajectory.x + dx,
                               y=trajectory.y + dy)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class NoOptions:
    """A simulator without options."""


class Shifted(Simulator):
    """The reference's trajectory moved by a fixed vector: a simulator whose divergence from
    the reference is known exactly."""

    options_type = NoOptions

    def __init__(self, name: str, dx: float, dy: float) -> None:
        self.name, self.label, self.dx, self.dy = name, name.replace("_", " "), dx, dy  # type: ignore[misc]

    def simulate(self, scenario: Scenario) -> Trajectory:
        return shifted(REFERENCE_SIMULATOR.simulate(scenario), self.name, self.dx, self.dy)

    def convergence(self, scenarios: Sequence[Scenario],
                    trajectories: Sequence[Trajectory]) -> list[Convergence | Failure]:  # fmt: skip
        return [Convergence("exact", t, 0.0) for t in trajectories]


@pytest.fixture
def shifted_simulators() -> Iterator[list[Simulator]]:
    """Three registered shifted copies: ``east`` and ``east_again`` 0.8 m east of the
    reference (identical), ``north_east`` a further 14 mm north."""
    made = [Shifted("east", 0.8, 0.0), Shifted("east_again", 0.8, 0.0),
            Shifted("north_east", 0.8, 0.014)]  # fmt: skip
    for simulator in made:
        register(simulator)
    try:
        yield made
    finally:
        for simulator in made:
            unregister(simulator.name)


def synthetic_item(
    name: str,
    left_V: float,
    right_V: float,
    mu: float,
    *,
    paper_figures: tuple[int, ...] = (),
    budget: bool = False,
) -> ScenarioResult:
    """Two circles whose radius and phase differ a little, as a compared scenario: the
    reference's own uncertainty 1e-6 of each metric, MuJoCo's 0.3 of it, so the verdict is
    "unclear" (divergence / larger uncertainty = 3.33) for every metric. With ``budget``, a
    three-step budget whose numbers are chosen by hand (not computed)."""
    scenario = paper_scenario(name, left_V, right_V, mu=mu, duration_s=10.0).replace(
        paper_figures=paper_figures, budget="check" if budget else ""
    )
    radius = 5.0 if left_V == right_V else 0.75 + 0.1 * mu
    reference = circle_trajectory("reference", name, radius_m=radius, n_samples=501)
    reference = dataclasses.replace(reference, F1=mu * 24.5 * np.exp(-reference.t))
    mujoco = circle_trajectory("mujoco", name, radius_m=radius * 1.05, phase_rad=0.02)
    mujoco = dataclasses.replace(mujoco, F1=mu * 23.0 * np.exp(-1.2 * mujoco.t))
    measured = divergence(reference, mujoco)
    runs = {
        "reference": Run("reference", reference, convergence=Convergence("tight", reference, 0.0),
                         uncertainty={k: v * 1e-6 for k, v in measured.values.items()}),
        "mujoco": Run("mujoco", mujoco, convergence=Convergence("richardson", mujoco, 1e-7),
                      uncertainty={k: v * 0.3 for k, v in measured.values.items()}),
    }  # fmt: skip
    item_budget = None
    if budget:
        gap = mujoco.final_position_m - reference.final_position_m
        steps = (
            BudgetStep("linear creep", (0.9 * gap[0], 0.9 * gap[1]), (0.9 * gap[0], 0.9 * gap[1]),
                       (0.1 * gap[0], 0.1 * gap[1]), 0.1, 0.0, 0.01),
            BudgetStep("rolling radius", (0.1 * gap[0], 0.1 * gap[1]),
                       (0.1 * gap[0], 0.1 * gap[1]), (1e-9, 0.0), 1e-9, 0.0, 0.0),
            BudgetStep("MuJoCo dt -> 0", None, (0.0, 0.0), (1e-9, 0.0), 1e-9, 0.0, 0.0),
        )  # fmt: skip
        item_budget = Budget(
            name,
            "check",
            (float(gap[0]), float(gap[1])),
            steps,
            2e-9,
            1e-7,
            dataclasses.replace(mujoco, simulator="reference_aligned"),
        )
    comparison = Comparison("mujoco", measured.values, measured.not_applicable)
    return ScenarioResult(scenario, "reference", runs, {"mujoco": comparison}, item_budget)


def synthetic_suite(items: list[ScenarioResult], checks: list[Check] | None = None) -> SuiteResult:
    """A run of the two built-in simulators over synthetic scenarios."""
    return SuiteResult(items, ["reference", "mujoco"], "reference", {"git commit": "abc123"},
                       checks or [])  # fmt: skip


def closed_budget(scenario: Scenario) -> Budget:
    """The budget of ``scenario`` run on the reference and the MuJoCo twin, held to what a
    ``check`` scenario must give: no setting left unexplained, closed, every prediction holding."""
    assert unexplained_settings(scenario) == ()
    simulators = [registered()[name] for name in (REFERENCE, TWIN)]
    (item,) = run_suite([scenario], simulators=simulators).scenarios
    budget = item.budget
    assert budget is not None and budget.closed, budget.largest_open_cause
    assert all(step.prediction_holds for step in budget.steps)
    return budget


def ramped_turn(folder: Path, robot: str, left: float, right: float, duration_s: float = 10.0,
                budget: str = "check") -> Scenario:
    """A user's robot (``folder``/``robot``.xml) turning on the coulomb reference, its commands
    (in its actuator's units) ramped from 0 to ``left`` and ``right`` over 2 s, as
    ``benchmarks/bench_robot.py`` runs it."""
    ramp = {"type": "ramp", "start": 0.0, "start_s": 0.0, "end_s": 2.0}
    table = {"name": "turn", "duration_s": duration_s, "robot": f"{robot}.xml", "budget": budget,
             "reference": {"contact_law": "coulomb"}, "left_command": ramp | {"end": left},
             "right_command": ramp | {"end": right}}  # fmt: skip
    return scenario_from_table("test", table, folder)


def heading_frame(model: mujoco.MjModel, data: mujoco.MjData,
                  body: str) -> tuple[np.ndarray, int]:  # fmt: skip
    """The world -> heading frame rotation of a MuJoCo body (its yaw alone, z up: its pitch
    and roll would tilt the floor's normal force into its axes) and the body's id."""
    index = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    rotation = data.xmat[index].reshape(3, 3)
    heading = math.atan2(rotation[1, 0], rotation[0, 0])
    c, s = math.cos(heading), math.sin(heading)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]), index
