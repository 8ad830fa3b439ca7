"""Touching pieces in the simulator's own rendered frames (drivers.sim, domain randomisation): one piece slid
against its nearest neighbour, at whatever angle they lie, until they touch (python-fcl clearance 0.5-1 mm).
Ground truth only places and scores."""

import numpy as np
import pytest
from sim_harness import STAGING_CENTRE, SimCell, orbit_poses, push_together

from skills.perception.detection import detect_pieces
from skills.perception.piece_models import piece_model, symmetric_rotation_error


# Scene 4: a light-green V against a dark-green Z at an angle (one hue: the chroma split mixes them); scene 7:
# Z against A. Both were left as one unexplained segment before pieces were split by fit and subtraction.
@pytest.mark.parametrize(("seed", "pair"), [(4, ("V", "Z")), (7, ("Z", "A"))])
def test_pieces_touching_at_an_angle_are_all_identified(seed, pair):
    cell = SimCell.create(seed)
    try:
        assert push_together(cell, np.random.default_rng(seed), None) == pair
        centre = np.array([*STAGING_CENTRE[:2], cell.table_z()])
        views = cell.views(orbit_poses(centre, 4), cell.true_mounting())
        truth = cell.piece_poses()
    finally:
        cell.close()
    result = detect_pieces(views)
    found = {d.letter: d for d in result.detections}
    assert sorted(found) == sorted(truth)
    for letter, pose in truth.items():
        position = np.linalg.norm(found[letter].pose[:3, 3] - pose[:3, 3])
        rotation = np.degrees(symmetric_rotation_error(piece_model(letter), pose[:3, :3], found[letter].pose[:3, :3]))
        assert position < 0.0015 and rotation < 3.0, (letter, position, rotation)
