"""Calibration: chessboard corners, intrinsics, hand-eye round trip with known errors, YAML files."""

import numpy as np
import pytest
from chessboard_render import project, render_chessboard

from skills.perception.calibration import (
    CalibrationFileError,
    CameraCalibration,
    board_points,
    board_pose,
    calibrate_hand_eye,
    calibrate_intrinsics,
    calibration_camera_poses,
    find_chessboard,
    hand_eye_error,
    hand_eye_from_images,
    load_calibration,
    save_calibration,
)
from skills.perception.rigid import from_rotvec, invert, make_transform, rotation_z
from world_model.robot.tooling import D435I

K = D435I.intrinsics
BOARD = make_transform(rotation_z(0.3), [0.35, 0.0, 0.0])
TRUE_MOUNT = make_transform(from_rotvec([0.01, -0.02, 0.015]), [0.001, -0.074, 0.031])


@pytest.fixture(scope="module")
def captures():
    """Board images from the 12 calibration poses: (camera pose, true board->camera, detected corners)."""
    rng = np.random.default_rng(0)
    out = []
    for camera in calibration_camera_poses(BOARD):
        board_to_camera = invert(camera) @ BOARD
        out.append((camera, board_to_camera, find_chessboard(render_chessboard(board_to_camera, K, rng=rng))))
    return out


def test_corners_are_found_in_canonical_order_to_a_tenth_of_a_pixel(captures):
    for _, board_to_camera, corners in captures:
        assert corners is not None
        error = np.linalg.norm(corners - project(board_points(), board_to_camera, K), axis=1)
        assert error.max() < 0.25 and error.mean() < 0.1


def test_intrinsics_calibration_recovers_the_camera(captures):
    result = calibrate_intrinsics([c for _, _, c in captures], (K.width, K.height))
    assert result.rms < 0.2
    assert abs(result.intrinsics.fx - K.fx) / K.fx < 0.005 and abs(result.intrinsics.fy - K.fy) / K.fy < 0.005
    assert abs(result.intrinsics.cx - K.cx) < 2.0 and abs(result.intrinsics.cy - K.cy) < 2.0


def test_board_pose_from_corners(captures):
    for _, board_to_camera, corners in captures[:3]:
        estimate = board_pose(corners, K)
        assert np.linalg.norm(estimate[:3, 3] - board_to_camera[:3, 3]) < 0.001


@pytest.mark.parametrize("method", ["tsai", "park", "daniilidis"])
def test_hand_eye_round_trip_with_known_robot_pose_error(captures, method):
    # The flange poses the robot reports carry 0.05 mm / 0.01 deg of error (M0609 repeatability).
    rng = np.random.default_rng(1)
    flanges, boards = [], []
    for camera, _, corners in captures:
        flange = camera @ invert(TRUE_MOUNT)
        noise = make_transform(from_rotvec(rng.normal(0, np.radians(0.01), 3)), rng.normal(0, 0.00005, 3))
        flanges.append(flange @ noise)
        boards.append(board_pose(corners, K))
    result = calibrate_hand_eye(flanges, boards, method)
    translation, rotation = hand_eye_error(result.camera_to_flange, TRUE_MOUNT)
    assert translation < 0.001 and np.degrees(rotation) < 0.5
    assert result.num_poses == 12 and result.board_position_spread < 0.001


def test_hand_eye_detects_a_wrong_pose_pairing(captures):
    flanges = [c @ invert(TRUE_MOUNT) for c, _, _ in captures]
    boards = [board_pose(c, K) for _, _, c in captures]
    boards[3], boards[7] = boards[7], boards[3]
    assert calibrate_hand_eye(flanges, boards).board_position_spread > 0.003


def test_yaml_round_trip(tmp_path):
    calibration = CameraCalibration(K, np.array([0.01, -0.02, 0.0, 0.0, 0.001]), TRUE_MOUNT, 0.08, "tsai")
    path = tmp_path / "camera.yaml"
    save_calibration(path, calibration)
    loaded = load_calibration(path)
    assert loaded.intrinsics == K
    np.testing.assert_allclose(loaded.camera_to_flange, TRUE_MOUNT, atol=1e-12)
    np.testing.assert_allclose(loaded.distortion, calibration.distortion)
    assert loaded.reprojection_rms == 0.08 and loaded.method == "tsai"


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("intrinsics: [1, 2", "line"),
        ("- a\n- b\n", "expected a mapping"),
        ("camera_to_flange: {translation_m: [0, 0, 0], rotation: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]}\n",
         "missing key 'intrinsics'"),
        ("intrinsics: {width: 640, height: 480, fx: 615, fy: 615, cx: 320, cy: 240}\n"
         "camera_to_flange: {translation_m: [0, 0, 0], rotation: [[2, 0, 0], [0, 1, 0], [0, 0, 1]]}\n",
         "not a proper rotation"),
    ],
)
def test_bad_calibration_files_give_a_clear_error(tmp_path, text, message):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationFileError, match=message):
        load_calibration(path)
    with pytest.raises(CalibrationFileError, match="cannot read"):
        load_calibration(tmp_path / "missing.yaml")


def test_hand_eye_from_images_skips_frames_without_a_board_and_checks_consistency():
    rng = np.random.default_rng(2)
    flanges, images = [], []
    for camera in calibration_camera_poses(BOARD):
        flanges.append(camera @ invert(TRUE_MOUNT))
        images.append(render_chessboard(invert(camera) @ BOARD, K, rng=rng))
    images[5] = np.full_like(images[5], 128)  # the board was not in view
    result = hand_eye_from_images(flanges, images, K)
    assert result.num_poses == 11 and result.acceptable()
    translation, rotation = hand_eye_error(result.camera_to_flange, TRUE_MOUNT)
    assert translation < 0.001 and np.degrees(rotation) < 0.5
    assert not result.acceptable(min_poses=12)
