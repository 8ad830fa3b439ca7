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

from skills.perception.piece_models import PieceModel, symmetric_rotation_error
from skills.perception.registration import ModelFit, RegistrationSettings, register_to_model
from skills.perception.rigid import apply, invert, make_transform
from skills.perception.views import DepthView
from world_model.puzzle.rotations import ROTATIONS

_AXIS_TOLERANCE = np.radians(12.0)  # a normal this close to an axis supports it
_NEIGHBOURS = 10  # points per local plane fit for the normals
_DISTINCT = 4  # best pre-scored orientations per letter (distinct modulo symmetry) that are registered
_SHIFTS = np.array([(i, j, k) for i in (-1, 0, 1) for j in (-1, 0, 1) for k in (-1, 0, 1)], dtype=float)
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


def _facing_surface(model: PieceModel, rotation: np.ndarray, cameras: np.ndarray, centre: np.ndarray) -> np.ndarray:
    # The model surface points (rotated into base axes, about the model origin) that face some camera when the
    # piece sits at `centre`.
    normals = model.normals @ rotation.T
    surface = model.surface @ rotation.T
    facing = np.zeros(len(surface), dtype=bool)
    for camera in cameras:
        facing |= np.einsum("ij,ij->i", normals, camera - (surface + centre)) > 0
    return surface[facing] if facing.any() else surface


_DISTINCT_LATTICES: dict[str, list[np.ndarray]] = {}


def _distinct_lattice_rotations(model: PieceModel) -> list[np.ndarray]:
    # The 24 cube rotations up to the piece's symmetry: R @ S is the same pose as R, so a lattice rotation L
    # and L @ S give the same candidate (half of the 24 for the V, T, Z and P).
    kept = _DISTINCT_LATTICES.get(model.letter)
    if kept is None:
        kept = []
        for lattice in (np.asarray(r, dtype=float) for r in ROTATIONS):
            if not any(np.allclose(other.T @ lattice, s, atol=1e-6) for other in kept for s in model.symmetries):
                kept.append(lattice)
        _DISTINCT_LATTICES[model.letter] = kept
    return kept


def _settle_translation(pose: np.ndarray, model: PieceModel, probe: np.ndarray, steps: int = 3) -> np.ndarray:
    # Translation-only ICP: the centroid of the faces a camera should see is several mm off the centroid of
    # the faces it did see (uneven point density over the views), enough to rank a wrong orientation first.
    pose = pose.copy()
    for _ in range(steps):
        local = apply(invert(pose), probe)
        _, index = model.tree.query(local)
        pose[:3, 3] += pose[:3, :3] @ np.mean(local - model.surface[index], axis=0)
    return pose


def _distinct(scored: list, model: PieceModel, count: int, tolerance: float = np.radians(20.0)) -> list:
    # The best-ranked entries whose orientations differ modulo the piece's symmetry: the three lattice frames
    # are near copies, and symmetric lattice rotations are the same pose, so the top few are often one pose.
    kept: list = []
    for entry in scored:
        rotation = entry[1][:3, :3]
        if all(symmetric_rotation_error(model, other[1][:3, :3], rotation) > tolerance for other in kept):
            kept.append(entry)
            if len(kept) == count:
                break
    return kept


def _best_shift(pose: np.ndarray, model: PieceModel, probe: np.ndarray, facing: np.ndarray,
                observed: cKDTree) -> np.ndarray:
    # The pose moved by the half-cube shift (along the piece's own axes) of the lowest two-way chamfer, all
    # 27 shifts in one query each way: a shift s moves the probe by -s in the model frame.
    steps = _SHIFTS * model.cube_size / 2
    local = apply(invert(pose), probe)
    to_model, _ = model.tree.query((local[None] - steps[:, None]).reshape(-1, 3), distance_upper_bound=0.02)
    sample = facing[:: max(1, len(facing) // 100)]
    moves = steps @ pose[:3, :3].T
    to_points, _ = observed.query((sample[None] + (pose[:3, 3] + moves)[:, None]).reshape(-1, 3),
                                  distance_upper_bound=0.02)
    score = (np.minimum(to_model, 0.02).reshape(len(steps), -1).mean(axis=1)
             + np.minimum(to_points, 0.02).reshape(len(steps), -1).mean(axis=1))
    best = pose.copy()
    best[:3, 3] += moves[int(np.argmin(score))]
    return best


def free_hypotheses(points: np.ndarray, models: dict[str, PieceModel], views: Sequence[DepthView],
                    rng: np.random.Generator, max_points: int = 300) -> list[tuple[str, ModelFit]]:
    """Registered fits of every candidate letter in the orientations the segment's normals allow, a few
    distinct orientations per letter, each as (letter, fit); the caller judges them."""
    if len(points) > max_points:
        points = points[rng.choice(len(points), max_points, replace=False)]
    cameras = np.array([v.camera_to_base[:3, 3] for v in views])
    centre = points.mean(axis=0)
    probe = points[:: max(1, len(points) // 100)]
    observed = cKDTree(points)
    frames = lattice_frames(points)

    def chamfer(pose: np.ndarray, facing: np.ndarray) -> float:
        # Both ways: the points on the model, and the model faces the cameras should see on the points (one
        # way alone lets a piece hide most of itself behind the observed faces).
        # Distances are capped at 2 cm: the bounded query (inf beyond it) prunes the tree search.
        to_model, _ = model.tree.query(apply(invert(pose), probe), distance_upper_bound=0.02)
        to_points, _ = observed.query(facing[:: max(1, len(facing) // 100)] + pose[:3, 3], distance_upper_bound=0.02)
        return float(np.mean(np.minimum(to_model, 0.02)) + np.mean(np.minimum(to_points, 0.02)))

    out = []
    for letter, model in models.items():
        scored = []
        for frame in frames:
            for lattice in _distinct_lattice_rotations(model):
                rotation = frame @ lattice
                facing = _facing_surface(model, rotation, cameras, centre)
                pose = _settle_translation(make_transform(rotation, centre - facing.mean(axis=0)), model, probe)
                scored.append((chamfer(pose, facing), pose, facing))
        scored.sort(key=lambda item: item[0])
        starts = []
        for _, pose, facing in _distinct(scored, model, _DISTINCT):
            # Translation settling can stop a lattice step off: try half-cube shifts along the piece's own
            # axes and register from the settled pose and from the best shift.
            best = _best_shift(pose, model, probe, facing, observed)
            starts.append(pose)
            if not np.allclose(best, pose):
                starts.append(best)
        for pose in starts:
            out.append((letter, register_to_model(points, model, pose, _FREE_REGISTRATION)))
    return out
