"""End to end on the simulator's own frames (drivers.sim with domain randomisation): hand-eye calibration,
views from the arm, registration and detection of all seven pieces. Ground truth only scores."""

import numpy as np
from sim_harness import STAGING_CENTRE, SimCell, orbit_poses

from skills.perception.calibration import hand_eye_error
from skills.perception.detection import detect_pieces
from skills.perception.multiview import register_views
from skills.perception.piece_models import piece_model, symmetric_rotation_error


def test_randomised_sim_scene_end_to_end():
    cell = SimCell.create(seed=3)
    try:
        calibration = cell.hand_eye(np.random.default_rng(3))
        translation, rotation = hand_eye_error(calibration.camera_to_flange, cell.true_mounting())
        assert translation < 0.001 and np.degrees(rotation) < 0.5
        # The camera's own reported mounting carries the episode's calibration error: hand-eye must beat it.
        reported_t, reported_r = hand_eye_error(cell.sim.camera.mounting(), cell.true_mounting())
        assert rotation < reported_r
        centre = np.array([*STAGING_CENTRE[:2], cell.table_z()])
        views = cell.views(orbit_poses(centre, 4), calibration.camera_to_flange)
        assert len(views) == 4
        result = detect_pieces(register_views(views).views)
        truth = cell.piece_poses()
        assert sorted(d.letter for d in result.detections) == sorted(truth)
        for d in result.detections:
            true = truth[d.letter]
            assert np.linalg.norm(d.pose[:3, 3] - true[:3, 3]) < 0.0015
            assert np.degrees(symmetric_rotation_error(piece_model(d.letter), true[:3, :3], d.pose[:3, :3])) < 3.0
    finally:
        cell.close()
