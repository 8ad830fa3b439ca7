"""Split the points above the table into candidate objects: 26-connected components of a voxel grid (works
for one view or a fused multi-view cloud alike), and a colour split for components that hold touching pieces."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Segment:
    """One candidate object: its base-frame points and their colours (or None)."""

    points: np.ndarray
    colors: np.ndarray | None


def segment_objects(
    points: np.ndarray, colors: np.ndarray | None, voxel_size: float = 0.005, min_points: int = 80
) -> list[Segment]:
    """Connected components of the occupied voxels; components with fewer than `min_points` are dropped."""
    if len(points) == 0:
        return []
    low = points.min(axis=0)
    index = np.floor((points - low) / voxel_size).astype(np.int64)
    shape = tuple(index.max(axis=0) + 1)
    grid = np.zeros(shape, dtype=bool)
    grid[index[:, 0], index[:, 1], index[:, 2]] = True
    labels, count = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    point_labels = labels[index[:, 0], index[:, 1], index[:, 2]]
    order = np.argsort(point_labels, kind="stable")
    boundaries = np.searchsorted(point_labels[order], np.arange(1, count + 2))
    segments = []
    for k in range(count):
        members = order[boundaries[k] : boundaries[k + 1]]
        if len(members) >= min_points:
            segments.append(Segment(points[members], None if colors is None else colors[members]))
    return segments


def split_by_color(segment: Segment, parts: int, min_chroma: float = 25.0) -> list[Segment]:
    """Split a segment into `parts` by the hue of its well-lit, saturated points; the rest (shaded side faces)
    join the nearest labelled point. Returns [segment] when it has no usable colour."""
    if segment.colors is None or parts < 2:
        return [segment]
    lab = cv2.cvtColor(segment.colors.reshape(-1, 1, 3).astype(np.uint8), cv2.COLOR_RGB2LAB).reshape(-1, 3)
    chroma_ab = lab[:, 1:].astype(np.float32) - 128.0
    saturated = np.linalg.norm(chroma_ab, axis=1) > min_chroma
    if saturated.sum() < parts * 20:
        return [segment]
    samples = np.ascontiguousarray(chroma_ab[saturated])
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.5)
    _, labels, _ = cv2.kmeans(samples, parts, None, criteria, 3, cv2.KMEANS_PP_CENTERS)
    labels = labels.ravel()
    _, nearest = cKDTree(segment.points[saturated]).query(segment.points)
    point_labels = labels[nearest]
    return [
        Segment(segment.points[point_labels == k], segment.colors[point_labels == k])
        for k in range(parts)
        if np.any(point_labels == k)
    ]


def split_level_faces_by_color(segment: Segment, level: np.ndarray, parts: int) -> list[Segment]:
    """Split a segment into `parts` by the full Lab colour of its faces parallel to the support (`level`, a
    mask): those are lit alike on every piece, so lightness separates pieces of one hue that chroma alone
    mixes up (a light and a dark green); every other point joins the nearest level-face point."""
    if segment.colors is None or parts < 2 or int(level.sum()) < parts * 20:
        return [segment]
    lab = cv2.cvtColor(segment.colors.reshape(-1, 1, 3).astype(np.uint8), cv2.COLOR_RGB2LAB).reshape(-1, 3)
    samples = np.ascontiguousarray(lab[level].astype(np.float32))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.5)
    _, labels, _ = cv2.kmeans(samples, parts, None, criteria, 3, cv2.KMEANS_PP_CENTERS)
    _, nearest = cKDTree(segment.points[level]).query(segment.points)
    point_labels = labels.ravel()[nearest]
    return [
        Segment(segment.points[point_labels == k], segment.colors[point_labels == k])
        for k in range(parts)
        if np.any(point_labels == k)
    ]
