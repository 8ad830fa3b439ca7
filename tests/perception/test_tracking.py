"""Per-piece Kalman tracking: fusion, symmetric measurements, gating, re-acquisition, uncertainty query."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from skills.perception.piece_models import piece_model
from skills.perception.rigid import from_rotvec, make_transform, rotation_angle
from world_model.tracking import PieceTracker, piece_symmetries

MEASUREMENT = np.diag([0.0015**2] * 3 + [np.radians(1.5) ** 2] * 3)


def noisy(pose, rng, scale=1.0):
    sigma = np.sqrt(np.diag(MEASUREMENT)) * scale
    return make_transform(from_rotvec(rng.normal(0, sigma[3:])) @ pose[:3, :3], pose[:3, 3] + rng.normal(0, sigma[:3]))


def test_fusing_detections_converges_and_shrinks_the_covariance():
    rng = np.random.default_rng(0)
    truth = make_transform(from_rotvec([0.1, -0.2, 1.0]), [0.3, 0.3, 0.02])
    tracker = PieceTracker()
    for k in range(25):
        assert tracker.update("L", 0.1 * k, noisy(truth, rng), MEASUREMENT)
    estimate = tracker.estimate("L")
    assert estimate.updates == 25
    assert np.linalg.norm(estimate.position - truth[:3, 3]) < 0.001
    assert np.degrees(rotation_angle(estimate.rotation.T @ truth[:3, :3])) < 1.0
    assert estimate.position_sigma < 0.0015 / 3


@settings(max_examples=30)
@given(st.sampled_from("VTZABP"), st.integers(0, 10_000))
def test_symmetric_equivalent_measurements_fuse_as_the_same_pose(letter, seed):
    rng = np.random.default_rng(seed)
    truth = make_transform(from_rotvec(rng.normal(0, 1, 3)), [0.3, 0.2, 0.02])
    symmetries = piece_symmetries(letter)
    tracker = PieceTracker()
    for k in range(10):
        measured = noisy(truth, rng, 0.3)
        measured[:3, :3] = measured[:3, :3] @ symmetries[k % len(symmetries)]
        assert tracker.update(letter, float(k), measured, MEASUREMENT)
    estimate = tracker.estimate(letter)
    model = piece_model(letter)
    from skills.perception.piece_models import symmetric_rotation_error

    assert np.degrees(symmetric_rotation_error(model, truth[:3, :3], estimate.rotation)) < 1.0


def test_outlier_is_gated_then_a_moved_piece_is_reacquired():
    rng = np.random.default_rng(2)
    truth = make_transform(np.eye(3), [0.3, 0.3, 0.0125])
    tracker = PieceTracker()
    for k in range(5):
        tracker.update("T", float(k), noisy(truth, rng), MEASUREMENT)
    moved = make_transform(np.eye(3), [0.35, 0.3, 0.0125])
    assert not tracker.update("T", 5.0, moved, MEASUREMENT)
    assert not tracker.update("T", 6.0, moved, MEASUREMENT)
    assert np.linalg.norm(tracker.estimate("T").position - truth[:3, 3]) < 0.002
    assert tracker.update("T", 7.0, moved, MEASUREMENT)  # third in a row: the piece really moved
    assert np.linalg.norm(tracker.estimate("T").position - moved[:3, 3]) < 1e-9


def test_too_uncertain_until_enough_views_and_again_after_a_long_wait():
    rng = np.random.default_rng(3)
    truth = make_transform(np.eye(3), [0.3, 0.3, 0.0125])
    tracker = PieceTracker()
    assert tracker.too_uncertain("Z")
    tracker.update("Z", 0.0, noisy(truth, rng), MEASUREMENT * 4)
    assert tracker.too_uncertain("Z")
    for k in range(1, 12):
        tracker.update("Z", 0.1 * k, noisy(truth, rng), MEASUREMENT * 4)
    assert not tracker.too_uncertain("Z")
    assert tracker.too_uncertain("Z", time=1.1 + 3600.0)
    tracker.forget("Z")
    assert tracker.estimate("Z") is None
