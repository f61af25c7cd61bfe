"""The step loop and the rollout batch give identical numbers, on MuJoCo's conventions."""

from __future__ import annotations

import importlib

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from ddxval import SERIES, Failure, ParameterError, SimulationError, Trajectory, paper_scenario
from ddxval.mjcf import mujoco_options, prepare, simulate, simulate_batch
from ddxval.mjcf.options import MujocoOptions
from ddxval.reference.options import ReferenceOptions
from ddxval.voltage import Sine, Step

SLALOM = paper_scenario("slalom", 0.0, 0.0, duration_s=3.0).replace(
    left_voltage=Sine(10.0, 3.0, 0.5), right_voltage=Sine(10.0, 3.0, 0.5, phase_rad=np.pi)
)


def _assert_identical(a: Trajectory, b: Trajectory) -> None:
    for name in SERIES:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.extras.keys() == b.extras.keys()
    for name in a.extras:
        np.testing.assert_array_equal(a.extras[name], b.extras[name], err_msg=name)


def test_step_loop_and_batch_agree_bit_for_bit_across_mu_timestep_and_variant() -> None:
    scenarios = [
        SLALOM,
        SLALOM.replace(name="icy", parameters=SLALOM.parameters.replace(friction_coefficient=0.05)),
        SLALOM.replace(name="fine").with_options("mujoco", MujocoOptions(timestep_s=0.0005)),
        SLALOM.replace(name="free").with_options(
            "mujoco", MujocoOptions(variant="free", casters=1)
        ),
        paper_scenario("reverse", 0.0, 0.0, duration_s=2.0).replace(
            left_voltage=Step(10.0, -10.0, 1.0), right_voltage=Step(10.0, -10.0, 1.0)
        ),
    ]
    batch = simulate_batch(scenarios, nthread=2)
    for scenario, batched in zip(scenarios, batch, strict=True):
        assert isinstance(batched, Trajectory)
        looped = simulate(scenario)
        assert batched.scenario == scenario.name
        assert looped.info["path"] == "step" and batched.info["path"] == "rollout"
        _assert_identical(looped, batched)


def test_sampling_follows_rollout_row_conventions() -> None:
    # A bare rollout from the same initial state with the same zero-order-hold controls:
    # row j is the state after step j + 1 (t = (j + 1) dt), the initial state is not a row.
    scenario = SLALOM.replace(duration_s=0.5, sample_period_s=0.05)
    model, initial = prepare(scenario.parameters, mujoco_options(scenario))
    step_times = np.arange(501) * 0.001  # 500 steps to 0.5 s, one more for the last sensors
    controls = np.stack([SLALOM.left_voltage(step_times), SLALOM.right_voltage(step_times)], 1)
    state, _ = rollout.rollout(model, mujoco.MjData(model), initial, controls[None])
    trajectory = simulate(scenario)
    np.testing.assert_allclose(trajectory.t, np.arange(11) * 0.05, atol=1e-15)
    assert trajectory.w1[0] == initial[1 + model.nq + model.joint("wheel_left").dofadr[0]]
    qvel_row = state[0, 49::50, 1 + model.nq : 1 + model.nq + model.nv]  # t = 0.05, 0.10, ...
    np.testing.assert_array_equal(
        trajectory.w1[1:], qvel_row[:, model.joint("wheel_left").dofadr[0]]
    )
    np.testing.assert_array_equal(trajectory.i2[1:], state[0, 49::50, -1])  # act of motor 2


def test_initial_state_is_at_rest_with_the_weight_on_the_wheels() -> None:
    trajectory = simulate(paper_scenario("rest", 0.0, 0.0, duration_s=0.1))
    # Zero volts, settled: no motion, no current; each wheel carries m g / 2 = 24.525 N.
    for name in ("x", "y", "theta", "v", "w1", "w2", "i1", "i2", "F1", "F2"):
        np.testing.assert_allclose(getattr(trajectory, name), 0.0, atol=1e-9, err_msg=name)
    np.testing.assert_allclose(trajectory.N1, 24.525, rtol=1e-6)
    np.testing.assert_allclose(trajectory.N2, 24.525, rtol=1e-6)


def test_sample_times_must_be_whole_timesteps() -> None:
    scenario = paper_scenario("odd", 10.0, 10.0, duration_s=1.0).replace(sample_period_s=0.0105)
    with pytest.raises(ParameterError, match="timestep_s"):
        simulate(scenario)
    with pytest.raises(ParameterError, match="timestep_s"):
        simulate(paper_scenario("ok", 10.0, 10.0, duration_s=1.0), timestep_s=0.003)


def test_divergence_is_an_error_in_the_loop_and_a_recorded_failure_in_the_batch() -> None:
    # 9e9 V: the wheels reach ~1e10 rad/s, beyond MuJoCo's mjMAXVAL, within about 2 s.
    scenario = paper_scenario("runaway", 9e9, 9e9, duration_s=4.0)
    with pytest.raises(SimulationError) as looped:
        simulate(scenario)
    calm, batched = simulate_batch([paper_scenario("calm", 1.0, 1.0, duration_s=4.0), scenario])
    assert 0.5 < looped.value.time_s < 4.0
    assert isinstance(calm, Trajectory) and calm.t[-1] == 4.0  # the other scenario is unharmed
    assert isinstance(batched, Failure)
    assert batched.time_s == looped.value.time_s and batched.scenario == "runaway"
    assert "runaway" in batched.message and "mjWARN" in batched.message


def test_scenarios_the_twin_cannot_tell_apart_share_one_rollout(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # The same robot, MuJoCo options, voltages and samples under another name and another
    # reference contact law: the twin sees the same inputs, so one rollout serves both, and
    # its numbers are the step loop's for each (MuJoCo is deterministic). A changed friction
    # coefficient is a different model and gets its own rollout; so does a repeated failure,
    # whose message must name its own scenario.
    module = importlib.import_module("ddxval.mjcf.simulate")
    calls: list[str] = []
    original = module._rollout_one
    monkeypatch.setattr(module, "_rollout_one", lambda plan: calls.append(plan.scenario.name)
                        or original(plan))  # fmt: skip
    other_law = SLALOM.replace(name="slalom_rigid").with_options(
        "reference", ReferenceOptions(contact_law="rigid")
    )
    icy_robot = SLALOM.parameters.replace(friction_coefficient=0.05)
    icy = SLALOM.replace(name="icy", parameters=icy_robot)
    runaway = paper_scenario("runaway", 9e9, 9e9, duration_s=4.0)
    batch = simulate_batch([SLALOM, other_law, icy, runaway, runaway.replace(name="runaway2")])
    assert sorted(calls) == ["icy", "runaway", "runaway2", "slalom"]
    first, second, third, failed, failed_again = batch
    assert isinstance(second, Trajectory) and second.scenario == "slalom_rigid"
    assert second.info["rollout_of"] == "slalom"
    _assert_identical(simulate(other_law), second)
    assert isinstance(first, Trajectory) and isinstance(third, Trajectory)
    assert not np.array_equal(first.x, third.x)
    assert isinstance(failed, Failure) and isinstance(failed_again, Failure)
    assert "runaway2" in failed_again.message and failed_again.scenario == "runaway2"


def test_batch_rejects_a_bad_thread_count() -> None:
    with pytest.raises(ParameterError, match="nthread"):
        simulate_batch([SLALOM], nthread=0)


def test_contact_forces_describe_the_sampled_state_not_the_one_before() -> None:
    # MuJoCo's sensors are computed at the start of a step; the readout must pair each state
    # with the sensors of that same state. Check against an independent mj_forward at a sample
    # taken mid-acceleration, where F1 changes by 0.25% per step (tolerance here: 0.01%).
    scenario = SLALOM.replace(duration_s=0.5)
    trajectory = simulate(scenario)
    model, initial = prepare(scenario.parameters, mujoco_options(scenario))
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, initial, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    k = 30  # t = 0.3 s
    for j in range(300):
        data.ctrl[:] = [SLALOM.left_voltage(j * 0.001), SLALOM.right_voltage(j * 0.001)]
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    wheel = model.geom("wheel_left").id
    force = np.zeros(6)
    wheel_contacts = [i for i, c in enumerate(data.contact) if wheel in (c.geom1, c.geom2)]
    assert len(wheel_contacts) == 1  # a sphere wheel touches the floor at one point
    (index,) = wheel_contacts
    contact = data.contact[index]
    mujoco.mj_contactForce(model, data, index, force)
    world = contact.frame.reshape(3, 3).T @ force[:3]  # contact frame -> world
    sign = 1.0 if contact.geom2 == wheel else -1.0  # force on geom2, from geom1
    heading = np.array([np.cos(trajectory.theta[k]), np.sin(trajectory.theta[k]), 0.0])
    assert trajectory.N1[k] == pytest.approx(sign * world[2], rel=1e-6)
    assert trajectory.F1[k] == pytest.approx(sign * world @ heading, rel=1e-4)
    assert trajectory.t[k] == pytest.approx(0.3)
