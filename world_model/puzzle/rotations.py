"""The 24 proper rotations of the cube as integer matrices, and the distinct orientations of a cell set.

Convention: an orientation's cells are translated so that their bounding box starts at (0, 0, 0), then
sorted. Orientations are numbered by the first rotation (in `ROTATIONS` order) that produces them.
"""

from __future__ import annotations

import itertools
from functools import cache

import numpy as np

Cell = tuple[int, int, int]


def _proper_rotations() -> tuple[np.ndarray, ...]:
    mats = []
    for perm in itertools.permutations(range(3)):
        for signs in itertools.product((1, -1), repeat=3):
            m = np.zeros((3, 3), dtype=np.int64)
            for row, (col, sign) in enumerate(zip(perm, signs, strict=True)):
                m[row, col] = sign
            if round(np.linalg.det(m)) == 1:
                mats.append(m)
    return tuple(mats)


# Identity first: permutations and signs are generated in itertools order.
ROTATIONS: tuple[np.ndarray, ...] = _proper_rotations()


def normalize(cells) -> tuple[Cell, ...]:
    """Translate cells so their bounding box starts at the origin; return them sorted."""
    arr = np.asarray(list(cells), dtype=np.int64).reshape(-1, 3)
    arr = arr - arr.min(axis=0)
    return tuple(sorted(tuple(int(v) for v in row) for row in arr))


def rotate(cells, rotation: np.ndarray) -> tuple[Cell, ...]:
    """Apply an integer rotation matrix to each cell (no translation)."""
    arr = np.asarray(list(cells), dtype=np.int64).reshape(-1, 3) @ rotation.T
    return tuple(tuple(int(v) for v in row) for row in arr)


@cache
def orientations(cells: tuple[Cell, ...]) -> tuple[tuple[Cell, ...], ...]:
    """The distinct normalized orientations of a cell set under the 24 proper rotations, in a stable order."""
    seen: dict[tuple[Cell, ...], None] = {}
    for rotation in ROTATIONS:
        seen.setdefault(normalize(rotate(cells, rotation)), None)
    return tuple(seen)


@cache
def orientation_rotations(cells: tuple[Cell, ...]) -> tuple[int, ...]:
    """For each orientation of `orientations(cells)`, the index in ROTATIONS of the first rotation giving it."""
    first: dict[tuple[Cell, ...], int] = {}
    for index, rotation in enumerate(ROTATIONS):
        first.setdefault(normalize(rotate(cells, rotation)), index)
    return tuple(first.values())


# All 24 matrices as one (24, 3, 3) array, so a cell set is rotated by all of them in one product.
_ROTATION_STACK: np.ndarray = np.stack(ROTATIONS)


@cache
def orientation_array(cells: tuple[Cell, ...]) -> np.ndarray:
    """`orientations(cells)` as one read-only int64 array of shape (orientations, cells, 3), same order."""
    return orientation_arrays((cells,))[0]


def orientation_arrays(cell_sets: tuple[tuple[Cell, ...], ...]) -> tuple[np.ndarray, ...]:
    """`orientation_array` of several cell sets of one size, all rotated, normalised and sorted in one go."""
    arr = np.asarray(cell_sets, dtype=np.int64).reshape(len(cell_sets), -1, 3)
    n = arr.shape[1]
    rotated = arr[:, None] @ _ROTATION_STACK.transpose(0, 2, 1)  # (sets, 24, n, 3)
    rotated -= rotated.min(axis=2, keepdims=True)
    span = int(rotated.max()) + 1 if rotated.size else 1
    # One integer per cell that sorts like the (x, y, z) tuple, so sorted keys are `normalize`d cells.
    keys = np.sort((rotated[..., 0] * span + rotated[..., 1]) * span + rotated[..., 2], axis=-1)
    out = []
    for rows in keys.tolist():
        distinct = np.array(list(dict.fromkeys(map(tuple, rows))), dtype=np.int64).reshape(-1, n)
        shapes = np.stack((distinct // (span * span), distinct // span % span, distinct % span), axis=-1)
        shapes.setflags(write=False)
        out.append(shapes)
    return tuple(out)
