"""A piece whose sides the views see at grazing incidence is still found (fault trial 101118: a V that slipped
during its insertion lay flat in the empty assembly footprint beside the fixture, almost under the search
view's camera; its fit was 0.6 mm off, but 31 % of its visible surface was on faces that camera sees at a
cosine of ~0.04, where that error reads as a 6-19 mm return seen "through" the piece. Its coverage was 0.685,
the V stayed unseen, and T was set down on it)."""

from dataclasses import replace

import numpy as np
from sim_harness import EMPTY_FIXTURE_BOXES, SimCell, orthonormal_pose

from skills.perception.detection import DetectionSettings, detect_pieces
from skills.perception.multiview import register_views
from skills.perception.piece_models import piece_model
from skills.perception.rigid import from_rotvec, make_transform, rotation_z
from skills.perception.verification import surface_agreement

SEED = 8  # an episode whose calibration and arm errors leave the V's grazing faces "seen through"
# The V as it lay in 101118 (perception's model frame) and that look's six camera poses (base frame).
V_XY, V_YAW = (0.4871, 0.0254), np.radians(-178.05)
_DOWN = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
CAMERAS = [make_transform(_DOWN, p) for p in ((0.30, 0.32, 0.50), (0.4375, 0.0, 0.50), (0.30, -0.30, 0.50))] + [
    make_transform(np.array(r), p) for r, p in (
        ([[0.9848, -0.1638, 0.0577], [-0.1737, -0.9288, 0.3273], [0.0, -0.3323, -0.9432]], (0.2522, 0.0492, 0.4674)),
        ([[-0.6428, -0.7225, 0.2546], [-0.7661, 0.6062, -0.2136], [0.0, -0.3323, -0.9432]], (0.0893, 0.4968, 0.4674)),
        ([[-0.2588, -0.8796, 0.3992], [-0.9659, 0.2357, -0.107], [0.0, -0.4132, -0.9106]], (0.0507, -0.2332, 0.4397)),
    )
]


def _scene():
    """The V's true pose and the look's views as the perceive skill has them: calibrated mounting, the
    benchmark's arm pose error (1.5 mm, 0.2 deg per axis) on every view, registered."""
    rng = np.random.default_rng(SEED)
    cell = SimCell.create(SEED)
    try:
        mounting = cell.hand_eye().camera_to_flange
        size = cell.sim.ground_truth().domain.pieces["V"].cube_size
        pose = make_transform(rotation_z(V_YAW), [*V_XY, cell.table_z() + size / 2])
        cell.set_piece_pose("V", pose)
        views = cell.views([orthonormal_pose(c) for c in CAMERAS], mounting)
    finally:
        cell.close()
    views = [replace(v, camera_to_base=make_transform(from_rotvec(rng.normal(0, np.radians(0.2), 3)),
                                                      rng.normal(0, 0.0015, 3)) @ v.camera_to_base)
             for v in views]
    return pose, register_views(views).views


def test_a_flat_piece_seen_from_above_beside_the_fixture_is_found():
    pose, views = _scene()
    assert len(views) == 6
    settings = DetectionSettings(xy_min=(V_XY[0] - 0.07, V_XY[1] - 0.07), xy_max=(V_XY[0] + 0.07, V_XY[1] + 0.07),
                                 excluded_boxes=EMPTY_FIXTURE_BOXES)
    result = detect_pieces(views, settings, letters=("V",))
    found = {d.letter: d for d in result.detections}
    assert "V" in found, [len(s.points) for s in result.unexplained]
    assert np.linalg.norm(found["V"].pose[:3, 3] - pose[:3, 3]) < 0.005  # the views' own errors, not the fit's
    assert not result.unexplained


def test_its_grazing_faces_are_what_a_small_pose_error_reads_as_seen_through():
    pose, views = _scene()
    model = piece_model("V")
    off = make_transform(np.eye(3), [0.0006, 0.0, 0.0]) @ pose
    seen, through = surface_agreement(model, off, views)
    judged_seen, judged_through = surface_agreement(model, off, views, min_incidence=0.25)
    assert judged_through < through
    assert judged_seen / (judged_seen + judged_through) > seen / (seen + through)
