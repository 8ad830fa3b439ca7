"""A piece lying on the regrasp stand, in rendered simulator frames: the stand's own surfaces are masked out,
its top is the support plane, and the piece is identified and fitted there; pieces on the table around it are
still found. Ground truth only scores."""

import numpy as np
from sim_harness import SimCell, orbit_poses

from skills.perception.detection import detect_pieces
from skills.perception.piece_models import piece_model, symmetric_rotation_error
from skills.perception.rigid import make_transform, rotation_z
from world_model.cell_layout import DEFAULT_LAYOUT


def test_piece_on_the_stand_is_found_on_its_top():
    cell = SimCell.create(seed=11)
    try:
        stand = DEFAULT_LAYOUT.regrasp_stand
        table_z = cell.table_z()
        top = table_z + stand.height
        truth = cell.piece_poses()
        # L lies flat on the stand (one cube high), turned and overhanging the 50 mm top; the others stay put.
        letter = "L"
        model = piece_model(letter)
        lying = model.cell_centers()
        bottom = float(np.min(lying[:, 2])) - model.cube_size / 2
        size = cell.sim.ground_truth().domain.pieces[letter].cube_size
        pose = make_transform(rotation_z(0.3), [stand.center[0], stand.center[1], top - bottom * size / model.cube_size + 0.0002])
        cell.set_piece_pose(letter, pose)
        truth[letter] = pose
        views = cell.views(orbit_poses(np.array([*stand.center, top]), 2, distance=0.45),
                           cell.true_mounting())
        assert len(views) == 2
        found = detect_pieces(views, stand=stand)
        on_stand = [d for d in found.detections if d.letter == letter]
        assert len(on_stand) == 1
        d = on_stand[0]
        assert np.linalg.norm(d.pose[:3, 3] - pose[:3, 3]) < 0.0015
        assert np.degrees(symmetric_rotation_error(model, pose[:3, :3], d.pose[:3, :3])) < 2.0
        # Without the stand's geometry, the stand and the piece on it are one object nothing explains.
        plain = detect_pieces(views)
        assert not any(det.letter == letter and np.linalg.norm(det.pose[:3, 3] - pose[:3, 3]) < 0.003
                       for det in plain.detections)
    finally:
        cell.close()
