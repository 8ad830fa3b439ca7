"""Filtered piece poses: one filterpy Kalman filter per piece fusing detections over views and time.

A pose is (position of the piece's centroid, rotation of its model frame) in the base frame; its 6x6
covariance is over [position (m), rotation vector (rad)] with the rotation error applied on the left, in
base axes. The filter state is [position, rotation error]; after each update the rotation error is folded
into the mean rotation and reset to zero (an error-state filter), so the linear filter never sees angles
wrap. Pieces lie still unless the robot moves them, so the motion model is a random walk (F = I) whose
process noise only lets a knocked piece be re-acquired; a moved piece is re-tracked from its new detection.
Symmetric pieces look the same in several rotations: each measurement is first turned to the symmetric
equivalent nearest the current mean.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cache

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.spatial.transform import Rotation

from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.rotations import ROTATIONS, normalize, rotate

# 99.9 % quantile of chi-square with 6 degrees of freedom: a detection farther than this is an outlier.
_GATE_CHI2 = 22.46


@cache
def piece_symmetries(letter: str) -> tuple[np.ndarray, ...]:
    """Model-frame rotations that map a piece onto itself (about its centroid); identity first."""
    cells = piece_by_name(letter).cells
    reference = normalize(cells)
    return tuple(r.astype(float) for r in ROTATIONS if normalize(rotate(cells, r)) == reference)


@dataclass(frozen=True)
class PoseEstimate:
    """A piece's filtered pose with its covariance, when it was last updated and from how many detections."""

    letter: str
    position: np.ndarray
    rotation: np.ndarray
    covariance: np.ndarray
    last_update: float
    updates: int

    @property
    def pose(self) -> np.ndarray:
        """The 4x4 model -> base transform."""
        transform = np.eye(4)
        transform[:3, :3] = self.rotation
        transform[:3, 3] = self.position
        return transform

    @property
    def position_sigma(self) -> float:
        """Largest position standard deviation over all directions (m)."""
        return float(np.sqrt(np.max(np.linalg.eigvalsh(self.covariance[:3, :3]))))

    @property
    def rotation_sigma(self) -> float:
        """Largest rotation standard deviation over all axes (rad)."""
        return float(np.sqrt(np.max(np.linalg.eigvalsh(self.covariance[3:, 3:]))))


@dataclass(frozen=True)
class TrackingSettings:
    """Process noise (per sqrt second) and the thresholds of the 'too uncertain' query."""

    position_noise: float = 0.0002
    rotation_noise: float = np.radians(0.05)
    max_position_sigma: float = 0.001
    max_rotation_sigma: float = np.radians(1.0)
    reacquire_after: int = 3  # consecutive gated-out detections after which the track restarts there


def _nearest_equivalent(mean: np.ndarray, measured: np.ndarray, symmetries: Sequence[np.ndarray]) -> np.ndarray:
    candidates = [measured @ s for s in symmetries]
    traces = [np.trace(mean.T @ c) for c in candidates]
    return candidates[int(np.argmax(traces))]


@dataclass
class PieceTrack:
    """The Kalman filter of one piece."""

    letter: str
    settings: TrackingSettings
    symmetries: tuple[np.ndarray, ...]
    rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    last_update: float = 0.0
    updates: int = 0
    rejected_in_a_row: int = 0

    def __post_init__(self) -> None:
        self.filter = KalmanFilter(dim_x=6, dim_z=6)
        self.filter.F = np.eye(6)
        self.filter.H = np.eye(6)
        self.filter.P = np.eye(6) * 1e6

    def _predict_to(self, time: float) -> None:
        dt = max(0.0, time - self.last_update)
        s = self.settings
        self.filter.Q = np.diag([s.position_noise**2] * 3 + [s.rotation_noise**2] * 3) * dt
        self.filter.predict()
        self.last_update = max(self.last_update, time)

    def _start(self, time: float, pose: np.ndarray, covariance: np.ndarray) -> None:
        self.filter.x = np.concatenate([pose[:3, 3], np.zeros(3)]).reshape(6, 1)
        self.filter.P = np.array(covariance, dtype=float)
        self.rotation = np.array(pose[:3, :3], dtype=float)
        self.last_update = time
        self.updates = 1
        self.rejected_in_a_row = 0

    def update(self, time: float, pose: np.ndarray, covariance: np.ndarray) -> bool:
        """Fuse one detection (model -> base pose, 6x6 covariance) taken at `time`; False if it was gated out."""
        if self.updates == 0:
            self._start(time, pose, covariance)
            return True
        self._predict_to(time)
        measured = _nearest_equivalent(self.rotation, pose[:3, :3], self.symmetries)
        error = Rotation.from_matrix(measured @ self.rotation.T).as_rotvec()
        z = np.concatenate([pose[:3, 3], error]).reshape(6, 1)
        innovation = z - self.filter.H @ self.filter.x
        s = self.filter.P + covariance
        if float((innovation.T @ np.linalg.solve(s, innovation))[0, 0]) > _GATE_CHI2:
            self.rejected_in_a_row += 1
            if self.rejected_in_a_row >= self.settings.reacquire_after:
                self._start(time, pose, covariance)
                return True
            return False
        self.filter.update(z, R=np.array(covariance, dtype=float))
        self.rotation = Rotation.from_rotvec(self.filter.x[3:, 0]).as_matrix() @ self.rotation
        self.filter.x[3:, 0] = 0.0
        self.updates += 1
        self.rejected_in_a_row = 0
        return True

    def estimate(self, time: float | None = None) -> PoseEstimate:
        """Mean and covariance now, or predicted to `time` (the covariance grows with the process noise)."""
        covariance = np.array(self.filter.P)
        if time is not None and time > self.last_update:
            dt = time - self.last_update
            s = self.settings
            covariance = covariance + np.diag([s.position_noise**2] * 3 + [s.rotation_noise**2] * 3) * dt
        return PoseEstimate(
            self.letter, self.filter.x[:3, 0].copy(), self.rotation.copy(), covariance, self.last_update, self.updates
        )


@dataclass
class PieceTracker:
    """One track per piece letter; the world model keeps one of these."""

    settings: TrackingSettings = field(default_factory=TrackingSettings)
    symmetries: Mapping[str, tuple[np.ndarray, ...]] = field(
        default_factory=lambda: {letter: piece_symmetries(letter) for letter in PIECE_LETTERS}
    )
    tracks: dict[str, PieceTrack] = field(default_factory=dict)

    def update(self, letter: str, time: float, pose: np.ndarray, covariance: np.ndarray) -> bool:
        """Fuse a detection of `letter`; False if it was rejected as an outlier."""
        track = self.tracks.get(letter)
        if track is None:
            track = PieceTrack(letter, self.settings, tuple(self.symmetries.get(letter, (np.eye(3),))))
            self.tracks[letter] = track
        return track.update(time, pose, covariance)

    def estimate(self, letter: str, time: float | None = None) -> PoseEstimate | None:
        """The filtered pose of a piece, or None if it was never seen."""
        track = self.tracks.get(letter)
        return None if track is None else track.estimate(time)

    def too_uncertain(self, letter: str, time: float | None = None) -> bool:
        """Whether a skill should re-perceive before relying on this piece's pose (never seen counts)."""
        estimate = self.estimate(letter, time)
        if estimate is None:
            return True
        return (
            estimate.position_sigma > self.settings.max_position_sigma
            or estimate.rotation_sigma > self.settings.max_rotation_sigma
        )

    def forget(self, letter: str) -> None:
        """Drop a piece's track (it was picked up; the gripper now holds it)."""
        self.tracks.pop(letter, None)
