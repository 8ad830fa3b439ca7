"""Symmetries of a figure: the rotations (and optionally reflections) that map its cell set onto itself,
and how they permute a board's placements. A reflection turns each screw piece into the other one
(A <-> B); the other five pieces are their own mirror images.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache

import numpy as np

from world_model.puzzle.board import Board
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
    arr = np.array(sorted(figure), dtype=np.int64)
    lo = arr.min(axis=0)
    found = []
    for m, proper in _matrices(reflections):
        image = arr @ m.T
        offset = lo - image.min(axis=0)
        moved = {tuple(int(v) for v in row) for row in image + offset}
        if moved == figure:
            found.append(
                Symmetry(
                    tuple(tuple(int(v) for v in row) for row in m),
                    tuple(int(v) for v in offset),
                    proper,
                )
            )
    return tuple(found)


@cache
def placement_permutation(board: Board, symmetry: Symmetry) -> tuple[int, ...]:
    """For each placement id of the board, the id of its image under a symmetry of the figure."""
    positions = {c: i for i, c in enumerate(board.cells)}
    try:
        cell_image = [positions[symmetry.apply(c)] for c in board.cells]
    except KeyError:
        raise ValueError(f"{symmetry} is not a symmetry of this figure") from None
    by_mask = {(board.piece_of[i], m): i for i, m in enumerate(board.masks)}
    letters = PIECE_LETTERS
    piece_image = [letters.index(symmetry.letter(letter)) for letter in letters]
    image = []
    for pid, mask in enumerate(board.masks):
        moved = 0
        while mask:
            low = mask & -mask
            moved |= 1 << cell_image[low.bit_length() - 1]
            mask ^= low
        image.append(by_mask[(piece_image[board.piece_of[pid]], moved)])
    return tuple(image)
