"""Table plane estimation and removal: the table is the dominant horizontal surface; fit it by least squares
to the points near the densest height, refit once, and report each point's height above it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Plane:
    """A plane n . p = offset with unit normal n pointing up (away from the table)."""

    normal: np.ndarray
    offset: float

    def height(self, points: np.ndarray) -> np.ndarray:
        """Signed distance of points above the plane (m)."""
        return points @ self.normal - self.offset


def _fit(points: np.ndarray) -> Plane:
    # The smallest eigenvector of the 3x3 scatter matrix is the SVD's last right singular vector, at a
    # tenth of the cost of an SVD of the (N, 3) cloud.
    centre = points.mean(axis=0)
    centred = points - centre
    _, vectors = np.linalg.eigh(centred.T @ centred)
    normal = vectors[:, 0] if vectors[2, 0] >= 0 else -vectors[:, 0]
    return Plane(normal, float(normal @ centre))


def fit_table_plane(points: np.ndarray, band: float = 0.004, bin_size: float = 0.002) -> Plane:
    """Fit the table plane to base-frame points (z roughly up); pieces and clutter above it are ignored."""
    if len(points) < 3:
        raise ValueError(f"need at least 3 points to fit the table plane, got {len(points)}")
    sample = points[:: max(1, len(points) // 20000)]
    z = sample[:, 2]
    counts, edges = np.histogram(z, bins=max(1, int(np.ptp(z) / bin_size) + 1))
    peak = 0.5 * (edges[np.argmax(counts)] + edges[np.argmax(counts) + 1])
    plane = _fit(sample[np.abs(z - peak) < band])
    for _ in range(2):
        near = np.abs(plane.height(sample)) < band
        plane = _fit(sample[near])
    return plane


def split_table(points: np.ndarray, plane: Plane, clearance: float = 0.003) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks (on_table, above_table): within `clearance` of the plane, and higher than that."""
    height = plane.height(points)
    return np.abs(height) <= clearance, height > clearance
