"""Register several wrist-camera views into one map with kiss-icp: each view after the first is aligned to
the map built so far, which corrects the small pose errors of the arm's kinematics and of the hand-eye
calibration from one viewpoint to the next; the corrected views feed the world model's PointMap."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from kiss_icp.mapping import VoxelHashMap
from kiss_icp.registration import Registration
from scipy.spatial import cKDTree

from skills.perception.cloud import view_points
from skills.perception.rigid import apply
from skills.perception.table_plane import fit_table_plane
from skills.perception.views import DepthView
from world_model.point_map import PointMap


@dataclass(frozen=True)
class MultiViewSettings:
    """Registration parameters (metres): sampling of each view and kiss-icp's map and thresholds."""

    stride: int = 2
    object_points: int = 3000  # points above the table drive in-plane alignment: keep many of them
    table_points: int = 800
    map_object_points: int = 20000  # the map is denser than the points aligned to it: accuracy, not cost
    map_table_points: int = 5000
    voxel_size: float = 0.0025
    max_points_per_voxel: int = 6
    correspondence_distance: float = 0.010
    kernel: float = 0.002
    max_iterations: int = 40
    convergence: float = 1e-4
    xy_min: tuple[float, float] = (-1.0, -1.0)
    xy_max: tuple[float, float] = (1.0, 1.0)


@dataclass(frozen=True)
class MultiViewResult:
    """The views with corrected camera poses, the correction applied to each (base -> base), and the RMS
    nearest-neighbour residual of each view against the map before it was merged (m; 0 for the first)."""

    views: list[DepthView]
    corrections: list[np.ndarray]
    residual_rms: list[float]


def _split(view: DepthView, settings: MultiViewSettings) -> tuple[np.ndarray, np.ndarray]:
    points, _, _ = view_points(view, settings.stride)
    inside = np.all((points[:, :2] >= settings.xy_min) & (points[:, :2] <= settings.xy_max), axis=1)
    points = points[inside]
    above = fit_table_plane(points).height(points) > 0.004
    return points[above], points[~above]


def _draw(objects: np.ndarray, table: np.ndarray, num_objects: int, num_table: int, rng: np.random.Generator):
    take_o = rng.choice(len(objects), min(len(objects), num_objects), replace=False)
    take_t = rng.choice(len(table), min(len(table), num_table), replace=False)
    return np.ascontiguousarray(np.concatenate([objects[take_o], table[take_t]]))


def register_views(
    views: Sequence[DepthView], settings: MultiViewSettings | None = None, point_map: PointMap | None = None,
    stamps: Sequence[float] | None = None, seed: int = 0,
) -> MultiViewResult:
    """Align views 1..n to the map of the views before them; optionally merge all into `point_map`."""
    settings = settings or MultiViewSettings()
    rng = np.random.default_rng(seed)
    voxels = VoxelHashMap(settings.voxel_size, 3.0, settings.max_points_per_voxel)
    registration = Registration(settings.max_iterations, settings.convergence, max_num_threads=1)
    corrected, corrections, residuals = [], [], []
    for index, view in enumerate(views):
        objects, table = _split(view, settings)
        samples = _draw(objects, table, settings.object_points, settings.table_points, rng)
        correction = np.eye(4)
        residual = 0.0
        if index > 0:
            correction = np.asarray(registration.align_points_to_map(
                samples, voxels, np.eye(4), max_correspondance_distance=settings.correspondence_distance,
                kernel=settings.kernel,
            ))
            residual = _residual(apply(correction, samples), voxels, settings.correspondence_distance)
        voxels.add_points(apply(correction, _draw(objects, table, settings.map_object_points,
                                                  settings.map_table_points, rng)))
        fixed = replace(view, camera_to_base=correction @ view.camera_to_base)
        corrected.append(fixed)
        corrections.append(correction)
        residuals.append(residual)
        if point_map is not None:
            points, _, _ = view_points(fixed, 1)
            point_map.add(points, fixed.camera_to_base, 0.0 if stamps is None else stamps[index])
    return MultiViewResult(corrected, corrections, residuals)


def _residual(points: np.ndarray, voxels: VoxelHashMap, limit: float) -> float:
    cloud = voxels.point_cloud()
    distance, _ = cKDTree(cloud).query(points, distance_upper_bound=limit)
    distance = distance[np.isfinite(distance)]
    return float(np.sqrt(np.mean(distance**2))) if len(distance) else float("inf")
