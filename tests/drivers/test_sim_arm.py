"""The simulated arm: joint state, joint trajectories within limits, Cartesian lines, stop, status."""

import numpy as np
import pytest

from drivers.interfaces import DriverError, IKError, JointTrajectory, MotionStatus
from drivers.sim import HOME_JOINTS
from drivers.sim.m0609_model import JOINT_LIMITS, VELOCITY_LIMITS
from world_model.robot.kinematics import M0609Kinematics


def _move(q0, q1, duration):
    tau = np.linspace(0.0, 1.0, 30)
    s = (1 - np.cos(np.pi * tau)) / 2
    return JointTrajectory(tau * duration, q0 + s[:, None] * (q1 - q0))


def test_joint_state_starts_at_home_and_at_rest(sim):
    assert sim.arm.joint_names == ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
    assert np.allclose(sim.arm.joint_positions(), HOME_JOINTS, atol=1e-3)
    assert np.max(np.abs(sim.arm.joint_velocities())) < 1e-2
    assert sim.arm.status() == MotionStatus.IDLE


def test_move_joint_follows_the_trajectory_and_settles_at_its_goal(sim, run_until):
    q0 = sim.arm.joint_positions()
    q1 = q0 + np.array([0.4, 0.2, -0.3, 0.3, 0.2, -0.5])
    traj = _move(q0, q1, 1.5)
    sim.arm.move_joint(traj)
    assert sim.arm.status() == MotionStatus.MOVING
    worst = 0.0
    while sim.clock.now() < 1.4:
        sim.step(0.01)
        worst = max(worst, float(np.max(np.abs(sim.arm.joint_positions() - traj.sample(sim.clock.now())))))
    assert worst < 0.03  # tracking error while moving (rad)
    assert run_until(sim, lambda: sim.arm.status() != MotionStatus.MOVING, 2.0)
    assert sim.arm.status() == MotionStatus.DONE
    assert np.allclose(sim.arm.joint_positions(), q1, atol=5e-4)


@pytest.mark.parametrize("problem", ["limit", "velocity", "start", "dof"])
def test_move_joint_refuses_bad_trajectories(sim, problem):
    q0 = sim.arm.joint_positions()
    if problem == "limit":
        q1 = q0.copy()
        q1[2] = JOINT_LIMITS[2] + 0.05
        traj = _move(q0, q1, 5.0)
    elif problem == "velocity":
        traj = _move(q0, q0 + np.array([0, 0, 0, 0, 0, 1.0]), 0.1)
    elif problem == "start":
        traj = _move(q0 + 0.2, q0, 2.0)
    else:
        traj = JointTrajectory(np.array([0.0, 1.0]), np.zeros((2, 5)))
    with pytest.raises(DriverError):
        sim.arm.move_joint(traj)
    assert sim.arm.status() == MotionStatus.IDLE


def test_velocity_limits_are_the_hardware_ones():
    assert np.allclose(np.rad2deg(VELOCITY_LIMITS), [150, 150, 180, 225, 225, 225], atol=0.1)


def test_tcp_matches_the_world_models_kinematics(sim):
    kin = M0609Kinematics()
    rng = np.random.default_rng(0)
    for _ in range(5):
        q = HOME_JOINTS + rng.uniform(-0.6, 0.6, 6)
        sim.world.data.qpos[sim.world.arm_qpos_adr] = q
        assert np.allclose(sim.arm.tcp_pose(), kin.fk(q), atol=1e-6)


def test_move_line_keeps_the_tcp_on_the_straight_segment(sim):
    start = sim.arm.tcp_pose()
    goal = start.copy()
    goal[:3, 3] += [0.05, -0.08, -0.10]
    sim.arm.move_line([goal], 0.1)
    off_line = 0.0
    direction = (goal[:3, 3] - start[:3, 3]) / np.linalg.norm(goal[:3, 3] - start[:3, 3])
    while sim.arm.status() == MotionStatus.MOVING and sim.clock.now() < 5.0:
        sim.step(0.01)
        p = sim.arm.tcp_pose()[:3, 3] - start[:3, 3]
        off_line = max(off_line, float(np.linalg.norm(p - (p @ direction) * direction)))
    assert sim.arm.status() == MotionStatus.DONE
    assert np.linalg.norm(sim.arm.tcp_pose()[:3, 3] - goal[:3, 3]) < 3e-4
    assert off_line < 1e-3


def test_move_line_reports_unreachable_targets(sim):
    far = sim.arm.tcp_pose()
    far[:3, 3] = [1.5, 0.0, 0.3]
    with pytest.raises(IKError):
        sim.arm.move_line([far], 0.1)


def test_a_halted_motion_stops_the_arm(sim, run_until):
    q0 = sim.arm.joint_positions()
    q1 = q0 + np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    sim.arm.move_joint(_move(q0, q1, 2.0))
    run_until(sim, lambda: False, 0.8)
    moving_speed = abs(sim.arm.joint_velocities()[0])
    sim.arm.stop()
    assert sim.arm.status() == MotionStatus.STOPPED
    stopped_at = sim.arm.joint_positions()[0]
    run_until(sim, lambda: False, 1.5)
    assert moving_speed > 0.3
    assert abs(sim.arm.joint_velocities()[0]) < 1e-3
    assert abs(sim.arm.joint_positions()[0] - stopped_at) < 0.02  # braked within a couple of degrees
    assert abs(sim.arm.joint_positions()[0] - q1[0]) > 0.3  # and never reached the goal
    assert sim.arm.status() == MotionStatus.STOPPED


def test_a_motion_that_cannot_reach_its_goal_fails_with_a_reason(sim, run_until):
    """Driving the fingers into the table: the servos cannot settle, so the motion ends FAILED."""
    q0 = sim.arm.joint_positions()
    q1 = q0 + np.array([0.0, 0.8, 0.0, 0.0, 0.0, 0.0])  # would put the TCP 6 cm below the table top
    sim.arm.move_joint(_move(q0, q1, 1.0))
    assert run_until(sim, lambda: sim.arm.status() != MotionStatus.MOVING, 5.0)
    assert sim.arm.status() == MotionStatus.FAILED
    assert "did not settle" in sim.arm.last_error
    assert sim.ground_truth().tcp_pose[2, 3] > sim.ground_truth().table_z  # the fingertips stand on the table
