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


def _run_with_piece_on_stand(letter: str, rotation: np.ndarray, belief_offset: float = 0.0):
    """A perceive-only run with `letter` resting on the stand's top (truth) and believed ON_STAND there, shifted
    by `belief_offset` m; returns the run, the piece's true pose and its true cube centres (3 x n)."""
    run = build_run(MISSION, overrides={"log_path": None})
    truth = run.backend.ground_truth()
    # Skip the calibration (its own test): the camera reports its true mounting here.
    run.backend.camera._mounting = truth.camera_mounting.copy()
    stand = run.backend.layout.regrasp_stand
    size = truth.domain.pieces[letter].cube_size
    model = piece_model(letter)
    centres = model.cell_centers() * size / model.cube_size
    bottom = float(np.min((centres @ rotation.T)[:, 2])) - size / 2
    pose = make_transform(rotation, [stand.center[0], stand.center[1], truth.table_z + stand.height - bottom + 0.0003])
    SimCell(run.backend, run.cell.kin()).set_piece_pose(letter, pose)
    true_centres = pose[:3, :3] @ centres.T + pose[:3, 3:4]
    run.world.pieces.estimates[letter] = PieceEstimate(letter, true_centres.T + belief_offset, np.eye(6) * 1e-4,
                                                       0.0, PieceLocation.ON_STAND, size)
    return run, pose, true_centres


def test_perceive_looks_at_the_stand_and_finds_the_piece_there():
    letter = "L"
    run, pose, _ = _run_with_piece_on_stand(letter, rotation_z(-0.4), belief_offset=0.004)
    stand = run.backend.layout.regrasp_stand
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


def test_a_piece_standing_tall_on_the_stand_is_seen_from_the_side_and_identified():
    # Cube seed 7: T with its bar upright on the stand. From above it shows two top faces (75 and 50 mm up)
    # that a Z upright fits as well; the oblique view straight from the base is singular, so Perceive must
    # take one of its reachable alternatives and the side faces must make it a T.
    letter = "T"
    upright = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # the bar (model x) to vertical
    run, _, believed = _run_with_piece_on_stand(letter, rotation_z(0.3) @ upright)
    size = run.backend.ground_truth().domain.pieces[letter].cube_size
    assert np.ptp(believed[2]) > 1.9 * size  # the bar stands upright
    report = execute(run)
    assert report.success, report.summary()
    look = next(n for n in run.mission.tree if n.type_name == "Perceive")
    assert len(look.views) >= 3  # staging, stand from above, stand from the side
    estimate = run.world.pieces.estimates[letter]
    assert estimate.location is PieceLocation.ON_STAND
    worst = np.max(np.min(np.linalg.norm(estimate.cube_centres[:, None] - believed.T[None], axis=2), axis=1))
    assert worst < 0.004
    assert run.world.pieces.estimates["Z"].location is PieceLocation.ON_TABLE


def _worst_cube_error(estimate, believed: np.ndarray) -> float:
    return float(np.max(np.min(np.linalg.norm(estimate.cube_centres[:, None] - believed.T[None], axis=2), axis=1)))


def test_a_piece_on_its_side_on_the_stand_that_comes_apart_into_two_segments_is_found():
    # Trial seed 10016: L flipped onto its side on the stand (its long bar lying along x, the short arm
    # upright), overhanging the stand's edge. The upright cube and the lying cubes were two segments, neither
    # an L, and the column grid of their union failed: "pieces L not seen", and the next piece took L's cells.
    letter = "L"
    on_side = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # model y up
    run, _, believed = _run_with_piece_on_stand(letter, on_side)
    report = execute(run)
    assert report.success, report.summary()
    estimate = run.world.pieces.estimates[letter]
    assert estimate.location is PieceLocation.ON_STAND
    assert _worst_cube_error(estimate, believed) < 0.004

