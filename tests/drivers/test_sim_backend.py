"""The backend: the clock advances only when stepped, determinism, ground truth."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from drivers.interfaces import JointTrajectory
from drivers.sim import make_sim
from world_model.puzzle.pieces import PIECE_LETTERS


def test_sim_clock_advances_only_when_stepped(sim):
    t0 = sim.clock.now()
    q0 = sim.world.data.qpos.copy()
    sim.camera.capture()
    sim.ground_truth()
    assert sim.clock.now() == t0 and np.array_equal(sim.world.data.qpos, q0)
    sim.step(0.25)
    assert sim.clock.now() == pytest.approx(t0 + 0.25)
    assert sim.world.time == pytest.approx(0.25, abs=sim.timestep)
    assert sim.world.time <= sim.clock.now() + 1e-12


def test_steps_that_are_not_multiples_of_the_timestep_keep_physics_with_the_clock(sim):
    for _ in range(37):
        sim.step(0.0033)
    assert abs(sim.world.time - sim.clock.now()) < sim.timestep


def _trajectory_of_states(seed: int) -> np.ndarray:
    sim = make_sim(seed=seed)
    q0 = sim.arm.joint_positions()
    q1 = q0 + np.array([0.3, 0.2, -0.2, 0.4, 0.3, 0.6])
    sim.arm.move_joint(JointTrajectory(np.array([0.0, 1.0]), np.stack([q0, q1])))
    sim.gripper.grip(0.03, 15.0)
    states = []
    for _ in range(40):
        sim.step(0.025)
        states.append(sim.world.data.qpos.copy())
    frame = sim.camera.capture()
    states.append(np.full_like(states[0], float(frame.depth.sum())))
    sim.close()
    return np.array(states)


def test_same_seed_gives_the_same_trajectory_of_states():
    a, b = _trajectory_of_states(9), _trajectory_of_states(9)
    assert np.array_equal(a, b)
    assert not np.array_equal(a, _trajectory_of_states(10))


def test_ground_truth_reports_pieces_contacts_and_robot(sim):
    gt = sim.ground_truth()
    assert set(gt.piece_poses) == set(PIECE_LETTERS)
    for pose in gt.piece_poses.values():
        assert pose.shape == (4, 4) and np.allclose(pose[:3, :3] @ pose[:3, :3].T, np.eye(3), atol=1e-9)
    assert {("piece_" + k, "world") for k in PIECE_LETTERS} <= set(gt.contacts)
    assert gt.held_pieces == ()
    assert np.allclose(gt.joint_positions, sim.arm.joint_positions())
    assert gt.gripper_width == pytest.approx(sim.gripper.width())


def test_disturb_piece_moves_it_and_it_settles(sim):
    before = sim.ground_truth().piece_poses["T"]
    sim.disturb_piece("T", (0.02, -0.01, 0.0), yaw=0.3)
    for _ in range(50):
        sim.step(0.01)
    after = sim.ground_truth()
    assert np.allclose(after.piece_poses["T"][:2, 3] - before[:2, 3], [0.02, -0.01], atol=2e-3)
    turn = Rotation.from_matrix(after.piece_poses["T"][:3, :3] @ before[:3, :3].T).as_rotvec()
    assert np.allclose(turn, [0.0, 0.0, 0.3], atol=0.02)
    assert after.piece_speeds["T"] < 1e-3
