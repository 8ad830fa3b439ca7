"""Touching pieces in the simulator's own rendered frames (drivers.sim, domain randomisation): one piece slid
against its nearest neighbour, at whatever angle they lie, until they touch (python-fcl clearance 0.5-1 mm).
Ground truth only places and scores."""

from dataclasses import replace

import numpy as np
import pytest
from sim_harness import STAGING_CENTRE, SimCell, orbit_poses, push_together

from skills.perception.detection import DetectionSettings, detect_pieces
from skills.perception.multiview import register_views
from skills.perception.piece_models import piece_model, symmetric_rotation_error
from skills.perception.rigid import from_rotvec, make_transform
from world_model.cell_layout import DEFAULT_LAYOUT

_STAGING = DEFAULT_LAYOUT.staging
# The benchmark's (and the perceive skill's) search area: the staging area and a 3 cm margin.
STAGING_SEARCH = DetectionSettings(
    xy_min=(_STAGING.center[0] - _STAGING.size[0] / 2 - 0.03, _STAGING.center[1] - _STAGING.size[1] / 2 - 0.03),
    xy_max=(_STAGING.center[0] + _STAGING.size[0] / 2 + 0.03, _STAGING.center[1] + _STAGING.size[1] / 2 + 0.03),
)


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
    assert_all_found(detect_pieces(views), truth)


# Benchmark scene 86 (a pink Z against a green A) as the benchmark sees it: calibrated mounting, arm pose
# errors, registered views, the staging search area. The colour parts are contaminated at the contact and
# match no column grid; the chroma parts and their cores (points over half a cube from the other part) are
# explained. Before they were tried both pieces were lost.
@pytest.mark.parametrize(("seed", "pair"), [(86, ("Z", "A"))])
def test_touching_pieces_with_impure_colour_parts_as_the_benchmark_sees_them(seed, pair):
    rng = np.random.default_rng(seed)
    cell = SimCell.create(seed)
    try:
        mounting = cell.hand_eye().camera_to_flange
        assert push_together(cell, rng, None) == pair
        centre = np.array([*STAGING_CENTRE[:2], cell.table_z()])
        views = cell.views(orbit_poses(centre, 4), mounting)
        truth = cell.piece_poses()
    finally:
        cell.close()
    # The benchmark's arm pose error on every view after the first (1.5 mm, 0.2 deg per axis).
    views = [views[0]] + [
        replace(v, camera_to_base=make_transform(from_rotvec(rng.normal(0, np.radians(0.2), 3)),
                                                 rng.normal(0, 0.0015, 3)) @ v.camera_to_base)
        for v in views[1:]
    ]
    assert_all_found(detect_pieces(register_views(views).views, STAGING_SEARCH), truth)


def assert_all_found(result, truth):
    found = {d.letter: d for d in result.detections}
    assert sorted(found) == sorted(truth)
    for letter, pose in truth.items():
        position = np.linalg.norm(found[letter].pose[:3, 3] - pose[:3, 3])
        rotation = np.degrees(symmetric_rotation_error(piece_model(letter), pose[:3, :3], found[letter].pose[:3, :3]))
        assert position < 0.0015 and rotation < 3.0, (letter, position, rotation)
