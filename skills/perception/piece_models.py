"""Geometric models of the seven Soma pieces for perception: surface samples with normals, symmetry groups,
and the column-height footprint of every orientation.

A piece's model frame has its origin at the centroid of its cubes and the axes of its reference pose in
world_model.puzzle.pieces; a pose maps model-frame points to the base frame. The centroid is the origin so
that symmetric equivalents of a pose share their position and differ only by a rotation in the symmetry group.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np
from scipy.spatial import cKDTree

from world_model.cell_layout import DEFAULT_LAYOUT
from world_model.puzzle.pieces import PIECE_LETTERS, piece_by_name
from world_model.puzzle.rotations import ROTATIONS, orientation_rotations, orientations, rotate
from world_model.tracking import piece_symmetries

_FACE_DIRECTIONS = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))


@dataclass(frozen=True)
class OrientationFootprint:
    """One orientation of a piece resting on the table, seen from above as integer column heights.

    `heights[i, j]` is the top of column (i, j) in cubes (0 = empty). `model_in_lattice` maps model-frame
    points into the lattice frame (origin at the footprint's corner on the table, axes along the cells).
    """

    orientation: int
    heights: np.ndarray
    model_in_lattice: np.ndarray


@dataclass(frozen=True)
class PieceModel:
    """Everything perception knows about one piece's shape, at one cube size (m)."""

    letter: str
    cube_size: float
    cells: tuple[tuple[int, int, int], ...]
    centroid: np.ndarray  # in the reference frame (m), cell corners at integer multiples of cube_size
    surface: np.ndarray  # (N, 3) model-frame samples of the outer faces
    normals: np.ndarray  # (N, 3) outward unit normals of those samples
    symmetries: tuple[np.ndarray, ...]  # model-frame rotations mapping the piece onto itself (identity first)
    footprints: tuple[OrientationFootprint, ...]
    tree: cKDTree

    @property
    def num_cubes(self) -> int:
        """Number of unit cubes in the piece."""
        return len(self.cells)

    def cell_centers(self) -> np.ndarray:
        """Model-frame centres of the piece's cubes (m)."""
        return (np.asarray(self.cells, dtype=float) + 0.5) * self.cube_size - self.centroid


def _surface_samples(cells, cube_size: float, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    cell_set = set(cells)
    n = max(2, int(round(cube_size / spacing)))
    grid = (np.arange(n) + 0.5) / n
    a, b = np.meshgrid(grid, grid, indexing="ij")
    a, b = a.ravel(), b.ravel()
    points, normals = [], []
    for cell in cells:
        for direction in _FACE_DIRECTIONS:
            neighbour = tuple(c + d for c, d in zip(cell, direction, strict=True))
            if neighbour in cell_set:
                continue
            axis = int(np.flatnonzero(direction)[0])
            others = [k for k in range(3) if k != axis]
            face = np.zeros((a.size, 3))
            face[:, axis] = cell[axis] + (1.0 if direction[axis] > 0 else 0.0)
            face[:, others[0]] = cell[others[0]] + a
            face[:, others[1]] = cell[others[1]] + b
            points.append(face * cube_size)
            normal = np.zeros((a.size, 3))
            normal[:, axis] = direction[axis]
            normals.append(normal)
    return np.concatenate(points), np.concatenate(normals)


def _footprints(cells, centroid_cells: np.ndarray, cube_size: float) -> tuple[OrientationFootprint, ...]:
    result = []
    for index, (oriented, rotation_index) in enumerate(
        zip(orientations(cells), orientation_rotations(cells), strict=True)
    ):
        rotation = ROTATIONS[rotation_index].astype(float)
        rotated = np.asarray(rotate(cells, ROTATIONS[rotation_index]), dtype=float)
        # rotate() maps cell indices; a cube's corner at index k maps to R k, whose min corner moves by
        # the rotation's negative axes, hence the offset of the rotated cube corners below.
        corners = rotated + np.minimum(rotation @ np.ones(3), 0.0)
        shift = corners.min(axis=0)
        arr = np.asarray(oriented)
        heights = np.zeros((arr[:, 0].max() + 1, arr[:, 1].max() + 1), dtype=np.int64)
        for x, y, z in arr:
            heights[x, y] = max(heights[x, y], z + 1)
        transform = np.eye(4)
        transform[:3, :3] = rotation
        transform[:3, 3] = (rotation @ centroid_cells - shift) * cube_size
        result.append(OrientationFootprint(index, heights, transform))
    return tuple(result)


@cache
def piece_model(letter: str, cube_size: float = DEFAULT_LAYOUT.cube_size, spacing: float = 0.0025) -> PieceModel:
    """The perception model of a piece (cached per letter and cube size)."""
    piece = piece_by_name(letter)
    cells = piece.cells
    centroid_cells = np.asarray(cells, dtype=float).mean(axis=0) + 0.5
    centroid = centroid_cells * cube_size
    surface, normals = _surface_samples(cells, cube_size, spacing)
    surface = surface - centroid
    # A lattice symmetry maps the cell set onto itself, so it fixes the centroid: a pure rotation there.
    symmetries = piece_symmetries(piece.letter)
    return PieceModel(
        letter=piece.letter,
        cube_size=cube_size,
        cells=cells,
        centroid=centroid,
        surface=surface,
        normals=normals,
        symmetries=symmetries,
        footprints=_footprints(cells, centroid_cells, cube_size),
        tree=cKDTree(surface),
    )


def all_piece_models(cube_size: float = DEFAULT_LAYOUT.cube_size) -> dict[str, PieceModel]:
    """Models of the seven pieces keyed by letter."""
    return {letter: piece_model(letter, cube_size) for letter in PIECE_LETTERS}


def symmetric_rotation_error(model: PieceModel, true_rotation: np.ndarray, estimated_rotation: np.ndarray) -> float:
    """Smallest rotation angle (rad) between two piece orientations modulo the piece's symmetry group."""
    best = np.pi
    for symmetry in model.symmetries:
        delta = true_rotation.T @ estimated_rotation @ symmetry
        best = min(best, float(np.arccos(np.clip((np.trace(delta) - 1.0) / 2.0, -1.0, 1.0))))
    return best
