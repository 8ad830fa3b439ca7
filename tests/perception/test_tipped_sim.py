"""Pieces tipped onto an edge in the simulator's own rendered frames (drivers.sim, domain randomisation): the
free-orientation fit must find them whatever points the subsample draws. Ground truth only places and scores."""

import numpy as np
import pytest
from sim_harness import STAGING_CENTRE, SimCell, orbit_poses

from skills.perception.detection import detect_pieces
from skills.perception.piece_models import piece_model, symmetric_rotation_error

# The tipped B of benchmark scene 60 (model pose, base frame): with the old free fit the subsample decided it:
# detection seeds 0-3 lost it, because the 8 registered starts were copies of one wrong orientation (three
# near-identical lattice frames times the piece's symmetric equivalents).
TIPPED_B = np.array([[-0.17658, -0.42575, -0.88744, 0.15950],
                     [0.91482, 0.26171, -0.30759, 0.24727],
                     [0.36321, -0.86616, 0.34327, 0.02695],
                     [0.0, 0.0, 0.0, 1.0]])


@pytest.fixture(scope="module")
def tipped_b_scene():
    cell = SimCell.create(60)
    try:
        pose = TIPPED_B.copy()
        u, _, vt = np.linalg.svd(pose[:3, :3])
        pose[:3, :3] = u @ vt
        cell.set_piece_pose("B", pose)
        centre = np.array([*STAGING_CENTRE[:2], cell.table_z()])
        views = cell.views(orbit_poses(centre, 4), cell.true_mounting())
        return views, cell.piece_poses()
    finally:
        cell.close()


@pytest.mark.parametrize("seed", range(4))
def test_tipped_piece_found_whatever_the_subsample(tipped_b_scene, seed):
    views, truth = tipped_b_scene
    found = {d.letter: d for d in detect_pieces(views, seed=seed).detections}
    assert sorted(found) == sorted(truth)
    for letter, pose in truth.items():
        position = np.linalg.norm(found[letter].pose[:3, 3] - pose[:3, 3])
        rotation = np.degrees(symmetric_rotation_error(piece_model(letter), pose[:3, :3], found[letter].pose[:3, :3]))
        assert position < 0.002 and rotation < 3.0, (letter, position, rotation)
