"""A piece the views frame only in part does not take a letter from its visible part (fault trial 101041: a Z
that slipped into the assembly footprint lay at the edge of the look's three views, which saw one of its
cubes; that cube took the V, 28 % of the V framed, coverage 0.97, and the true V, tilted in the staging area,
took the Z. The V's pick then carried the Z, the Z's carried the V, and the run failed)."""

import numpy as np
from sim_harness import EMPTY_FIXTURE_BOXES, SimCell, orthonormal_pose

from skills.perception.detection import DetectionSettings, detect_pieces
from skills.perception.piece_models import piece_model
from skills.perception.rigid import make_transform, rotation_z
from skills.perception.verification import judge_surface

SEED = 0
# The Z as it lay in 101041 (perception's model frame: the mirror of the model's Z-shape, hence the flip about
# x) and that look's three camera poses (base frame).
Z_XY, Z_YAW = (0.4946, 0.0209), np.radians(-0.56)
_FLIP = np.diag([1.0, -1.0, -1.0])
CAMERAS = [make_transform(np.array(r), p) for r, p in (
    ([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]], (0.30, 0.32, 0.50)),
    ([[0.9848, -0.1638, 0.0577], [-0.1737, -0.9288, 0.3273], [0.0, -0.3323, -0.9432]], (0.2522, 0.0492, 0.4793)),
    ([[-0.6428, -0.7225, 0.2546], [-0.7661, 0.6062, -0.2136], [0.0, -0.3323, -0.9432]], (0.0893, 0.4968, 0.4793)),
)]


def _scene():
    cell = SimCell.create(SEED)
    try:
        size = cell.sim.ground_truth().domain.pieces["Z"].cube_size
        pose = make_transform(rotation_z(Z_YAW) @ _FLIP, [*Z_XY, cell.table_z() + size / 2])
        cell.set_piece_pose("Z", pose)
        views = cell.views([orthonormal_pose(c) for c in CAMERAS], cell.true_mounting())
    finally:
        cell.close()
    return pose, views


def test_a_piece_mostly_outside_the_views_gets_no_letter():
    pose, views = _scene()
    assert len(views) == 3
    model = piece_model("Z")
    assert judge_surface(model, pose, views).framed < 0.5  # the views frame less than half of the Z
    settings = DetectionSettings(xy_min=(Z_XY[0] - 0.08, Z_XY[1] - 0.08), xy_max=(Z_XY[0] + 0.08, Z_XY[1] + 0.08),
                                 excluded_boxes=EMPTY_FIXTURE_BOXES)
    result = detect_pieces(views, settings)
    assert [d.letter for d in result.detections] == []
    assert len(result.unexplained) == 1  # left for a look that frames it (Perceive's search views)


def test_a_piece_the_views_frame_whole_is_framed_whole():
    pose, views = _scene()
    centre = pose[:3, 3]
    above = make_transform(np.diag([1.0, -1.0, -1.0]), [centre[0], centre[1], 0.5])
    cell = SimCell.create(SEED)
    try:
        cell.set_piece_pose("Z", pose)
        top = cell.views([above], cell.true_mounting())
    finally:
        cell.close()
    assert judge_surface(piece_model("Z"), pose, top).framed > 0.95
