"""The calibration mission in simulation: the arm drives through 12 chessboard views, and the hand-eye result
recovers the episode's randomised calibration error (up to 1 mm and 2 deg per axis) to <= 1 mm and 0.5 deg
against the simulator's true mounting (ground truth only scores)."""

import numpy as np
import pytest

from skills.perception.calibration import hand_eye_error, load_calibration
from trees.wiring import build_run, execute
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name


@pytest.mark.parametrize("seed", [6])  # seed 6: a top view alone misses three pieces
def test_calibration_mission_recovers_the_mounting(seed, tmp_path):
    run = build_run("trees/missions/calibrate.yaml", seed=seed, overrides={"log_path": None})
    node = next(n for n in run.mission.tree if n.type_name == "CalibrateHandEye")
    path = tmp_path / "calibration.yaml"
    node.params["file"] = str(path)
    true_mounting = run.backend.ground_truth().camera_mounting
    stored_t, stored_r = hand_eye_error(run.backend.camera.mounting(), true_mounting)
    report = execute(run)
    assert report.success, report.summary()
    assert node.result is not None and node.result.calibration.num_poses == 12
    assert node.result.reprojection_rms < 0.5
    t, r = hand_eye_error(run.world.map.camera_mounting, true_mounting)
    assert t <= 0.001 and np.degrees(r) <= 0.5
    assert r < stored_r  # better than the camera's stored (erroneous) mounting
    saved = load_calibration(path)
    np.testing.assert_allclose(saved.camera_to_flange, run.world.map.camera_mounting, atol=1e-9)
    assert abs(saved.intrinsics.fx - run.backend.camera.intrinsics.fx) < 0.01 * run.backend.camera.intrinsics.fx
    # The look that follows (the camera pipeline, oblique views while pieces are missing) sees every piece
    # with the new mounting, within 2 mm of the truth at every cube.
    truth = run.backend.ground_truth()
    assert sorted(run.world.pieces.estimates) == sorted(PIECE_LETTERS)
    for letter, estimate in run.world.pieces.estimates.items():
        cells = np.asarray(piece_by_name(letter).cells, float) * truth.domain.pieces[letter].cube_size
        true = cells @ truth.piece_poses[letter][:3, :3].T + truth.piece_poses[letter][:3, 3]
        error = np.max(np.min(np.linalg.norm(true[:, None] - estimate.cube_centres[None], axis=2), axis=1))
        assert error < 0.002, (letter, error)
    del stored_t
