"""Fit a piece model to an observed cloud with kiss-icp's registration and voxel map, and estimate the
pose covariance from the point-to-plane normal equations at the solution."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from kiss_icp.mapping import VoxelHashMap
from kiss_icp.registration import Registration

from skills.perception.piece_models import PieceModel
from skills.perception.rigid import apply, invert

# Correlation between neighbouring pixels after the 3x3 spatial filter: the effective number of independent
# points is about a ninth of the count, so the normal-equation covariance is inflated by that factor.
_SPATIAL_CORRELATION = 9.0


@dataclass(frozen=True)
class ModelFit:
    """A registered pose (model -> base), its 6x6 covariance over [centroid position (m), rotation (rad)] in
    base-frame axes, and how well the points agree with the model."""

    pose: np.ndarray
    covariance: np.ndarray
    rms: float  # point-to-surface RMS of the inliers (m)
    inlier_fraction: float  # observed points within `inlier_distance` of the model surface
    num_points: int


@dataclass(frozen=True)
class RegistrationSettings:
    """kiss-icp parameters for fitting one piece (metres)."""

    voxel_size: float = 0.004
    max_points_per_voxel: int = 6
    max_iterations: int = 50
    convergence: float = 1e-4
    correspondence_distance: float = 0.008
    kernel: float = 0.002
    inlier_distance: float = 0.003


_MAPS: dict[tuple[str, float, float], VoxelHashMap] = {}


def _model_map(model: PieceModel, settings: RegistrationSettings) -> VoxelHashMap:
    key = (model.letter, model.cube_size, settings.voxel_size)
    voxel_map = _MAPS.get(key)
    if voxel_map is None:
        voxel_map = VoxelHashMap(
            voxel_size=settings.voxel_size, max_distance=1.0, max_points_per_voxel=settings.max_points_per_voxel
        )
        voxel_map.add_points(model.surface)
        _MAPS[key] = voxel_map
    return voxel_map


@cache
def _registration(max_iterations: int, convergence: float) -> Registration:
    # Reused: the first alignment of a fresh object pays for setting up its thread arena.
    return Registration(max_num_iterations=max_iterations, convergence_criterion=convergence, max_num_threads=1)


def register_to_model(
    points: np.ndarray,
    model: PieceModel,
    initial_pose: np.ndarray,
    settings: RegistrationSettings | None = None,
) -> ModelFit:
    """Refine `initial_pose` (model -> base) so the model surface explains the base-frame `points`."""
    settings = settings or RegistrationSettings()
    registration = _registration(settings.max_iterations, settings.convergence)
    points = np.ascontiguousarray(points, dtype=np.float64)
    # align_points_to_map returns the transform that carries the given points into the map (model) frame.
    base_to_model = registration.align_points_to_map(
        points,
        _model_map(model, settings),
        invert(initial_pose),
        max_correspondance_distance=settings.correspondence_distance,
        kernel=settings.kernel,
    )
    pose = invert(np.asarray(base_to_model))
    return _evaluate_fit(points, model, pose, settings.inlier_distance)


def _evaluate_fit(points: np.ndarray, model: PieceModel, pose: np.ndarray, inlier_distance: float) -> ModelFit:
    in_model = apply(invert(pose), points)
    distance, index = model.tree.query(in_model, distance_upper_bound=4 * inlier_distance)
    inliers = distance < inlier_distance
    n_inliers = int(inliers.sum())
    if n_inliers < 6:
        return ModelFit(pose, np.eye(6), float("inf"), n_inliers / max(1, len(points)), len(points))
    q = in_model[inliers]
    m = model.surface[index[inliers]]
    n = model.normals[index[inliers]]
    residual = np.einsum("ij,ij->i", q - m, n)
    sigma2 = float(np.mean(residual**2)) + 1e-8
    # Point-to-plane Jacobian of a perturbation about the centroid (model origin), in model axes.
    jacobian = np.hstack([n, np.cross(m, n)])
    information = jacobian.T @ jacobian / (sigma2 * _SPATIAL_CORRELATION)
    covariance_model = np.linalg.pinv(information + 1e-12 * np.eye(6))
    rotation = np.zeros((6, 6))
    rotation[:3, :3] = pose[:3, :3]
    rotation[3:, 3:] = pose[:3, :3]
    covariance = rotation @ covariance_model @ rotation.T
    rms = float(np.sqrt(np.mean(np.sum((q - m) ** 2, axis=1))))
    return ModelFit(pose, covariance, rms, n_inliers / len(points), len(points))
