"""Fit a piece in any orientation: a piece knocked onto an edge, leaning on another piece or on the stand, or
lying tilted over a neighbour has no vertical cube axis, so the column-grid identification cannot see it.

Every face of a polycube is normal to one of the piece's three lattice axes, so the segment's surface normals
cluster along them: the two best-supported orthogonal normal directions give the lattice frame up to the 24
rotations of the cube. Each of those (for each candidate letter) is placed on the segment by the centroid of
the model faces the cameras see, pre-scored by point-to-model distance, and the best few are refined by
registration (kiss-icp) and judged like any other hypothesis (inliers and render-and-compare coverage).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.spatial import cKDTree

from skills.perception.piece_models import PieceModel
from skills.perception.registration import ModelFit, RegistrationSettings, register_to_model
from skills.perception.rigid import apply, invert, make_transform
from skills.perception.views import DepthView
from world_model.puzzle.rotations import ROTATIONS

_AXIS_TOLERANCE = np.radians(12.0)  # a normal this close to an axis supports it
_NEIGHBOURS = 10  # points per local plane fit for the normals
_REFINED = 4  # best pre-scored orientations per letter that are registered
# Wider than the grid hypotheses' 8 mm: the centroid placement from a partial view is a few mm off.
_FREE_REGISTRATION = RegistrationSettings(correspondence_distance=0.012, max_iterations=60)


def surface_normals(points: np.ndarray) -> np.ndarray:
    """Unit normals (sign arbitrary) of a cloud from the smallest principal axis of each point's neighbours."""
    k = min(_NEIGHBOURS, len(points))
    _, index = cKDTree(points).query(points, k=k)
    neighbours = points[index] - points[index].mean(axis=1, keepdims=True)
    covariance = np.einsum("nki,nkj->nij", neighbours, neighbours)
    _, vectors = np.linalg.eigh(covariance)
    return vectors[:, :, 0]


def lattice_frames(points: np.ndarray, max_frames: int = 3) -> list[np.ndarray]:
    """Candidate lattice frames (3x3 rotations whose columns are the piece's cube axes) from the segment's
    normals: the best-supported normal direction, then the best-supported one orthogonal to it; when no side
    face is seen, the second axis is swept in 15-degree steps about the first."""
    normals = surface_normals(points)
    cos_tol, sin_tol = np.cos(_AXIS_TOLERANCE), np.sin(_AXIS_TOLERANCE)
    support = np.abs(normals @ normals.T) > cos_tol
    first = normals[int(np.argmax(support.sum(axis=1)))]
    across = np.abs(normals @ first) < sin_tol
    frames = []
    if np.count_nonzero(across) >= 10:
        candidates = normals[across]
        counts = (np.abs(candidates @ candidates.T) > cos_tol).sum(axis=1)
        for index in np.argsort(-counts)[:max_frames]:
            second = candidates[index] - (candidates[index] @ first) * first
            second /= np.linalg.norm(second)
            frames.append(np.column_stack([first, second, np.cross(first, second)]))
        return frames
    helper = np.array([1.0, 0.0, 0.0]) if abs(first[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    base = np.cross(first, helper)
    base /= np.linalg.norm(base)
    for angle in np.radians(np.arange(0.0, 90.0, 15.0)):
        second = np.cos(angle) * base + np.sin(angle) * np.cross(first, base)
        frames.append(np.column_stack([first, second, np.cross(first, second)]))
    return frames


def _facing_centroid(model: PieceModel, rotation: np.ndarray, cameras: np.ndarray, centre: np.ndarray) -> np.ndarray:
    # Centroid (model frame, rotated into base axes) of the model faces some camera at `centre` would see.
    normals = model.normals @ rotation.T
    surface = model.surface @ rotation.T
    facing = np.zeros(len(surface), dtype=bool)
    for camera in cameras:
        facing |= np.einsum("ij,ij->i", normals, camera - (surface + centre)) > 0
    return surface[facing].mean(axis=0) if facing.any() else np.zeros(3)


def free_hypotheses(points: np.ndarray, models: dict[str, PieceModel], views: Sequence[DepthView],
                    rng: np.random.Generator, max_points: int = 300) -> list[tuple[str, ModelFit]]:
    """Registered fits of every candidate letter in the orientations the segment's normals allow, best few
    per letter, each as (letter, fit); the caller judges them."""
    if len(points) > max_points:
        points = points[rng.choice(len(points), max_points, replace=False)]
    cameras = np.array([v.camera_to_base[:3, 3] for v in views])
    centre = points.mean(axis=0)
    probe = points[:: max(1, len(points) // 100)]
    out = []
    for letter, model in models.items():
        scored = []
        for frame in lattice_frames(points):
            for lattice in ROTATIONS:
                rotation = frame @ np.asarray(lattice, dtype=float)
                translation = centre - _facing_centroid(model, rotation, cameras, centre)
                pose = make_transform(rotation, translation)
                distance, _ = model.tree.query(apply(invert(pose), probe))
                scored.append((float(np.mean(np.minimum(distance, 0.02))), pose))
        scored.sort(key=lambda item: item[0])
        for _, pose in scored[:_REFINED]:
            out.append((letter, register_to_model(points, model, pose, _FREE_REGISTRATION)))
    return out
