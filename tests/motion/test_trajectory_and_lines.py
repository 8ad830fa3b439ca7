"""Time-parameterised joint trajectories and straight Cartesian lines."""


import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from skills.motion.cartesian import interpolate_poses, straight_line
from skills.motion.trajectory import time_parameterize
from world_model.robot.joint_limits import DEFAULT_LIMITS
from world_model.robot.kinematics import M0609Kinematics

KIN = M0609Kinematics()
HOME = np.deg2rad([0, 0, 90, 0, 90, 0])

joint_vectors = st.lists(st.floats(-2.5, 2.5), min_size=6, max_size=6).map(np.array)


@given(joint_vectors, joint_vectors, st.floats(0.2, 1.0))
def test_two_point_trajectory_within_limits_and_exact_at_ends(a, b, scale):
    traj = time_parameterize([a, b], speed_scale=scale)
    np.testing.assert_allclose(traj.positions[0], a, atol=1e-12)
    np.testing.assert_allclose(traj.positions[-1], b, atol=1e-12)
    np.testing.assert_allclose(traj.velocities[[0, -1]], 0.0, atol=1e-12)
    assert traj.velocity_ratio <= scale + 1e-9
    assert traj.acceleration_ratio <= scale + 1e-9
    # Finite differences of the samples agree with the reported velocities (the profile is what it says).
    fine = time_parameterize([a, b], speed_scale=scale, dt=traj.duration / 400)
    fd = np.gradient(fine.positions, fine.times, axis=0)[1:-1]
    assert np.max(np.abs(fd - fine.velocities[1:-1])) <= 0.01 * np.max(np.abs(fine.velocities)) + 1e-9


def test_the_binding_joint_reaches_its_limit_and_jerk_is_reported():
    a = np.array([-3.0, 0, 0, 0, 0, 0])
    b = np.array([3.0, 0, 0, 0, 0, 0])  # J1 over 344 deg: the velocity limit (150 deg/s) binds
    traj = time_parameterize([a, b])
    assert traj.velocity_ratio == pytest.approx(1.0, abs=0.01)
    assert traj.duration == pytest.approx(1.875 * 6.0 / DEFAULT_LIMITS.velocity[0], rel=1e-6)
    short = time_parameterize([a, a + np.array([0.5, 0, 0, 0, 0, 0])])  # short move: acceleration binds
    assert short.acceleration_ratio == pytest.approx(1.0, abs=0.01) and short.velocity_ratio < 1.0
    jerk_fd = np.max(np.abs(np.diff(traj.accelerations[:, 0]) / np.diff(traj.times)))
    assert traj.peak_jerk >= 0.9 * jerk_fd


def test_multi_waypoint_spline_passes_through_waypoints_within_limits():
    waypoints = np.array([HOME, HOME + 0.3, HOME + np.array([0.5, 0.1, -0.2, 0.4, 0.0, 0.2])])
    traj = time_parameterize(waypoints)
    assert traj.velocity_ratio <= 1.0 + 1e-9 and traj.acceleration_ratio <= 1.0 + 1e-6
    for w in waypoints:
        assert np.min(np.linalg.norm(traj.positions - w, axis=1)) < 0.01


def test_too_few_waypoints_is_an_error():
    with pytest.raises(ValueError, match="two joint waypoints"):
        time_parameterize([HOME])


def test_descent_line_is_straight_and_finely_sampled():
    start = KIN.fk(HOME)
    end = start.copy()
    end[2, 3] -= 0.1
    path = straight_line(KIN, HOME, end)
    assert path.ok, path.reason
    steps = np.linalg.norm(np.diff([p[:3, 3] for p in path.poses], axis=0), axis=1)
    assert steps.max() <= 0.005 + 1e-12
    for pose, q in zip(path.poses, path.joints, strict=True):
        reached = KIN.fk(q)
        assert np.linalg.norm(reached[:3, 3] - pose[:3, 3]) < 1e-6
        xs = reached[:3, 3] - start[:3, 3]
        assert np.linalg.norm(xs[:2]) < 1e-6  # stays on the vertical line


def test_rotation_is_sampled_at_one_degree():
    start = KIN.fk(HOME)
    end = start.copy()
    end[:3, :3] = start[:3, :3] @ np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1.0]])  # 90 deg about the tool z
    poses = interpolate_poses(start, end)
    assert len(poses) == 91


def test_line_out_of_reach_fails_with_a_reason():
    start = KIN.fk(HOME)
    end = start.copy()
    end[0, 3] += 0.8
    path = straight_line(KIN, HOME, end)
    assert not path.ok
    assert "waypoint" in path.reason
