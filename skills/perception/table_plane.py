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
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2] if vt[2, 2] >= 0 else -vt[2]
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
