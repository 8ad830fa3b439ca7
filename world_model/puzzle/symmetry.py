"""Symmetries of a figure: the rotations (and optionally reflections) that map its cell set onto itself,
and how they permute a board's placements. A reflection turns each screw piece into the other one
(A <-> B); the other five pieces are their own mirror images.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache

import numpy as np

from world_model.puzzle.board import Board, position_masks
from world_model.puzzle.pieces import PIECE_LETTERS
from world_model.puzzle.placements import Cell
from world_model.puzzle.rotations import ROTATIONS

MIRROR_LETTER: dict[str, str] = {"V": "V", "L": "L", "T": "T", "Z": "Z", "A": "B", "B": "A", "P": "P"}


@dataclass(frozen=True, slots=True)
class Symmetry:
    """An integer isometry cell -> matrix @ cell + offset; `proper` is False for a reflection."""

    matrix: tuple[tuple[int, int, int], ...]
    offset: Cell
    proper: bool

    def apply(self, cell: Cell) -> Cell:
        """The image of one cell."""
        m, (ox, oy, oz) = self.matrix, self.offset
        x, y, z = cell
        return (
            m[0][0] * x + m[0][1] * y + m[0][2] * z + ox,
            m[1][0] * x + m[1][1] * y + m[1][2] * z + oy,
            m[2][0] * x + m[2][1] * y + m[2][2] * z + oz,
        )

    def letter(self, letter: str) -> str:
        """The piece a piece becomes: reflections swap the two screw pieces."""
        return letter if self.proper else MIRROR_LETTER[letter]


def _matrices(reflections: bool) -> list[tuple[np.ndarray, bool]]:
    mats = [(m, True) for m in ROTATIONS]
    if reflections:
        # -I is a reflection that commutes with everything, so -R runs over all 24 improper ones.
        mats += [(-m, False) for m in ROTATIONS]
    return mats


def figure_symmetries(cells: Iterable[Cell], reflections: bool = False) -> tuple[Symmetry, ...]:
    """The isometries mapping the figure's cells onto themselves, identity first."""
    return _figure_symmetries(frozenset(tuple(c) for c in cells), reflections)


@cache
def _figure_symmetries(figure: frozenset[Cell], reflections: bool) -> tuple[Symmetry, ...]:
    if not figure:
        return ()
    mats = _matrices(reflections)
    arr = np.array(sorted(figure), dtype=np.int64)
    lo = arr.min(axis=0)
    size = arr.max(axis=0) - lo + 1
    strides = np.array((size[1] * size[2], size[2], 1), dtype=np.int64)
    # All images at once; an image is the figure when, moved back into the figure's box, its cell keys
    # sorted are the figure's own.
    images = arr[None] @ np.stack([m for m, _ in mats]).transpose(0, 2, 1)  # (g, n, 3)
    offsets = lo - images.min(axis=1)
    moved = images + offsets[:, None, :] - lo
    in_box = ((moved >= 0) & (moved < size)).all(axis=(1, 2))
    keys = np.sort(moved @ strides, axis=1)
    same = in_box & (keys == np.sort((arr - lo) @ strides)).all(axis=1)
    return tuple(
        Symmetry(tuple(map(tuple, mats[i][0].tolist())), tuple(offsets[i].tolist()), mats[i][1])
        for i in np.flatnonzero(same).tolist()
    )


@cache
def placement_permutation(board: Board, symmetry: Symmetry) -> tuple[int, ...]:
    """For each placement id of the board, the id of its image under a symmetry of the figure."""
    positions = {c: i for i, c in enumerate(board.cells)}
    try:
        cell_image = np.array([positions[symmetry.apply(c)] for c in board.cells], dtype=np.int64)
    except KeyError:
        raise ValueError(f"{symmetry} is not a symmetry of this figure") from None
    piece_image = np.array([PIECE_LETTERS.index(symmetry.letter(letter)) for letter in PIECE_LETTERS])
    rows = board.rows
    moved = position_masks(cell_image[rows.positions], board.n_cells)
    return tuple(board.ids_of_masks(piece_image[rows.piece].tolist(), moved))
