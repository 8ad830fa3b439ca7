"""The Perceive skill on the camera with a piece believed on the regrasp stand: it adds a view of the stand,
finds the piece on the stand's top and keeps it ON_STAND, while the staging pieces are fused as usual.
Ground truth only sets the scene up and scores."""

from pathlib import Path

import numpy as np
from sim_harness import SimCell

from skills.perception.piece_models import piece_model
from skills.perception.rigid import make_transform, rotation_z
from trees.wiring import build_run, execute
from world_model.state import PieceEstimate, PieceLocation

MISSION = Path(__file__).with_name("perceive_only.yaml")


def test_perceive_looks_at_the_stand_and_finds_the_piece_there():
    run = build_run(MISSION, overrides={"log_path": None})
    truth = run.backend.ground_truth()
    # Skip the calibration (its own test): the camera reports its true mounting here.
    run.backend.camera._mounting = truth.camera_mounting.copy()
    stand = run.backend.layout.regrasp_stand
    letter = "L"
    model = piece_model(letter)
    size = truth.domain.pieces[letter].cube_size
    bottom = (float(np.min(model.cell_centers()[:, 2])) - model.cube_size / 2) * size / model.cube_size
    pose = make_transform(rotation_z(-0.4), [stand.center[0], stand.center[1], truth.table_z + stand.height - bottom + 0.0003])
    SimCell(run.backend, run.cell.kin()).set_piece_pose(letter, pose)
    believed = pose[:3, :3] @ (model.cell_centers() * size / model.cube_size).T + pose[:3, 3:4]
    run.world.pieces.estimates[letter] = PieceEstimate(letter, believed.T + 0.004, np.eye(6) * 1e-4, 0.0,
                                                       PieceLocation.ON_STAND, size)
    report = execute(run)
    assert report.success, report.summary()
    look = next(n for n in run.mission.tree if n.type_name == "Perceive")
    assert tuple(stand.center) in [t for t in look._targets if isinstance(t, tuple)]
    estimate = run.world.pieces.estimates[letter]
    assert estimate.location is PieceLocation.ON_STAND
    assert np.linalg.norm(estimate.cube_centres.mean(axis=0) - pose[:3, 3]) < 0.002
    # The staging pieces were seen too (all seven in all).
    assert sorted(run.world.pieces.estimates) == sorted("ABLPTVZ")
    assert all(e.location is not PieceLocation.UNKNOWN for e in run.world.pieces.estimates.values())
