"""Kalman fusion of piece detections into the world model's estimates (skills.perception.fusion via
skills.nodes.look.update_estimates): repeated detections shrink the covariance, a moved piece restarts its
track, every update stores a new estimate object, a piece on the stand is located ON_STAND."""

import numpy as np

from skills.nodes.cell import PieceObservation
from skills.nodes.look import estimate_sigmas, update_estimates
from skills.perception.fusion import model_centres, pose_from_centres
from skills.perception.rigid import apply, make_transform, rotation_z
from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.state import PieceLocation, PiecesSection

S = DEFAULT_LAYOUT.cube_size
COV = np.diag([0.0007**2] * 3 + [np.radians(0.8) ** 2] * 3)


def _observation(letter: str, pose: np.ndarray, rng: np.random.Generator | None = None) -> PieceObservation:
    centres = apply(pose, model_centres(letter, S))
    if rng is not None:
        centres = centres + rng.normal(0, 0.0005, 3)
    return PieceObservation(letter, centres, COV, S)


def test_pose_from_centres_inverts_the_model():
    pose = make_transform(rotation_z(0.7), [0.3, 0.2, 0.0125])
    recovered = pose_from_centres("T", apply(pose, model_centres("T", S)), S)
    np.testing.assert_allclose(recovered, pose, atol=1e-12)


def test_repeated_detections_fuse_and_shrink_the_covariance():
    rng = np.random.default_rng(1)
    pose = make_transform(rotation_z(0.4), [0.30, 0.30, 0.0125])
    pieces = PiecesSection()
    update_estimates(pieces, [_observation("L", pose, rng)], 1.0, ("L",))
    first = pieces.estimates["L"]
    errors = []
    for k in range(8):
        update_estimates(pieces, [_observation("L", pose, rng)], 2.0 + k, ("L",))
        errors.append(np.linalg.norm(pieces.estimates["L"].cube_centres.mean(0) - pose[:3, 3]))
    fused = pieces.estimates["L"]
    assert fused is not first  # a new object per update: the run log notices changes by identity
    # Nine detections a second apart: the random walk of world_model.tracking (0.2 mm per sqrt s) keeps the
    # steady state near 0.35 mm rather than 0.7 / 3 mm.
    assert fused.position_sigma < 0.6 * first.position_sigma
    assert errors[-1] < 0.0005
    assert fused.location is PieceLocation.ON_TABLE


def test_a_moved_piece_restarts_its_track():
    pose = make_transform(rotation_z(0.4), [0.30, 0.30, 0.0125])
    pieces = PiecesSection()
    for t in range(4):
        update_estimates(pieces, [_observation("Z", pose)], float(t), ("Z",))
    knocked = make_transform(rotation_z(0.9), [0.33, 0.28, 0.0125])
    moved = _observation("Z", knocked)
    update_estimates(pieces, [moved], 5.0, ("Z",))
    np.testing.assert_allclose(pieces.estimates["Z"].cube_centres, moved.cube_centres, atol=1e-12)
    np.testing.assert_allclose(pieces.estimates["Z"].covariance, COV)


def test_unseen_pieces_become_unknown_as_new_objects_and_uncertainty_grows():
    pose = make_transform(np.eye(3), [0.30, 0.30, 0.0125])
    pieces = PiecesSection()
    update_estimates(pieces, [_observation("V", pose), _observation("A", pose @ make_transform(np.eye(3), [0.1, 0, 0]))],
                     0.0, ("V", "A"))
    before = pieces.estimates["A"]
    update_estimates(pieces, [_observation("V", pose)], 1.0, ("V", "A"))
    assert pieces.estimates["A"] is not before and pieces.estimates["A"].location is PieceLocation.UNKNOWN
    assert before.location is PieceLocation.ON_TABLE
    now_sigma, _ = estimate_sigmas(pieces.estimates["V"], 1.0)
    later_sigma, _ = estimate_sigmas(pieces.estimates["V"], 1000.0)
    assert later_sigma > 2 * now_sigma


def test_a_piece_on_the_stand_is_located_on_the_stand():
    stand = DEFAULT_LAYOUT.regrasp_stand
    bottom = float(np.min(model_centres("L", S)[:, 2])) - S / 2
    pose = make_transform(np.eye(3), [stand.center[0], stand.center[1], stand.top_z() - bottom])
    pieces = PiecesSection()
    update_estimates(pieces, [_observation("L", pose)], 0.0, ("L",), DEFAULT_LAYOUT)
    assert pieces.estimates["L"].location is PieceLocation.ON_STAND


def test_piece_uncertain_asks_for_a_look_when_the_track_has_aged():
    import skills.nodes  # noqa: F401  (registers the node types)
    from drivers.clock import SimClock
    from skills.nodes.conditions import PieceUncertain
    from trees.engine import BehaviorTree, Status
    from world_model.state import AssemblySection

    clock = SimClock()
    condition = PieceUncertain(max_position_sigma=0.002, expected=1)
    tree = BehaviorTree(condition, clock=clock)
    pieces = PiecesSection()
    pose = make_transform(np.eye(3), [0.30, 0.30, 0.0125])
    update_estimates(pieces, [_observation("V", pose)], 0.0, ("V",))
    tree.blackboard.set("pieces", pieces)
    tree.blackboard.set("assembly", AssemblySection())
    assert condition.tick() is Status.FAILURE  # fresh: 0.7 mm
    clock.advance(120.0)  # a random walk of 0.2 mm per sqrt s: 2.3 mm after two minutes
    assert condition.tick() is Status.SUCCESS
