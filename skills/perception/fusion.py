"""Fusing a new detection of a piece with what the world model already believes, by one filterpy Kalman filter
per piece (world_model.tracking): the track is rebuilt from the stored estimate (cube centres + covariance at
its time), predicted to now and updated with the detection. The world model's estimate is the whole state of
the track, so every perceive skill of a run fuses into the same one and a reset is just a new estimate.

A detection the filter's chi-square gate rejects means the piece moved (knocked, slipped, put back): the track
restarts from that detection instead of averaging the new pose with the old one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.perception.rigid import make_transform, orthonormalize
from world_model.puzzle.pieces import piece_by_name
from world_model.tracking import PieceTracker, TrackingSettings


@dataclass(frozen=True)
class FusedPose:
    """The fused cube centres (n x 3, m, base frame), 6x6 covariance, and whether the track restarted."""

    cube_centres: np.ndarray
    covariance: np.ndarray
    restarted: bool


def model_centres(letter: str, cube_size: float) -> np.ndarray:
    """Cube centres of a piece in its model frame (origin at the centroid of its cubes), in the order of
    world_model.puzzle.pieces' cells, which observations keep."""
    cells = np.asarray(piece_by_name(letter).cells, dtype=float)
    return (cells - cells.mean(axis=0)) * cube_size


def pose_from_centres(letter: str, centres: np.ndarray, cube_size: float) -> np.ndarray:
    """The model -> base pose that best maps the model's cube centres onto `centres` (same order; Kabsch)."""
    model = model_centres(letter, cube_size)
    centres = np.asarray(centres, dtype=float)
    a, b = model - model.mean(axis=0), centres - centres.mean(axis=0)
    u, _, vt = np.linalg.svd(b.T @ a)
    rotation = orthonormalize(u @ np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))]) @ vt)
    return make_transform(rotation, centres.mean(axis=0) - rotation @ model.mean(axis=0))


def fuse_detection(
    letter: str, cube_size: float, prior_centres: np.ndarray | None, prior_covariance: np.ndarray | None,
    prior_time: float, centres: np.ndarray, covariance: np.ndarray, now: float,
    settings: TrackingSettings | None = None,
) -> FusedPose:
    """Kalman update of a piece's pose with one detection; no prior (or a rejected detection) starts afresh."""
    if prior_centres is None or prior_covariance is None:
        return FusedPose(np.asarray(centres, dtype=float), np.asarray(covariance, dtype=float), True)
    tracker = PieceTracker(settings or TrackingSettings())
    tracker.update(letter, prior_time, pose_from_centres(letter, prior_centres, cube_size), prior_covariance)
    if not tracker.update(letter, now, pose_from_centres(letter, centres, cube_size), covariance):
        return FusedPose(np.asarray(centres, dtype=float), np.asarray(covariance, dtype=float), True)
    fused = tracker.estimate(letter)
    model = model_centres(letter, cube_size)
    return FusedPose(model @ fused.rotation.T + fused.position, fused.covariance, False)


def predicted_covariance(covariance: np.ndarray, elapsed: float, settings: TrackingSettings | None = None) -> np.ndarray:
    """The covariance of an estimate `elapsed` seconds after its last update (the tracks' random walk)."""
    s = settings or TrackingSettings()
    return np.asarray(covariance, dtype=float) + np.diag(
        [s.position_noise**2] * 3 + [s.rotation_noise**2] * 3) * max(0.0, elapsed)


__all__ = ["FusedPose", "fuse_detection", "model_centres", "pose_from_centres", "predicted_covariance"]
