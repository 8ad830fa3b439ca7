"""The registered point-cloud map the world model keeps: base-frame points from every view, voxel-downsampled
by a kiss-icp voxel hash map (1 mm voxels as in the paper), and the camera pose of each view that fed it."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from kiss_icp.mapping import VoxelHashMap


@dataclass(frozen=True)
class MapView:
    """One capture merged into the map: its optical-frame pose in the base frame, time stamp and point count."""

    camera_to_base: np.ndarray
    stamp: float
    num_points: int


@dataclass
class PointMap:
    """Base-frame point map; `max_points_per_voxel` = 1 makes it a plain voxel-grid downsampling."""

    voxel_size: float = 0.001
    max_points_per_voxel: int = 1
    max_distance: float = 3.0
    views: list[MapView] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._voxels = VoxelHashMap(self.voxel_size, self.max_distance, self.max_points_per_voxel)

    def add(self, points: np.ndarray, camera_to_base: np.ndarray, stamp: float = 0.0) -> None:
        """Merge base-frame points captured from `camera_to_base` at `stamp` (s)."""
        points = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        if len(points):
            self._voxels.add_points(points)
        self.views.append(MapView(np.array(camera_to_base, dtype=float), float(stamp), len(points)))

    def points(self) -> np.ndarray:
        """All map points (N, 3), base frame."""
        cloud = self._voxels.point_cloud()
        return cloud.reshape(-1, 3) if cloud.size else np.zeros((0, 3))

    def crop(self, low, high) -> np.ndarray:
        """Map points inside the axis-aligned box [low, high] (m)."""
        cloud = self.points()
        inside = np.all((cloud >= np.asarray(low)) & (cloud <= np.asarray(high)), axis=1)
        return cloud[inside]

    def clear(self) -> None:
        """Forget every point and view (e.g. after the scene changed)."""
        self._voxels.clear()
        self.views.clear()

    def __len__(self) -> int:
        return len(self.points())
