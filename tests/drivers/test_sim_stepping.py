"""Batched stepping: controllers asked once per span give exactly the states of asking them before every step."""

import mujoco
import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from drivers.interfaces import JointTrajectory, MotionStatus
from drivers.sim import make_sim
from drivers.sim.arm import ServoTrack
from drivers.sim.m0609_model import VELOCITY_FEEDFORWARD


def _scenario(step_physics) -> tuple[np.ndarray, list[str]]:
    """A move, a grip mid-move and a stop, with physics advanced by `step_physics(backend, seconds)`."""
    sim = make_sim(seed=4)
    q0 = sim.arm.joint_positions()
    sim.arm.move_joint(JointTrajectory(np.array([0.0, 0.4, 0.9]), np.stack([q0, q0 + 0.1, q0 + 0.2])))
    states, statuses = [], []
    for k in range(60):
        if k == 20:
            sim.gripper.grip(0.03, 15.0)
        if k == 45:
            sim.arm.stop()
        step_physics(sim, 0.02)
        states.append(np.concatenate([sim.world.data.qpos, sim.world.data.ctrl]))
        statuses.append(sim.arm.status().value + sim.gripper.status().value)
    sim.close()
    return np.array(states), statuses


def _one_step_at_a_time(sim, seconds: float) -> None:
    for _ in range(int(round(seconds / sim.timestep))):
        sim.world.step(1)
    sim.clock.advance(seconds)


def test_spans_of_steps_give_exactly_the_states_of_single_steps():
    batched, batched_status = _scenario(lambda sim, dt: sim.step(dt))
    single, single_status = _scenario(_one_step_at_a_time)
    assert np.array_equal(batched, single)
    assert batched_status == single_status
    assert "done" in "".join(batched_status) or "stopped" in "".join(batched_status)


def test_step_times_accumulate_as_mujoco_advances_time(sim):
    times = sim.world.step_times(7)
    seen = []
    for _ in range(7):
        seen.append(sim.world.data.time)
        mujoco.mj_step(sim.world.model, sim.world.data)
    assert times.tolist() == seen


def test_an_idle_cell_runs_in_spans_of_the_force_law_period(sim, monkeypatch):
    calls = []
    real = mujoco.mj_step

    def counting(m, d, nstep=1):
        calls.append(nstep)
        real(m, d, nstep)

    monkeypatch.setattr(mujoco, "mj_step", counting)
    sim.step(0.1)
    assert sum(calls) == 50 and max(calls) == 5  # 10 ms gripper control period / 2 ms steps
    assert sim.arm.status() == MotionStatus.IDLE


@given(st.lists(st.floats(0.001, 0.5), min_size=1, max_size=6), st.integers(0, 2**31 - 1),
       st.floats(0.0, 0.3))
def test_servo_track_rows_equal_the_trajectory_samples_bit_for_bit(gaps, seed, start):
    rng = np.random.default_rng(seed)
    times = start + np.cumsum([0.0, *gaps])
    traj = JointTrajectory(times, rng.uniform(-2.0, 2.0, (len(times), 6)))
    elapsed = np.cumsum(np.full(400, 0.002)) - 0.004
    elapsed = elapsed[elapsed < traj.duration]
    if len(elapsed) == 0:
        return
    rows = ServoTrack.of(traj).targets(elapsed)
    expected = np.array([traj.sample(e) + VELOCITY_FEEDFORWARD * traj.sample_velocity(e) for e in elapsed])
    assert np.array_equal(rows, expected)
