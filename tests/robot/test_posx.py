"""Doosan posx <-> SI pose conversions and the canonical, continuous A/C choice at B = 0 and 180 deg."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from world_model.robot.posx import (
    matrix_from_zyz,
    pose_from_posx,
    posx_from_pose,
    posx_path,
    rot_z,
    zyz_from_matrix,
)

angles = st.floats(-179.0, 179.0)


@given(st.floats(-800, 800), st.floats(-800, 800), st.floats(0, 900), angles, st.floats(0.5, 179.5), angles)
def test_posx_round_trip(x, y, z, a, b, c):
    posx = np.array([x, y, z, a, b, c])
    pose = pose_from_posx(posx)
    back = posx_from_pose(pose)
    np.testing.assert_allclose(back[:3], posx[:3], atol=1e-9)
    np.testing.assert_allclose(pose_from_posx(back), pose, atol=1e-9)
    np.testing.assert_allclose(back[3:], posx[3:], atol=1e-6)


def test_home_flange_is_b_180():
    pose = np.eye(4)
    pose[:3, :3] = np.diag([-1.0, 1.0, -1.0])
    pose[:3, 3] = [0.368, 0.0062, 0.4245]
    np.testing.assert_allclose(posx_from_pose(pose), [368.0, 6.2, 424.5, 0.0, 180.0, 0.0], atol=1e-9)


def test_intrinsic_zyz_matches_doosan_example():
    # dsr_tests: fkin([30, 0, 90, 0, 90, 0]) on an m1013 gave [.., 75, 180, 45]; A - C = 30 deg is the yaw.
    r = matrix_from_zyz(*np.deg2rad([75.0, 180.0, 45.0]))
    yaw = np.rad2deg(zyz_from_matrix(r))
    assert yaw[1] == 180.0
    assert np.isclose(yaw[0] - yaw[2], 30.0)


@given(st.floats(-170, 170), st.floats(-170, 170), st.sampled_from([0.0, 180.0]))
def test_singular_b_keeps_previous_a_and_is_exact(a_prev, yaw, b):
    # A top-down (B = 180) or straight-up (B = 0) pose: only A -/+ C is defined.
    flip = np.diag([-1.0, 1.0, -1.0]) if b == 180.0 else np.eye(3)
    r = rot_z(np.deg2rad(yaw)) @ flip
    prev = np.deg2rad([a_prev, b, 0.0])
    a, bb, c = zyz_from_matrix(r, tuple(prev))
    assert np.isclose(a, prev[0])
    np.testing.assert_allclose(matrix_from_zyz(a, bb, c), r, atol=1e-9)


def test_top_down_yaw_sweep_is_continuous():
    # Yaw the tool through 720 deg, top-down: A stays put, C moves in the yaw's small steps, never a jump.
    poses = []
    for yaw in np.linspace(0, 720, 145):
        pose = np.eye(4)
        pose[:3, :3] = rot_z(np.deg2rad(yaw)) @ np.diag([-1.0, 1.0, -1.0])
        poses.append(pose)
    path = np.array(posx_path(poses, start_posx=[0, 0, 0, 10.0, 180.0, 0.0]))
    assert np.all(path[:, 3] == 10.0)
    steps = np.abs(np.diff(path[:, 3:], axis=0))
    assert steps.max() <= 5.0 + 1e-9


def test_tilt_through_b_zero_is_continuous():
    # Tool tilts from +2 to -2 deg about y through B = 0: with continuity, B changes sign, A/C do not jump.
    poses = []
    for tilt in np.linspace(2.0, -2.0, 41):
        pose = np.eye(4)
        pose[:3, :3] = matrix_from_zyz(np.deg2rad(30.0), np.deg2rad(tilt), np.deg2rad(-10.0))
        poses.append(pose)
    path = np.array(posx_path(poses))
    for pose, posx in zip(poses, path, strict=True):
        np.testing.assert_allclose(pose_from_posx(posx)[:3, :3], pose[:3, :3], atol=1e-9)
    assert np.abs(np.diff(path[:, 3:], axis=0)).max() < 0.2
    assert path[-1, 4] < 0


def test_near_singular_values_stay_continuous():
    # B = 180 - 1e-7 deg: A and C are still defined individually; the chosen pair stays near the previous one.
    r = matrix_from_zyz(np.deg2rad(40.0), np.deg2rad(180.0 - 1e-7), np.deg2rad(5.0))
    prev = tuple(np.deg2rad([40.0, 180.0, 5.0]))
    a, b, c = zyz_from_matrix(r, prev)
    np.testing.assert_allclose(matrix_from_zyz(a, b, c), r, atol=1e-9)
    assert abs(np.rad2deg(a) - 40.0) < 1.0 and abs(np.rad2deg(c) - 5.0) < 1.0


def test_bad_posx_shape_is_a_clear_error():
    import pytest

    with pytest.raises(ValueError, match="6 numbers"):
        pose_from_posx([1, 2, 3])
